# d3p::base -- the shared plumbing: atomic file replacement, file identity and kind, whole-file
# reads, PNG encoding, the plot rasteriser with its bitmap font, SplitList, number formatting,
# Median, Stopwatch, the Wilson interval and the binary's version. Standard library and zlib only.
d3p_module(base
  SOURCES atomic.cc files.cc png.cc plot.cc font.cc timing.cc text.cc stats.cc version.cc
  PRIVATE_DEPS ZLIB::ZLIB)
