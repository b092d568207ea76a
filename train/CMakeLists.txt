# d3p::train -- the loop on d3p::model. Its public header train/train.h has no torch; the
# internal ones (state.h, distributed.h) do.
d3p_module(train
  SOURCES config.cc loader.cc plot.cc step.cc trainer.cc bench.cc optim.cc launch.cc
          distributed.cc
  PUBLIC_DEPS d3p::dataset d3p::augment d3p::model
  PRIVATE_DEPS d3p::base ${TORCH_LIBRARIES} yaml-cpp nlohmann_json::nlohmann_json
               Threads::Threads)
target_compile_definitions(d3p_train PRIVATE D3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(d3p_train SYSTEM PRIVATE ${GLOO_INCLUDE_DIR})
if(D3P_WITH_NCCL)
  target_compile_definitions(d3p_train PRIVATE USE_C10D_NCCL)
endif()
