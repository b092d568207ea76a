d3p_test(train
  SOURCES config_test.cc loader_test.cc batches_test.cc sampler_test.cc parity_test.cc
          trainer_test.cc optim_test.cc
          distributed_test.cc
  DEPS d3p::train d3p::dataset ${TORCH_LIBRARIES})
target_include_directories(train_test SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
set_property(TARGET train_test APPEND PROPERTY COMPILE_DEFINITIONS
             D3P_PYTHON="/usr/bin/python3")
# distributed_test.cc starts the d3p binary as 1 and 2 processes (torchrun-style variables).
add_dependencies(train_test d3p)
# d3p train's SIGTERM/SIGINT handling (the CLI owns the signals; the library takes a stop flag).
add_test(NAME train_signals COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/signal_test.sh
         $<TARGET_FILE:d3p>)
set_tests_properties(train_signals PROPERTIES LABELS train TIMEOUT 300)
# d3p train's flags, configs, presets (a relocated binary) and damaged checkpoints (issue 21).
add_test(NAME train_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:d3p>
         ${PROJECT_SOURCE_DIR})
set_tests_properties(train_cli PROPERTIES LABELS train TIMEOUT 300)
