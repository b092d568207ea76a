// The RLE / bit-packed hybrid of definition / repetition levels, dictionary indices and RLE
// booleans: runs of `varint(count << 1)` + one value in ceil(bit_width / 8) bytes, and
// bit-packed groups of 8 values, `varint(groups << 1 | 1)` + groups * bit_width bytes, LSB first.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "interop/thrift_parquet.h"

namespace d3p::interop::parquet::internal {

int BitWidth(uint64_t max_value) {
  int w = 0;
  while (max_value) ++w, max_value >>= 1;
  return w;
}

void DecodeHybrid(const uint8_t* data, size_t size, int bit_width, size_t count,
                  std::vector<uint32_t>* out) {
  if (bit_width < 0 || bit_width > 32)
    throw std::runtime_error("RLE: bit width " + std::to_string(bit_width) + " out of range");
  const size_t value_bytes = (bit_width + 7) / 8;
  const uint64_t mask = bit_width == 32 ? 0xffffffffu : (uint64_t{1} << bit_width) - 1;
  size_t pos = 0, need = count;
  while (need > 0) {
    if (pos >= size)
      throw std::runtime_error("RLE: data ends " + std::to_string(need) + " values short of " +
                               std::to_string(count));
    uint64_t header = 0;
    for (int shift = 0;; shift += 7) {
      if (pos >= size || shift > 63) throw std::runtime_error("RLE: truncated run header");
      uint8_t b = data[pos++];
      header |= static_cast<uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) break;
    }
    if (header & 1) {
      uint64_t groups = header >> 1;
      if (groups > need / 8 + 1) groups = need / 8 + 1;  // values past `count` are padding
      const size_t take = static_cast<size_t>(std::min<uint64_t>(groups * 8, need));
      const uint64_t bytes = (static_cast<uint64_t>(take) * bit_width + 7) / 8;
      if (bytes > size - pos) throw std::runtime_error("RLE: bit-packed run past the end");
      uint64_t buf = 0;
      int bits = 0;
      const uint8_t* p = data + pos;
      for (size_t i = 0; i < take; ++i) {
        while (bits < bit_width) {
          buf |= static_cast<uint64_t>(*p++) << bits;
          bits += 8;
        }
        out->push_back(static_cast<uint32_t>(buf & mask));
        buf >>= bit_width;
        bits -= bit_width;
      }
      // The run occupies all its groups' bytes, whatever part of them was needed.
      const uint64_t all_groups = header >> 1;
      if (all_groups > size)
        pos = size;  // more groups than bytes: the run ends the data
      else
        pos += static_cast<size_t>(std::min<uint64_t>(all_groups * bit_width, size - pos));
      need -= take;
    } else {
      const uint64_t run = header >> 1;
      if (value_bytes > size - pos) throw std::runtime_error("RLE: run value past the end");
      uint64_t v = 0;
      for (size_t i = 0; i < value_bytes; ++i) v |= static_cast<uint64_t>(data[pos + i]) << (8 * i);
      pos += value_bytes;
      if (v > mask) throw std::runtime_error("RLE: run value wider than the bit width");
      const size_t take = static_cast<size_t>(std::min<uint64_t>(run, need));
      out->insert(out->end(), take, static_cast<uint32_t>(v));
      need -= take;
    }
  }
}

namespace {

void PutVarint(uint64_t v, std::string* out) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

void FlushLiterals(std::vector<uint32_t>* lit, int bit_width, std::string* out) {
  if (lit->empty()) return;
  while (lit->size() % 8) lit->push_back(0);  // only the last run is padded
  PutVarint((lit->size() / 8) << 1 | 1, out);
  uint64_t buf = 0;
  int bits = 0;
  for (uint32_t v : *lit) {
    buf |= static_cast<uint64_t>(v) << bits;
    bits += bit_width;
    while (bits >= 8) {
      out->push_back(static_cast<char>(buf & 0xff));
      buf >>= 8;
      bits -= 8;
    }
  }
  if (bits > 0) out->push_back(static_cast<char>(buf & 0xff));
  lit->clear();
}

}  // namespace

void EncodeHybrid(const std::vector<uint32_t>& values, int bit_width, std::string* out) {
  const size_t value_bytes = (bit_width + 7) / 8;
  std::vector<uint32_t> lit;
  size_t i = 0;
  while (i < values.size()) {
    size_t run = 1;
    while (i + run < values.size() && values[i + run] == values[i]) ++run;
    if (run >= 8 && lit.size() % 8 == 0) {
      FlushLiterals(&lit, bit_width, out);
      PutVarint(static_cast<uint64_t>(run) << 1, out);
      for (size_t b = 0; b < value_bytes; ++b)
        out->push_back(static_cast<char>(values[i] >> (8 * b)));
      i += run;
    } else {
      lit.push_back(values[i++]);
    }
  }
  FlushLiterals(&lit, bit_width, out);
}

}  // namespace d3p::interop::parquet::internal
