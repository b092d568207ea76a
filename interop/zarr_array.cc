#include "interop/zarr_array.h"

#include <blosc.h>
#include <lz4.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "interop/codec.h"

namespace d3p::interop::internal::zarr {
namespace {

using json = nlohmann::json;

const char* const kCompressors[] = {"blosc", "zstd", "lz4", "zlib", "gzip", "bz2"};

std::string Shape(const std::vector<int64_t>& v) {
  std::string s;
  for (int64_t d : v) s += (s.empty() ? "" : ", ") + std::to_string(d);
  return "[" + s + "]";
}

std::vector<int64_t> Dims(const json& j, const char* field, bool positive, const std::string& w) {
  auto it = j.find(field);
  if (it == j.end() || !it->is_array())
    throw std::runtime_error(w + ": '" + field + "' is missing or not a list");
  std::vector<int64_t> out;
  for (const json& d : *it) {
    if (!d.is_number_integer() || d.get<int64_t>() < (positive ? 1 : 0) ||
        d.get<int64_t>() > (int64_t{1} << 40))
      throw std::runtime_error(w + ": '" + field + "' holds " + d.dump() + ", expected integers " +
                               (positive ? ">= 1" : ">= 0"));
    out.push_back(d.get<int64_t>());
  }
  return out;
}

uint16_t FloatToHalf(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  uint32_t sign = (x >> 16) & 0x8000u, exp = (x >> 23) & 0xff, man = x & 0x7fffffu;
  if (exp == 0xff) return static_cast<uint16_t>(sign | 0x7c00u | (man ? 0x200u : 0));
  int e = static_cast<int>(exp) - 127 + 15;
  if (e >= 31) return static_cast<uint16_t>(sign | 0x7c00u);
  if (e <= 0) {
    if (e < -10) return static_cast<uint16_t>(sign);
    man |= 0x800000u;
    uint32_t shift = static_cast<uint32_t>(14 - e);
    uint32_t half = man >> shift;
    if ((man >> (shift - 1)) & 1) ++half;  // round half up (fill values only)
    return static_cast<uint16_t>(sign | half);
  }
  uint32_t half = sign | (static_cast<uint32_t>(e) << 10) | (man >> 13);
  if (man & 0x1000u) ++half;
  return static_cast<uint16_t>(half);
}

float HalfToFloat(uint16_t h) {
  uint32_t sign = (h & 0x8000u) << 16, exp = (h >> 10) & 0x1f, man = h & 0x3ffu;
  uint32_t x;
  if (exp == 0) {
    if (man == 0) {
      x = sign;
    } else {  // subnormal
      int e = -1;
      do {
        ++e;
        man <<= 1;
      } while (!(man & 0x400u));
      x = sign | (static_cast<uint32_t>(127 - 15 - e) << 23) | ((man & 0x3ffu) << 13);
    }
  } else if (exp == 31) {
    x = sign | 0x7f800000u | (man << 13);
  } else {
    x = sign | ((exp + 127 - 15) << 23) | (man << 13);
  }
  float f;
  std::memcpy(&f, &x, 4);
  return f;
}

// One element's bytes in stored order from a little-endian native value.
template <typename T>
std::vector<uint8_t> Element(T v, bool big_endian) {
  std::vector<uint8_t> b(sizeof(T));
  std::memcpy(b.data(), &v, sizeof(T));
  if (big_endian) std::reverse(b.begin(), b.end());
  return b;
}

std::vector<uint8_t> FillBytes(const json& fv, const ArrayMeta& m, const std::string& w) {
  const bool be = m.big_endian;
  if (m.kind == 'f') {
    double d;
    if (fv.is_number())
      d = fv.get<double>();
    else if (fv == "NaN")
      d = std::numeric_limits<double>::quiet_NaN();
    else if (fv == "Infinity")
      d = std::numeric_limits<double>::infinity();
    else if (fv == "-Infinity")
      d = -std::numeric_limits<double>::infinity();
    else
      throw std::runtime_error(w + ": fill_value " + fv.dump() + " is not a number");
    if (m.itemsize == 2) return Element(FloatToHalf(static_cast<float>(d)), be);
    if (m.itemsize == 4) return Element(static_cast<float>(d), be);
    return Element(d, be);
  }
  int64_t v;
  if (fv.is_boolean())
    v = fv.get<bool>();
  else if (fv.is_number_unsigned())
    v = static_cast<int64_t>(fv.get<uint64_t>());
  else if (fv.is_number_integer())
    v = fv.get<int64_t>();
  else if (fv.is_number_float() && std::floor(fv.get<double>()) == fv.get<double>() &&
           std::abs(fv.get<double>()) < 9.2e18)
    v = static_cast<int64_t>(fv.get<double>());
  else
    throw std::runtime_error(w + ": fill_value " + fv.dump() + " is not an integer");
  switch (m.itemsize) {
    case 1:
      return {static_cast<uint8_t>(v)};
    case 2:
      return Element(static_cast<uint16_t>(v), be);
    case 4:
      return Element(static_cast<uint32_t>(v), be);
    default:
      return Element(static_cast<uint64_t>(v), be);
  }
}

void Blosc(const uint8_t* data, size_t size, uint8_t* dst, size_t n) {
  size_t nbytes = 0;
  if (size < BLOSC_MIN_HEADER_LENGTH)
    throw std::runtime_error("blosc: " + std::to_string(size) +
                             " bytes, shorter than a header (truncated)");
  if (blosc_cbuffer_validate(data, size, &nbytes) != 0)
    throw std::runtime_error("blosc: not a valid blosc buffer of " + std::to_string(size) +
                             " bytes (truncated or corrupt)");
  if (nbytes != n)
    throw std::runtime_error("blosc: decompresses to " + std::to_string(nbytes) +
                             " bytes, expected " + std::to_string(n));
  size_t typesize = 0;
  int flags = 0;
  blosc_cbuffer_metainfo(data, &typesize, &flags);
  if (!(flags & BLOSC_MEMCPYED)) {
    // The library name ("BloscLZ", "LZ4", "Zstd") lower-cased is the compressor's name.
    const char* lib = blosc_cbuffer_complib(data);
    std::string cname = lib ? lib : "";
    for (char& c : cname) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (!lib || blosc_compname_to_compcode(cname.c_str()) < 0) {
      // Names the inner codec the buffer was written with when the linked libblosc lacks it.
      std::string name = lib ? lib : "unknown";
      throw std::runtime_error("blosc: inner codec " + name + " is not in this libblosc (it has " +
                               blosc_list_compressors() + ")");
    }
  }
  if (n == 0) return;
  int r = blosc_decompress_ctx(data, dst, n, 1);
  if (r < 0 || static_cast<size_t>(r) != n)
    throw std::runtime_error("blosc: corrupt data (decompress returned " + std::to_string(r) + ")");
}

void Lz4(const uint8_t* data, size_t size, uint8_t* dst, size_t n) {
  if (size < 4)
    throw std::runtime_error("lz4: " + std::to_string(size) + " bytes, no size header (truncated)");
  uint32_t declared = LoadU32(data);
  if (declared != n)
    throw std::runtime_error("lz4: header declares " + std::to_string(declared) +
                             " bytes, expected " + std::to_string(n));
  if (n > 255 * static_cast<uint64_t>(size) + 16 || size - 4 > 0x7fffffff)
    throw std::runtime_error("lz4: " + std::to_string(size) + " compressed bytes cannot hold " +
                             std::to_string(n) + " (truncated)");
  if (n == 0) return;
  int r = LZ4_decompress_safe(reinterpret_cast<const char*>(data + 4), reinterpret_cast<char*>(dst),
                              static_cast<int>(size - 4), static_cast<int>(n));
  if (r < 0) throw std::runtime_error("lz4: corrupt or truncated block");
  if (static_cast<size_t>(r) != n)
    throw std::runtime_error("lz4: decompresses to " + std::to_string(r) + " bytes, expected " +
                             std::to_string(n));
}

// Reads element i of `raw` as T (stored byte order -> native).
template <typename T>
T Load(const uint8_t* p, bool big_endian) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (big_endian) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

double ElementAsDouble(const ArrayMeta& m, const uint8_t* p) {
  const bool be = m.big_endian;
  switch (m.kind) {
    case 'f':
      if (m.itemsize == 2) return HalfToFloat(Load<uint16_t>(p, be));
      if (m.itemsize == 4) return Load<float>(p, be);
      return Load<double>(p, be);
    case 'b':
      return *p != 0;
    case 'i':
      switch (m.itemsize) {
        case 1:
          return static_cast<int8_t>(*p);
        case 2:
          return Load<int16_t>(p, be);
        case 4:
          return Load<int32_t>(p, be);
        default:
          return static_cast<double>(Load<int64_t>(p, be));
      }
    default:
      switch (m.itemsize) {
        case 1:
          return *p;
        case 2:
          return Load<uint16_t>(p, be);
        case 4:
          return Load<uint32_t>(p, be);
        default:
          return static_cast<double>(Load<uint64_t>(p, be));
      }
  }
}

// .zarray's "dtype": '<', '>' or '|', then b, i, u or f, then the item size in bytes.
void ParseDtype(const json& j, const std::string& w, ArrayMeta* m) {
  auto dt = j.find("dtype");
  if (dt == j.end()) throw std::runtime_error(w + ": 'dtype' is missing");
  if (!dt->is_string())
    throw std::runtime_error(w + ": structured dtype " + dt->dump() + " is not supported");
  m->dtype = dt->get<std::string>();
  const std::string& d = m->dtype;
  bool ok = d.size() >= 3 && (d[0] == '<' || d[0] == '>' || d[0] == '|') &&
            std::string("biuf").find(d[1]) != std::string::npos &&
            d.find_first_not_of("0123456789", 2) == std::string::npos && d.size() <= 4;
  if (ok) {
    m->kind = d[1];
    m->itemsize = std::stoi(d.substr(2));
    m->big_endian = d[0] == '>';
    ok = (m->kind == 'b' && m->itemsize == 1) ||
         ((m->kind == 'i' || m->kind == 'u') &&
          (m->itemsize == 1 || m->itemsize == 2 || m->itemsize == 4 || m->itemsize == 8)) ||
         (m->kind == 'f' && (m->itemsize == 2 || m->itemsize == 4 || m->itemsize == 8));
    if (d[0] == '|' && m->itemsize != 1) ok = false;
  }
  if (!ok)
    throw std::runtime_error(w + ": dtype '" + d +
                             "' is not supported (bool, int, uint and float " +
                             "of 1-8 bytes are)");
}

// .zarray's "compressor" (one d3p decodes, or none) and "filters" (none are supported).
void ParseCodecs(const json& j, const std::string& w, ArrayMeta* m) {
  auto comp = j.find("compressor");
  if (comp != j.end() && !comp->is_null()) {
    if (!comp->is_object() || !comp->contains("id") || !(*comp)["id"].is_string())
      throw std::runtime_error(w + ": compressor " + comp->dump() + " has no id");
    m->compressor = (*comp)["id"].get<std::string>();
    if (std::find(std::begin(kCompressors), std::end(kCompressors), m->compressor) ==
        std::end(kCompressors))
      throw std::runtime_error(w + ": compressor '" + m->compressor + "' is not supported by d3p " +
                               "(supported: blosc, zstd, lz4, zlib, gzip, bz2, none)");
  }
  auto filters = j.find("filters");
  if (filters != j.end() && !filters->is_null()) {
    if (!filters->is_array()) throw std::runtime_error(w + ": 'filters' is not a list");
    if (!filters->empty()) {
      std::string ids;
      for (const json& f : *filters)
        ids += (ids.empty() ? "" : ", ") +
               (f.is_object() && f.contains("id") ? f["id"].dump() : f.dump());
      throw std::runtime_error(w + ": filters " + ids +
                               " are not supported by d3p (no filters are)");
    }
  }
}

// Sets m->chunk_bytes, refusing chunks over kMaxEntryBytes, shapes past 2^62 bytes and chunks
// mostly outside a small array.
void SizeChunks(const std::string& w, ArrayMeta* m) {
  const std::string& d = m->dtype;
  unsigned __int128 chunk = static_cast<unsigned __int128>(m->itemsize), total = chunk;
  for (size_t k = 0; k < m->chunks.size(); ++k) {
    chunk *= static_cast<uint64_t>(m->chunks[k]);
    total *= static_cast<uint64_t>(m->shape[k]);
    if (chunk > kMaxEntryBytes)
      throw std::runtime_error(w + ": chunks " + Shape(m->chunks) + " of " + d + " exceed the " +
                               std::to_string(kMaxEntryBytes) + " bytes a chunk may hold");
    if (total > (static_cast<unsigned __int128>(1) << 62))
      throw std::runtime_error(w + ": shape " + Shape(m->shape) + " is too large");
  }
  m->chunk_bytes = static_cast<uint64_t>(chunk);
  // A chunk holds its whole shape even where it overhangs the array, so a few bytes of .zarray
  // can declare chunks far larger than the array (960 MB chunks for a 640-byte array) that each
  // read would allocate: a chunk over kReadFloorBytes must not be mostly outside the array.
  unsigned __int128 need = static_cast<unsigned __int128>(m->itemsize);
  for (size_t k = 0; k < m->chunks.size(); ++k)
    need *= static_cast<uint64_t>(std::max<int64_t>(1, std::min(m->chunks[k], m->shape[k])));
  if (m->chunk_bytes > kReadFloorBytes && chunk > need * kMaxChunkOverhang)
    throw std::runtime_error(
        w + ": chunks " + Shape(m->chunks) + " of " + d + " hold " +
        std::to_string(m->chunk_bytes) + " bytes, more than " + std::to_string(kMaxChunkOverhang) +
        " times what the shape " + Shape(m->shape) + " can need (" +
        std::to_string(static_cast<uint64_t>(need)) + " bytes): a damaged .zarray");
}

}  // namespace

ArrayMeta ParseArrayMeta(const std::string& text, const std::string& name,
                         const std::string& where) {
  const std::string w = where + ": " + name + "/.zarray";
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw std::runtime_error(w + ": not a JSON object");
  ArrayMeta m;
  m.name = name;
  auto fmt = j.find("zarr_format");
  if (fmt == j.end() || !fmt->is_number_integer() || fmt->get<int64_t>() != 2)
    throw std::runtime_error(w + ": zarr_format " + (fmt == j.end() ? "missing" : fmt->dump()) +
                             "; only zarr v2 stores are supported");
  m.shape = Dims(j, "shape", false, w);
  m.chunks = Dims(j, "chunks", true, w);
  if (m.chunks.size() != m.shape.size())
    throw std::runtime_error(w + ": chunks " + Shape(m.chunks) + " and shape " + Shape(m.shape) +
                             " differ in rank");
  ParseDtype(j, w, &m);
  auto order = j.find("order");
  if (order != j.end() && *order != "C" && *order != "F")
    throw std::runtime_error(w + ": order " + order->dump() + " is not \"C\" or \"F\"");
  m.fortran = order != j.end() && *order == "F";
  ParseCodecs(j, w, &m);
  auto sep = j.find("dimension_separator");
  if (sep != j.end() && !sep->is_null()) {
    if (*sep == ".")
      m.separator = '.';
    else if (*sep == "/")
      m.separator = '/';
    else
      throw std::runtime_error(w + ": dimension_separator " + sep->dump() + " is not '.' or '/'");
  }
  auto fv = j.find("fill_value");
  if (fv != j.end() && !fv->is_null()) {
    m.has_fill = true;
    m.fill = FillBytes(*fv, m, w);
  }
  SizeChunks(w, &m);
  return m;
}

void DecodeChunkInto(const ArrayMeta& m, const uint8_t* data, size_t size, uint8_t* dst,
                     const std::string& where, const std::string& key) {
  try {
    if (m.compressor.empty()) {
      if (size != m.chunk_bytes)
        throw std::runtime_error("uncompressed chunk holds " + std::to_string(size) +
                                 " bytes, expected " + std::to_string(m.chunk_bytes) +
                                 (size < m.chunk_bytes ? " (truncated)" : ""));
      std::memcpy(dst, data, size);
    } else if (m.compressor == "zstd" || m.compressor == "bz2" || m.compressor == "zlib" ||
               m.compressor == "gzip") {
      std::vector<uint8_t> out;
      Decompress(m.compressor, data, size, m.chunk_bytes, &out);
      std::memcpy(dst, out.data(), out.size());
    } else if (m.compressor == "blosc") {
      Blosc(data, size, dst, m.chunk_bytes);
    } else if (m.compressor == "lz4") {
      Lz4(data, size, dst, m.chunk_bytes);
    } else {
      throw std::runtime_error("compressor '" + m.compressor + "' is not supported");
    }
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(where + ": " + m.name + ": chunk " + key + ": " + e.what());
  }
}

std::vector<uint8_t> DecodeChunk(const ArrayMeta& m, const uint8_t* data, size_t size,
                                 const std::string& where, const std::string& key) {
  std::vector<uint8_t> out(m.chunk_bytes);
  DecodeChunkInto(m, data, size, out.data(), where, key);
  return out;
}

Array::Array(const Store& store, const std::string& name) : store_(store) {
  std::vector<uint8_t> text;
  if (!store.Get(name + "/.zarray", &text))
    throw std::runtime_error(store.path() + ": " + name + " is not a zarr array (no " + name +
                             "/.zarray)");
  meta_ = ParseArrayMeta(std::string(text.begin(), text.end()), name, store.path());
  const unsigned __int128 b = static_cast<unsigned __int128>(store.StoredBytes(name)) *
                              (meta_.compressor.empty() ? 1 : kMaxExpansion);
  max_read_bytes_ =
      std::max<uint64_t>(b > UINT64_MAX ? UINT64_MAX : static_cast<uint64_t>(b), kReadFloorBytes);
}

int64_t Array::row_elements() const {
  int64_t n = 1;
  for (size_t k = 1; k < meta_.shape.size(); ++k) n *= meta_.shape[k];
  return n;
}

void Array::CheckReadable(int64_t rows) const {
  const unsigned __int128 bytes =
      static_cast<unsigned __int128>(rows) * static_cast<uint64_t>(row_elements()) * meta_.itemsize;
  if (bytes > max_read_bytes_)
    throw std::runtime_error(store_.path() + ": " + meta_.name + ": rows [0, " +
                             std::to_string(rows) + ") of shape " + Shape(meta_.shape) +
                             " declare " + std::to_string(static_cast<uint64_t>(bytes)) +
                             " bytes, more than its chunk files can hold (" +
                             std::to_string(max_read_bytes_) + " bytes at most), a damaged store");
}

namespace {

// Element strides of a C-order array of `shape`.
std::vector<int64_t> COrderStrides(const std::vector<int64_t>& shape) {
  const size_t rank = shape.size();
  std::vector<int64_t> s(rank);
  s[rank - 1] = 1;
  for (size_t k = rank - 1; k-- > 0;) s[k] = s[k + 1] * shape[k + 1];
  return s;
}

// Element strides inside one chunk, in the array's order.
std::vector<int64_t> ChunkStrides(const ArrayMeta& m) {
  if (!m.fortran) return COrderStrides(m.chunks);
  const size_t rank = m.chunks.size();
  std::vector<int64_t> cs(rank);
  cs[0] = 1;
  for (size_t k = 1; k < rank; ++k) cs[k] = cs[k - 1] * m.chunks[k - 1];
  return cs;
}

// Steps `idx` to the next position of the box [lo, hi) over its first `dims` dimensions, the
// last fastest; false (idx back at lo) after the last position.
bool Step(std::vector<int64_t>* idx, const std::vector<int64_t>& lo, const std::vector<int64_t>& hi,
          size_t dims) {
  for (size_t k = dims; k-- > 0;) {
    if (++(*idx)[k] < hi[k]) return true;
    (*idx)[k] = lo[k];
  }
  return false;
}

// The part of chunk `g` inside rows [row, row + count) of the array: the box [lo, hi) in array
// coordinates, copied as runs of `run` elements over the dimensions below `inner`.
struct ChunkPart {
  std::vector<int64_t> lo, hi;
  size_t inner = 0;
  int64_t run = 1;
};

ChunkPart PartOf(const ArrayMeta& m, const std::vector<int64_t>& g, int64_t row, int64_t count,
                 const std::vector<int64_t>& out_shape) {
  const size_t rank = m.shape.size();
  ChunkPart p;
  p.lo.resize(rank);
  p.hi.resize(rank);
  for (size_t k = 0; k < rank; ++k) {
    int64_t o = g[k] * m.chunks[k];
    p.lo[k] = std::max(o, k == 0 ? row : 0);
    p.hi[k] = std::min(o + m.chunks[k], k == 0 ? row + count : m.shape[k]);
  }
  // C order: contiguous runs, merged over trailing dims the chunk and the output both span.
  p.inner = rank - 1;
  p.run = p.hi[p.inner] - p.lo[p.inner];
  if (m.fortran) {
    p.inner = rank;  // element by element
    p.run = 1;
  } else {
    while (p.inner > 0 && p.hi[p.inner] - p.lo[p.inner] == m.chunks[p.inner] &&
           m.chunks[p.inner] == out_shape[p.inner]) {
      --p.inner;
      p.run *= p.hi[p.inner] - p.lo[p.inner];
    }
  }
  return p;
}

// Where the rows read hold array position `a` (output strides `os`), in elements.
int64_t OutOffset(const std::vector<int64_t>& a, int64_t row, const std::vector<int64_t>& os) {
  int64_t off = (a[0] - row) * os[0];
  for (size_t k = 1; k < a.size(); ++k) off += a[k] * os[k];
  return off;
}

// Copies part `p` of chunk `g` (decoded at `src`) into the rows read (`out`).
void CopyPart(const ArrayMeta& m, const std::vector<int64_t>& g, const ChunkPart& p,
              const uint8_t* src, int64_t row, const std::vector<int64_t>& os,
              const std::vector<int64_t>& cs, uint8_t* out) {
  const size_t isz = static_cast<size_t>(m.itemsize);
  std::vector<int64_t> idx = p.lo;
  do {
    int64_t chunk_off = 0;
    for (size_t k = 0; k < idx.size(); ++k) chunk_off += (idx[k] - g[k] * m.chunks[k]) * cs[k];
    std::memcpy(out + static_cast<size_t>(OutOffset(idx, row, os)) * isz,
                src + static_cast<size_t>(chunk_off) * isz, static_cast<size_t>(p.run) * isz);
  } while (Step(&idx, p.lo, p.hi, p.inner));
}

// A whole chunk of fill_value, made once into *fill_chunk.
const uint8_t* FillChunk(const ArrayMeta& m, std::vector<uint8_t>* fill_chunk) {
  if (fill_chunk->empty()) {
    const size_t isz = static_cast<size_t>(m.itemsize);
    fill_chunk->resize(m.chunk_bytes);
    for (size_t i = 0; i < fill_chunk->size(); i += isz)
      std::memcpy(&(*fill_chunk)[i], m.fill.data(), isz);
  }
  return fill_chunk->data();
}

}  // namespace

std::vector<uint8_t> Array::ReadRows(int64_t row, int64_t count) const {
  const ArrayMeta& m = meta_;
  const std::string w = store_.path() + ": " + m.name;
  const size_t rank = m.shape.size();
  if (rank == 0) throw std::runtime_error(w + ": a 0-dimensional array has no rows");
  if (row < 0 || count < 0 || row + count > m.shape[0])
    throw std::runtime_error(w + ": rows [" + std::to_string(row) + ", " +
                             std::to_string(row + count) + ") are outside its " +
                             std::to_string(m.shape[0]) + " rows");
  const size_t isz = static_cast<size_t>(m.itemsize);
  std::vector<int64_t> out_shape = m.shape;
  out_shape[0] = count;
  std::vector<uint8_t> out(static_cast<size_t>(count * row_elements()) * isz);
  if (out.empty()) return out;
  // element strides of the output and of a chunk
  const std::vector<int64_t> os = COrderStrides(out_shape), cs = ChunkStrides(m);
  std::vector<int64_t> g0(rank), g_end(rank);  // chunk grid range [g0, g_end)
  g0[0] = row / m.chunks[0];
  g_end[0] = (row + count - 1) / m.chunks[0] + 1;
  for (size_t k = 1; k < rank; ++k) {
    g0[k] = 0;
    g_end[k] = (m.shape[k] + m.chunks[k] - 1) / m.chunks[k];
    if (m.shape[k] == 0) return out;
  }
  std::vector<uint8_t> fill_chunk, file;
  std::vector<int64_t> g = g0;
  do {
    std::string key;
    for (size_t k = 0; k < rank; ++k)
      key += (k ? std::string(1, m.separator) : "") + std::to_string(g[k]);
    const ChunkPart p = PartOf(m, g, row, count, out_shape);
    // A chunk file holds about the chunk's bytes at most (plus a compressor's small overhead;
    // a raw chunk of the wrong size gets its precise error from DecodeChunkInto): a larger one
    // (a zip entry declaring a GiB) is refused before it is read or inflated.
    const uint64_t max_file = m.chunk_bytes + m.chunk_bytes / 16 + 4096;
    const bool present = store_.GetAtMost(m.name + "/" + key, &file, max_file);
    if (present && p.inner == 0 && static_cast<uint64_t>(p.run) * isz == m.chunk_bytes) {
      // The whole chunk is one contiguous run of the output: decoded in place.
      DecodeChunkInto(m, file.data(), file.size(),
                      &out[static_cast<size_t>(OutOffset(p.lo, row, os)) * isz], store_.path(),
                      key);
    } else if (present) {
      const std::vector<uint8_t> decoded =
          DecodeChunk(m, file.data(), file.size(), store_.path(), key);
      CopyPart(m, g, p, decoded.data(), row, os, cs, out.data());
    } else {
      if (!m.has_fill)
        throw std::runtime_error(w + ": chunk " + key + " is missing and fill_value is null");
      CopyPart(m, g, p, FillChunk(m, &fill_chunk), row, os, cs, out.data());
    }
  } while (Step(&g, g0, g_end, rank));
  return out;
}

std::vector<float> ToFloats(const ArrayMeta& m, const std::vector<uint8_t>& raw) {
  std::vector<float> out(raw.size() / m.itemsize);
  if (m.kind == 'f' && m.itemsize == 4 && !m.big_endian) {
    std::memcpy(out.data(), raw.data(), out.size() * 4);
    return out;
  }
  for (size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<float>(ElementAsDouble(m, &raw[i * m.itemsize]));
  return out;
}

std::vector<int64_t> ToInt64s(const ArrayMeta& m, const std::vector<uint8_t>& raw) {
  std::vector<int64_t> out(raw.size() / m.itemsize);
  for (size_t i = 0; i < out.size(); ++i) {
    const uint8_t* p = &raw[i * m.itemsize];
    if (m.kind == 'i' && m.itemsize == 8)
      out[i] = Load<int64_t>(p, m.big_endian);
    else if (m.kind == 'u' && m.itemsize == 8)
      out[i] = static_cast<int64_t>(std::min<uint64_t>(Load<uint64_t>(p, m.big_endian), INT64_MAX));
    else
      out[i] = static_cast<int64_t>(ElementAsDouble(m, p));
  }
  return out;
}

std::vector<uint8_t> ToPixels(const ArrayMeta& m, std::vector<uint8_t> raw, int64_t* clamped) {
  if (m.itemsize == 1 && m.kind != 'i') return raw;
  std::vector<uint8_t> out(raw.size() / m.itemsize);
  for (size_t i = 0; i < out.size(); ++i) {
    double v = std::round(ElementAsDouble(m, &raw[i * m.itemsize]));
    if (!(v >= 0) || v > 255) {
      ++*clamped;
      v = v > 255 ? 255 : 0;
    }
    out[i] = static_cast<uint8_t>(v);
  }
  return out;
}

}  // namespace d3p::interop::internal::zarr
