// Names of parquet::Type and parquet::Codec.
#include "interop/parquet.h"

#include <stdexcept>
#include <string>

namespace d3p::interop::parquet {

const char* Name(Type t) {
  switch (t) {
    case Type::kBool:
      return "bool";
    case Type::kInt32:
      return "int32";
    case Type::kInt64:
      return "int64";
    case Type::kFloat:
      return "float";
    case Type::kDouble:
      return "double";
    case Type::kString:
      return "string";
  }
  return "?";
}

const char* Name(Codec c) {
  switch (c) {
    case Codec::kNone:
      return "none";
    case Codec::kSnappy:
      return "snappy";
    case Codec::kZstd:
      return "zstd";
    case Codec::kGzip:
      return "gzip";
  }
  return "?";
}

Codec ParseCodec(const std::string& name) {
  for (Codec c : {Codec::kNone, Codec::kSnappy, Codec::kZstd, Codec::kGzip})
    if (name == Name(c)) return c;
  if (name == "uncompressed") return Codec::kNone;
  throw std::invalid_argument("unknown parquet codec '" + name +
                              "' (expected none, snappy, zstd or gzip)");
}

}  // namespace d3p::interop::parquet
