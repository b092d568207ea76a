// Internal: bounds-checked little-endian reading of byte buffers (container records, message
// payloads). Every read checks the remaining size first and throws std::runtime_error naming
// what was being read and at which offset, so malformed input can never be read out of bounds.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

namespace d3p::ingest::internal {

class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}

  size_t pos() const { return pos_; }
  size_t size() const { return size_; }
  size_t remaining() const { return size_ - pos_; }
  const uint8_t* here() const { return data_ + pos_; }

  void Need(size_t n, const char* what) const {
    if (n > size_ - pos_)
      throw std::runtime_error(std::string("truncated: ") + what + " needs " + std::to_string(n) +
                               " bytes at offset " + std::to_string(pos_) + ", " +
                               std::to_string(size_ - pos_) + " left");
  }
  void Skip(size_t n, const char* what) {
    Need(n, what);
    pos_ += n;
  }
  const uint8_t* Take(size_t n, const char* what) {
    Need(n, what);
    const uint8_t* p = data_ + pos_;
    pos_ += n;
    return p;
  }
  uint8_t U8(const char* what) { return *Take(1, what); }
  uint16_t U16(const char* what) {
    const uint8_t* p = Take(2, what);
    return static_cast<uint16_t>(p[0] | (p[1] << 8));
  }
  uint32_t U32(const char* what) {
    const uint8_t* p = Take(4, what);
    return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
           (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
  }
  uint64_t U64(const char* what) {
    uint64_t lo = U32(what);
    uint64_t hi = U32(what);
    return lo | (hi << 32);
  }
  // uint32 byte length + bytes.
  std::string String32(const char* what) {
    uint32_t n = U32(what);
    const uint8_t* p = Take(n, what);
    return std::string(reinterpret_cast<const char*>(p), n);
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

inline uint32_t LoadU32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
inline uint64_t LoadU64(const uint8_t* p) {
  return static_cast<uint64_t>(LoadU32(p)) | (static_cast<uint64_t>(LoadU32(p + 4)) << 32);
}

}  // namespace d3p::ingest::internal
