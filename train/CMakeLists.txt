# d3p::train -- LibTorch only here (model.cc, losses.cc, checkpoint.cc, trainer.cc include torch).
d3p_module(train
  SOURCES config.cc schedule.cc loader.cc plot.cc model.cc losses.cc checkpoint.cc trainer.cc optim.cc
          launch.cc distributed.cc
  PUBLIC_DEPS d3p::dataset
  PRIVATE_DEPS d3p::augment ${TORCH_LIBRARIES} yaml-cpp nlohmann_json::nlohmann_json
               Threads::Threads)
target_compile_definitions(d3p_train PRIVATE D3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(d3p_train SYSTEM PRIVATE ${GLOO_INCLUDE_DIR})
if(D3P_WITH_NCCL)
  target_compile_definitions(d3p_train PRIVATE USE_C10D_NCCL)
endif()
# The internal headers (train/model.h) carry torch for export/ and the tests.
target_include_directories(d3p_train SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
