# d3p::train -- the loop on d3p::model. Its public header train/train.h has no torch; the
# internal ones (state.h, distributed.h) do.
# The presets configs/*.yaml are compiled into the library (presets_gen.cc, as sim/ embeds its
# MJCF models), so a binary copied or installed anywhere has them; $D3P_CONFIG_DIR overrides.
file(GLOB D3P_PRESET_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/configs/*.yaml)
list(SORT D3P_PRESET_FILES)
set(D3P_PRESET_ENTRIES "")
foreach(f ${D3P_PRESET_FILES})
  get_filename_component(name ${f} NAME_WE)
  file(READ ${f} text)
  string(APPEND D3P_PRESET_ENTRIES "    {\"${name}\", R\"d3pyaml(${text})d3pyaml\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${f})
endforeach()
configure_file(presets.cc.in ${CMAKE_CURRENT_BINARY_DIR}/presets_gen.cc @ONLY)
d3p_module(train
  SOURCES ${CMAKE_CURRENT_BINARY_DIR}/presets_gen.cc config.cc loader.cc batches.cc plot.cc step.cc
          trainer.cc bench.cc optim.cc launch.cc distributed.cc
  PUBLIC_DEPS d3p::dataset d3p::augment d3p::model
  PRIVATE_DEPS d3p::base ${TORCH_LIBRARIES} yaml-cpp nlohmann_json::nlohmann_json
               Threads::Threads)
# D3P_SOURCE_DIR: the bench's PyTorch peer script only (bench/peers/train_peer.py).
target_compile_definitions(d3p_train PRIVATE D3P_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(d3p_train SYSTEM PRIVATE ${GLOO_INCLUDE_DIR})
if(D3P_WITH_NCCL)
  target_compile_definitions(d3p_train PRIVATE USE_C10D_NCCL)
endif()
