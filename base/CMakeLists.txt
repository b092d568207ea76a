# d3p::base -- the shared plumbing: atomic file replacement, file identity and kind, whole-file
# reads, PNG encoding, the plot rasteriser with its bitmap font, SplitList, number formatting,
# Median, Stopwatch, the Wilson interval and the binary's version: standard library and zlib only
# (base/base.h); and the strict-YAML checks of d3p's own YAML files (base/yaml.h, yaml-cpp).
d3p_module(base
  SOURCES atomic.cc files.cc png.cc plot.cc font.cc timing.cc text.cc stats.cc version.cc yaml.cc
  PUBLIC_DEPS yaml-cpp
  PRIVATE_DEPS ZLIB::ZLIB)
