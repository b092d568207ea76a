// Internal: the small read-only HDF5 toolkit the robomimic, ALOHA and D3P readers share. RAII
// handles; every failure throws std::runtime_error "FILE: OBJECT: problem". HDF5 types stay in
// this header's users (.cc files of ingest/sim only).
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

#include "dataset/dataset.h"

namespace d3p::ingest::internal::sim::h5 {

// Owns one HDF5 identifier (file, group, dataset, dataspace, type, attribute).
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle();
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
};

// An open read-only file and its path (for messages).
struct File {
  std::string path;
  Handle id;
};

File Open(const std::string& path);
// True when every component of `path` ("/a/b/c") exists.
bool Exists(const File& f, const std::string& path);
bool IsGroup(const File& f, const std::string& path);
bool IsDataset(const File& f, const std::string& path);
// Names of a group's members in natural order.
std::vector<std::string> Children(const File& f, const std::string& group);
// Dimensions of a dataset.
std::vector<int64_t> Dims(const File& f, const std::string& dataset);
// True when the dataset holds 1-byte unsigned integers.
bool IsUint8(const File& f, const std::string& dataset);
// The whole dataset converted to float32, C order; *dims gets its shape.
std::vector<float> ReadFloats(const File& f, const std::string& dataset, std::vector<int64_t>* dims);
// Rows [row, row + count) (first dimension) of a uint8 dataset: count * prod(dims[1:]) bytes.
std::vector<uint8_t> ReadRowsU8(const File& f, const std::string& dataset, int64_t row,
                                int64_t count);
// A 2-D int dataset converted to int64, C order.
std::vector<int64_t> ReadInt64s(const File& f, const std::string& dataset, std::vector<int64_t>* dims);
// Fixed- or variable-length string dataset (1-D) as strings.
std::vector<std::string> ReadStrings(const File& f, const std::string& dataset);
// A string attribute of object `obj`; found = false when absent.
std::string ReadStringAttr(const File& f, const std::string& obj, const std::string& name,
                           bool* found);
// A scalar bool/int attribute (numpy bool is an HDF5 enum); `fallback` when absent.
bool ReadBoolAttr(const File& f, const std::string& obj, const std::string& name, bool fallback);

// Appends the first `frames` images of camera dataset `dataset` to `cam` (resized as
// AppendFrame does). Layouts: uint8 [T, H, W, 3] RGB, or uint8 [T, L] holding one JPEG/PNG per
// row zero-padded to L (ACT++ / mobile-ALOHA `compress`; decoded as their loader does, the
// padding ignored by the decoder). Reads blocks of rows of at most ~64 MB.
void AppendCamera(const File& f, const std::string& dataset, int64_t frames, int size,
                  dataset::CameraFrames* cam);

}  // namespace d3p::ingest::internal::sim::h5
