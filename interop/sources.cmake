# Sources of d3p::interop, one line per part.
file(GLOB _parquet CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/parquet*.cc ${CMAKE_CURRENT_LIST_DIR}/thrift*.cc)
file(GLOB _video CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/video*.cc)
file(GLOB _lerobot CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/lerobot*.cc)
# The foreign episode sources (interop/foreign.h) and the RLBench writer.
set(_foreign foreign_formats.cc foreign_common.cc natural_order.cc episode_files.cc aloha.cc d3p_hdf5.cc
    robomimic.cc rlbench.cc rlbench_write.cc pickle.cc zarr.cc zarr_array.cc zarr_store.cc)
list(TRANSFORM _foreign PREPEND ${CMAKE_CURRENT_LIST_DIR}/)
# Byte and image decoding shared with ingest (interop/codec.h, interop/image.h).
set(_decode ${CMAKE_CURRENT_LIST_DIR}/codec.cc ${CMAKE_CURRENT_LIST_DIR}/png.cc)
list(APPEND D3P_INTEROP_SOURCES ${_parquet} ${_video} ${_lerobot} ${_foreign} ${_decode})
