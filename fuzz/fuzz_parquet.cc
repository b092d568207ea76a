// libFuzzer target: the parquet reader (interop/parquet.h) on arbitrary bytes as a whole file:
// the footer (thrift compact protocol), the schema tree, and every readable column decoded
// (dictionary / data page v1 / v2, levels, PLAIN and dictionary values, snappy / zstd / gzip).
// Every input must open and read or throw std::runtime_error: no crash, no leak, no read past
// the input, no allocation past the reader's bounds (columns capped at 2^20 values here).
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "interop/parquet.h"

namespace pq = d3p::interop::parquet;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    auto r = pq::Reader::OpenBytes(std::string(reinterpret_cast<const char*>(data), size),
                                   "fuzz.parquet", int64_t{1} << 20);
    r->Metadata("huggingface");
    for (const pq::ColumnInfo& c : r->columns()) {
      try {
        pq::Column col = r->Read(c.name);
        if (col.info.list && col.offsets.size() != static_cast<size_t>(col.rows) + 1)
          __builtin_trap();
        if (!col.valid.empty() && col.valid.size() != static_cast<size_t>(col.rows))
          __builtin_trap();
      } catch (const std::runtime_error&) {
      }
    }
    for (const auto& u : r->unsupported()) {
      try {
        r->Read(u.first);
        __builtin_trap();  // an unsupported column must not read
      } catch (const std::runtime_error&) {
      }
    }
  } catch (const std::runtime_error&) {
  }
  return 0;
}
