d3p_test(base
  SOURCES atomic_test.cc files_test.cc png_test.cc plot_test.cc timing_test.cc stats_test.cc
    text_test.cc yaml_test.cc
  DEPS d3p::base ZLIB::ZLIB)
