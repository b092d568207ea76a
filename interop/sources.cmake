# Sources of d3p::interop, one line per part.
file(GLOB _parquet CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/parquet*.cc ${CMAKE_CURRENT_LIST_DIR}/thrift*.cc)
file(GLOB _video CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/video*.cc)
file(GLOB _lerobot CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/lerobot*.cc)
list(APPEND D3P_INTEROP_SOURCES ${_parquet} ${_video} ${_lerobot})
