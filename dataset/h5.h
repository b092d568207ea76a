// Internal: RAII for HDF5 handles and the few typed helpers the dataset code needs.
// Every failure throws std::runtime_error naming the file and the HDF5 object.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace d3p::dataset::internal {

// Owns one hid_t and closes it with the matching H5*close.
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = H5I_INVALID_HID; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      Reset();
      id_ = o.id_;
      o.id_ = H5I_INVALID_HID;
    }
    return *this;
  }
  ~Handle() { Reset(); }
  void Reset();
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  operator hid_t() const { return id_; }  // NOLINT: handles pass straight into the C API

 private:
  hid_t id_ = H5I_INVALID_HID;
};

// Silences HDF5's own error printing once per process and registers the zstd filter.
void InitHdf5();
// Registers the zstd filter (id 32015) in this process. Idempotent.
void RegisterZstdFilter();

// The global HDF5 lock d3p takes around every HDF5 call made from reader threads. The library
// is also built thread-safe, but taking our own lock keeps a sequence of calls atomic.
std::mutex& Hdf5Mutex();

[[noreturn]] void Fail(const std::string& file, const std::string& object, const std::string& what);

// Opens a file read-only (or read-write); throws "FILE: not an HDF5 file or truncated".
Handle OpenFile(const std::string& path, bool writable);
bool Exists(hid_t loc, const std::string& path);
Handle OpenDataset(hid_t file, const std::string& file_name, const std::string& path);
// Dataset shape.
std::vector<hsize_t> Shape(hid_t dset);

// Whole-dataset reads into vectors (checks dtype class and size).
std::vector<float> ReadFloats(hid_t file, const std::string& file_name, const std::string& path);
std::vector<int64_t> ReadInt64s(hid_t file, const std::string& file_name, const std::string& path);
std::vector<int8_t> ReadInt8s(hid_t file, const std::string& file_name, const std::string& path);
std::vector<std::string> ReadStrings(hid_t file, const std::string& file_name,
                                     const std::string& path);
std::string ReadStringScalar(hid_t file, const std::string& file_name, const std::string& path);

// Attributes on an object (path "/" for the root).
bool HasAttr(hid_t file, const std::string& obj, const std::string& name);
std::string ReadAttrString(hid_t file, const std::string& file_name, const std::string& obj,
                           const std::string& name);
int64_t ReadAttrInt(hid_t file, const std::string& file_name, const std::string& obj,
                    const std::string& name);
double ReadAttrDouble(hid_t file, const std::string& file_name, const std::string& obj,
                      const std::string& name);
void WriteAttrString(hid_t loc, const std::string& name, const std::string& value);
void WriteAttrInt(hid_t loc, const std::string& name, int64_t value);
void WriteAttrDouble(hid_t loc, const std::string& name, double value);

// Creates intermediate groups of `path` as needed.
Handle CreateGroups(hid_t file, const std::string& path);
// Dataset creation property list with no time tracking (byte-identical files).
Handle DatasetCreateProps();
// Writes a small contiguous 1-D or 2-D dataset (replacing it if present).
void WriteFloats(hid_t file, const std::string& path, const std::vector<float>& data,
                 std::vector<hsize_t> dims);
void WriteInt64s(hid_t file, const std::string& path, const std::vector<int64_t>& data);
void WriteInt8s(hid_t file, const std::string& path, const std::vector<int8_t>& data);
void WriteStrings(hid_t file, const std::string& path, const std::vector<std::string>& data);
void WriteStringScalar(hid_t file, const std::string& path, const std::string& value);
void DeleteIfExists(hid_t file, const std::string& path);

// zstd of a buffer (for H5Dwrite_chunk) and its inverse with the expected size check.
std::vector<uint8_t> ZstdCompress(const uint8_t* data, size_t size, int level);
void ZstdDecompress(const uint8_t* data, size_t size, uint8_t* out, size_t out_size);

// File helpers for atomic writes.
void CopyFile(const std::string& from, const std::string& to);
void FsyncAndRename(const std::string& from, const std::string& to);
int64_t FileSize(const std::string& path);

}  // namespace d3p::dataset::internal
