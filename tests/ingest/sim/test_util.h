// Helpers for the sim-ingest tests: temp dirs, running the python fixtures and judges.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "ingest/ingest.h"

namespace d3p::ingest::testing {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = std::string(D3P_BINARY_DIR) + "/test-tmp-sim-XXXXXX";
    path_ = mkdtemp(tmpl.data());
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Runs `fixtures.py ARGS` under /usr/bin/python3 (Debian's numpy, h5py, OpenCV) with d3p's zstd
// plugin on HDF5_PLUGIN_PATH; returns the exit status.
inline int Fixture(const std::string& args) {
  std::string cmd = "HDF5_PLUGIN_PATH=" + std::string(D3P_BINARY_DIR) +
                    "/hdf5-plugins /usr/bin/python3 " + D3P_SIM_FIXTURES + " " + args;
  int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

inline IngestOptions Options(const std::string& input, const std::string& output, int size) {
  IngestOptions o;
  o.inputs = {input};
  o.output = output;
  o.image_size = size;
  o.writer.horizon = 2;
  o.writer.chunk = 3;
  o.writer.threads = 1;
  return o;
}

}  // namespace d3p::ingest::testing
