# d3p::model -- the networks, schedule, losses, checkpoints and tensor files (LibTorch). Its
# public headers: model/config.h (no torch; its names are in d3p::model_config, which builds
# without LibTorch for export's torch-free core) and model/model.h (torch). Depends on LibTorch,
# the standard library, d3p::base, nlohmann_json (header-only) and zlib (the checkpoint's zip
# CRCs): it builds against any LibTorch.
d3p_module(model_config SOURCES config.cc PRIVATE_DEPS d3p::base)
if(D3P_WITH_TORCH)
  d3p_module(model
    SOURCES schedule.cc networks.cc losses.cc flops.cc checkpoint.cc tensor_file.cc
    PUBLIC_DEPS d3p::model_config ${TORCH_LIBRARIES}
    PRIVATE_DEPS d3p::base nlohmann_json::nlohmann_json ZLIB::ZLIB)
  target_include_directories(d3p_model SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
endif()
