# d3p::model: shapes and parameter counts, gradient flow, the schedule and the reverse step, the
# draws (the presets come from train's configs/), damaged checkpoints.
d3p_test(model
  SOURCES model_test.cc schedule_test.cc checkpoint_test.cc flops_test.cc
  DEPS d3p::model d3p::train ${TORCH_LIBRARIES})
target_include_directories(model_test SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
