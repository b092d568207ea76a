// Column chunks: pages (dictionary, data v1, data v2) -> levels and values -> rows.
#include <cstring>
#include <stdexcept>
#include <string>

#include "interop/thrift_parquet.h"

namespace d3p::interop::parquet::internal {
namespace {

constexpr int64_t kMaxPageValues = int64_t{1} << 24;  // far above any writer's page

[[noreturn]] void Fail(const std::string& what) { throw std::runtime_error(what); }

// Decoded values of one page (or the dictionary), stored as Column stores them.
struct Vals {
  std::vector<int64_t> i;
  std::vector<double> f;
  std::vector<std::string> s;
};

enum class Store { kInt, kFloat, kString };
Store StoreOf(Type t) {
  switch (t) {
    case Type::kFloat:
    case Type::kDouble:
      return Store::kFloat;
    case Type::kString:
      return Store::kString;
    default:
      return Store::kInt;
  }
}

size_t SizeOf(const Vals& v, Store s) {
  return s == Store::kInt ? v.i.size() : s == Store::kFloat ? v.f.size() : v.s.size();
}

void NeedBytes(uint64_t need, size_t have, size_t count) {
  if (need > have)
    Fail("page values: " + std::to_string(count) + " values need " + std::to_string(need) +
         " bytes, the page holds " + std::to_string(have));
}

void DecodePlain(const LeafSpec& leaf, const uint8_t* p, size_t n, size_t count, Vals* out) {
  switch (leaf.physical) {
    case kBoolean:
      NeedBytes((static_cast<uint64_t>(count) + 7) / 8, n, count);
      for (size_t k = 0; k < count; ++k) out->i.push_back((p[k / 8] >> (k % 8)) & 1);
      return;
    case kInt32:
      NeedBytes(static_cast<uint64_t>(count) * 4, n, count);
      for (size_t k = 0; k < count; ++k) {
        int32_t v;
        std::memcpy(&v, p + 4 * k, 4);
        out->i.push_back(leaf.unsigned32 ? static_cast<int64_t>(static_cast<uint32_t>(v)) : v);
      }
      return;
    case kInt64:
      NeedBytes(static_cast<uint64_t>(count) * 8, n, count);
      for (size_t k = 0; k < count; ++k) {
        int64_t v;
        std::memcpy(&v, p + 8 * k, 8);
        out->i.push_back(v);
      }
      return;
    case kFloat:
      NeedBytes(static_cast<uint64_t>(count) * 4, n, count);
      for (size_t k = 0; k < count; ++k) {
        float v;
        std::memcpy(&v, p + 4 * k, 4);
        out->f.push_back(v);
      }
      return;
    case kDouble:
      NeedBytes(static_cast<uint64_t>(count) * 8, n, count);
      for (size_t k = 0; k < count; ++k) {
        double v;
        std::memcpy(&v, p + 8 * k, 8);
        out->f.push_back(v);
      }
      return;
    case kByteArray: {
      NeedBytes(static_cast<uint64_t>(count) * 4, n, count);
      size_t pos = 0;
      for (size_t k = 0; k < count; ++k) {
        if (n - pos < 4) Fail("page values: string " + std::to_string(k) + " runs past the page");
        uint32_t len;
        std::memcpy(&len, p + pos, 4);
        pos += 4;
        if (len > n - pos)
          Fail("page values: string " + std::to_string(k) + " of " + std::to_string(len) +
               " bytes runs past the page");
        out->s.emplace_back(reinterpret_cast<const char*>(p + pos), len);
        pos += len;
      }
      return;
    }
    default:
      Fail("physical type " + std::to_string(leaf.physical) + " is not supported");
  }
}

void DecodeValues(const LeafSpec& leaf, int encoding, const uint8_t* p, size_t n, size_t count,
                  const Vals* dict, Vals* out) {
  if (count == 0) return;
  const Store store = StoreOf(leaf.info.type);
  if (encoding == kPlain) return DecodePlain(leaf, p, n, count, out);
  if (encoding == kPlainDictionary || encoding == kRleDictionary) {
    if (!dict) Fail("dictionary-encoded page without a dictionary page");
    if (n < 1) Fail("dictionary-encoded page without its bit width");
    std::vector<uint32_t> idx;
    DecodeHybrid(p + 1, n - 1, p[0], count, &idx);
    const size_t size = SizeOf(*dict, store);
    for (uint32_t k : idx) {
      if (k >= size)
        Fail("dictionary index " + std::to_string(k) + " past the dictionary's " +
             std::to_string(size) + " entries");
      if (store == Store::kInt)
        out->i.push_back(dict->i[k]);
      else if (store == Store::kFloat)
        out->f.push_back(dict->f[k]);
      else
        out->s.push_back(dict->s[k]);
    }
    return;
  }
  if (encoding == kRle && leaf.physical == kBoolean) {
    if (n < 4) Fail("RLE booleans without their length");
    uint32_t len;
    std::memcpy(&len, p, 4);
    if (len > n - 4) Fail("RLE booleans: length " + std::to_string(len) + " runs past the page");
    std::vector<uint32_t> bits;
    DecodeHybrid(p + 4, len, 1, count, &bits);
    for (uint32_t b : bits) out->i.push_back(b);
    return;
  }
  Fail(std::string(EncodingName(encoding)) + " encoding is not supported");
}

// Data page v1 levels: a 4-byte length, then the hybrid.
void LevelsV1(const std::vector<uint8_t>& page, size_t* off, int max_level, int encoding,
              size_t count, const char* what, std::vector<uint32_t>* out) {
  if (encoding != kRle)
    Fail(std::string(what) + " levels in " + EncodingName(encoding) +
         " encoding are not supported");
  if (page.size() - *off < 4) Fail(std::string(what) + " levels: page too short for their length");
  uint32_t len;
  std::memcpy(&len, page.data() + *off, 4);
  *off += 4;
  if (len > page.size() - *off)
    Fail(std::string(what) + " levels: length " + std::to_string(len) + " runs past the page");
  DecodeHybrid(page.data() + *off, len, BitWidth(max_level), count, out);
  *off += len;
}

void Append(const Vals& v, Store store, size_t k, Column* col) {
  if (store == Store::kInt)
    col->i64.push_back(v.i[k]);
  else if (store == Store::kFloat)
    col->f64.push_back(v.f[k]);
  else
    col->str.push_back(v.s[k]);
}

void AppendDefault(Store store, Column* col) {
  if (store == Store::kInt)
    col->i64.push_back(0);
  else if (store == Store::kFloat)
    col->f64.push_back(0);
  else
    col->str.emplace_back();
}

size_t Count(const Column& col, Store store) {
  return store == Store::kInt     ? col.i64.size()
         : store == Store::kFloat ? col.f64.size()
                                  : col.str.size();
}

// Levels + values of one page -> rows of `col`.
void Assemble(const LeafSpec& leaf, const std::vector<uint32_t>& reps,
              const std::vector<uint32_t>& defs, size_t n, const Vals& vals, bool* chunk_started,
              Column* col, ChunkState* state) {
  const Store store = StoreOf(leaf.info.type);
  size_t k = 0;
  if (!leaf.info.list) {
    for (size_t i = 0; i < n; ++i) {
      const bool present = leaf.max_def == 0 || defs[i] == static_cast<uint32_t>(leaf.max_def);
      if (present)
        Append(vals, store, k++, col);
      else
        AppendDefault(store, col);
      if (leaf.info.optional) col->valid.push_back(present ? 1 : 0);
      if (!present) state->any_null = true;
      ++col->rows;
    }
    return;
  }
  for (size_t i = 0; i < n; ++i) {
    const uint32_t rep = reps.empty() ? 0 : reps[i];
    const int def = static_cast<int>(defs[i]);
    if (rep == 0) {
      if (state->row_open) col->offsets.push_back(static_cast<int64_t>(Count(*col, store)));
      state->row_open = true;
      ++col->rows;
      if (leaf.info.optional) col->valid.push_back(1);
    } else if (!*chunk_started) {
      Fail("the column chunk starts inside a row (repetition level " + std::to_string(rep) + ")");
    }
    *chunk_started = true;
    if (def <= leaf.empty_def) {
      if (rep != 0)
        Fail("a null or empty list inside a row (repetition level " + std::to_string(rep) + ")");
      if (def < leaf.empty_def) {
        if (!col->valid.empty()) col->valid.back() = 0;
        state->any_null = true;
      }
    } else if (def == leaf.max_def) {
      Append(vals, store, k++, col);
    } else {
      Fail("a null element inside a list is not supported");
    }
  }
}

// What DecodeChunk carries from page to page of one column chunk.
struct ChunkPages {
  ChunkPages(const LeafSpec& l, int c, Column* column, ChunkState* s)
      : leaf(l), codec(c), col(column), state(s) {}
  const LeafSpec& leaf;
  int codec;
  Column* col;
  ChunkState* state;
  Vals dict, vals;
  bool has_dict = false, chunk_started = false;
  std::vector<uint8_t> page;  // the current page, decompressed
  std::vector<uint32_t> reps, defs;
  int64_t done = 0;  // values of the chunk decoded so far
};

// The header of the page at data[pos], its page inside what is left of the chunk; *hb is the
// header's length. Errors start with `at`.
PageHeader ReadHeader(const uint8_t* data, size_t size, size_t pos, const std::string& at,
                      size_t* hb) {
  PageHeader h;
  try {
    h = DecodePageHeader(data + pos, size - pos, hb);
  } catch (const std::runtime_error& e) {
    Fail(at + "corrupt page header: " + e.what());
  }
  if (h.compressed_page_size < 0 || h.uncompressed_page_size < 0) Fail(at + "negative page size");
  const size_t clen = static_cast<size_t>(h.compressed_page_size);
  if (clen > size - pos - *hb)
    Fail(at + "page of " + std::to_string(clen) + " bytes runs past the column chunk (" +
         std::to_string(size - pos - *hb) + " bytes left)");
  return h;
}

void DictionaryPage(ChunkPages& c, const PageHeader& h, const uint8_t* body, size_t clen) {
  if (c.has_dict || c.done > 0) Fail("a dictionary page after the first page");
  if (h.encoding != kPlain && h.encoding != kPlainDictionary)
    Fail(std::string(EncodingName(h.encoding)) + " dictionary encoding is not supported");
  if (h.num_values < 0) Fail("negative dictionary size");
  Decompress(c.codec, body, clen, static_cast<uint64_t>(h.uncompressed_page_size), &c.page);
  DecodePlain(c.leaf, c.page.data(), c.page.size(), static_cast<size_t>(h.num_values), &c.dict);
  c.has_dict = true;
}

// Data page v1: the whole page decompressed, then its levels; returns where the values start.
size_t LevelsOfPageV1(ChunkPages& c, const PageHeader& h, const uint8_t* body, size_t clen,
                      size_t n) {
  Decompress(c.codec, body, clen, static_cast<uint64_t>(h.uncompressed_page_size), &c.page);
  size_t off = 0;
  if (c.leaf.max_rep > 0)
    LevelsV1(c.page, &off, c.leaf.max_rep, h.repetition_level_encoding, n, "repetition", &c.reps);
  if (c.leaf.max_def > 0)
    LevelsV1(c.page, &off, c.leaf.max_def, h.definition_level_encoding, n, "definition", &c.defs);
  return off;
}

// Data page v2: the levels stand uncompressed before the (maybe compressed) values, which go
// to c.page.
void LevelsOfPageV2(ChunkPages& c, const PageHeader& h, const uint8_t* body, size_t clen,
                    size_t n) {
  const int64_t rl = h.repetition_levels_byte_length, dl = h.definition_levels_byte_length;
  if (rl < 0 || dl < 0 || rl + dl > static_cast<int64_t>(clen) ||
      rl + dl > h.uncompressed_page_size)
    Fail("level lengths " + std::to_string(rl) + " + " + std::to_string(dl) +
         " do not fit in the page");
  if (c.leaf.max_rep > 0) DecodeHybrid(body, rl, BitWidth(c.leaf.max_rep), n, &c.reps);
  if (c.leaf.max_def > 0) DecodeHybrid(body + rl, dl, BitWidth(c.leaf.max_def), n, &c.defs);
  const uint8_t* rest = body + rl + dl;
  const size_t rest_len = clen - rl - dl;
  const uint64_t ulen = static_cast<uint64_t>(h.uncompressed_page_size - rl - dl);
  if (h.is_compressed && c.codec != kUncompressed) {
    Decompress(c.codec, rest, rest_len, ulen, &c.page);
  } else {
    if (rest_len != ulen)
      Fail("uncompressed values hold " + std::to_string(rest_len) + " bytes, the header says " +
           std::to_string(ulen));
    c.page.assign(rest, rest + rest_len);
  }
}

// How many of the page's n values are present (definition level at its maximum), after
// checking every level against its maximum.
size_t PresentValues(const LeafSpec& leaf, const std::vector<uint32_t>& reps,
                     const std::vector<uint32_t>& defs, size_t n) {
  size_t present = n;
  if (leaf.max_def > 0) {
    present = 0;
    for (uint32_t d : defs) {
      if (d > static_cast<uint32_t>(leaf.max_def))
        Fail("definition level " + std::to_string(d) + " above the maximum " +
             std::to_string(leaf.max_def));
      present += d == static_cast<uint32_t>(leaf.max_def);
    }
  }
  for (uint32_t r : reps)
    if (r > static_cast<uint32_t>(leaf.max_rep))
      Fail("repetition level " + std::to_string(r) + " above the maximum " +
           std::to_string(leaf.max_rep));
  return present;
}

void DataPage(ChunkPages& c, const PageHeader& h, const uint8_t* body, size_t clen,
              int64_t num_values, int64_t max_values) {
  if (h.num_values < 0 || h.num_values > num_values - c.done)
    Fail("holds " + std::to_string(h.num_values) + " values, the column chunk has " +
         std::to_string(num_values - c.done) + " left");
  if (h.num_values > kMaxPageValues)
    Fail(std::to_string(h.num_values) + " values in one page is implausible");
  const Store store = StoreOf(c.leaf.info.type);
  if (static_cast<int64_t>(Count(*c.col, store)) + h.num_values > max_values ||
      c.col->rows + h.num_values > max_values)
    Fail("the column holds more than " + std::to_string(max_values) + " values");
  const size_t n = static_cast<size_t>(h.num_values);
  c.reps.clear();
  c.defs.clear();
  size_t off = 0;
  if (h.type == kDataPage)
    off = LevelsOfPageV1(c, h, body, clen, n);
  else
    LevelsOfPageV2(c, h, body, clen, n);
  const size_t present = PresentValues(c.leaf, c.reps, c.defs, n);
  c.vals = Vals();
  DecodeValues(c.leaf, h.encoding, c.page.data() + off, c.page.size() - off, present,
               c.has_dict ? &c.dict : nullptr, &c.vals);
  Assemble(c.leaf, c.reps, c.defs, n, c.vals, &c.chunk_started, c.col, c.state);
  c.done += h.num_values;
}

}  // namespace

void DecodeChunk(const uint8_t* data, size_t size, const LeafSpec& leaf, int codec,
                 int64_t num_values, int64_t rows, int64_t max_values, Column* col,
                 ChunkState* state) {
  if (codec != kUncompressed && codec != kSnappy && codec != kZstd && codec != kGzip)
    Fail(std::string(CodecName(codec)) +
         " codec is not supported (supported: UNCOMPRESSED, "
         "SNAPPY, ZSTD, GZIP)");
  if (!leaf.info.list && num_values != rows)
    Fail("holds " + std::to_string(num_values) + " values for " + std::to_string(rows) + " rows");
  const int64_t rows_before = col->rows;
  ChunkPages c(leaf, codec, col, state);
  size_t pos = 0;
  for (int page_no = 0; c.done < num_values; ++page_no) {
    const std::string at = "page " + std::to_string(page_no) + ": ";
    if (pos >= size)
      Fail("the column chunk ends after " + std::to_string(c.done) + " of its " +
           std::to_string(num_values) + " values");
    size_t hb = 0;
    const PageHeader h = ReadHeader(data, size, pos, at, &hb);
    const size_t clen = static_cast<size_t>(h.compressed_page_size);
    const uint8_t* body = data + pos + hb;
    pos += hb + clen;
    if (h.type == kIndexPage) continue;
    if (h.type != kDictionaryPage && h.type != kDataPage && h.type != kDataPageV2)
      Fail(at + "unknown page type " + std::to_string(h.type));
    if (!h.has_header) Fail(at + "page lacks its type's header");
    try {
      if (h.type == kDictionaryPage)
        DictionaryPage(c, h, body, clen);
      else
        DataPage(c, h, body, clen, num_values, max_values);
    } catch (const std::runtime_error& e) {
      Fail(at + e.what());
    }
  }
  if (col->rows - rows_before != rows)
    Fail("holds " + std::to_string(col->rows - rows_before) + " rows, the row group says " +
         std::to_string(rows));
}

void FinishColumn(Column* col, ChunkState* state) {
  if (col->info.list && state->row_open) {
    const Store store = StoreOf(col->info.type);
    col->offsets.push_back(static_cast<int64_t>(Count(*col, store)));
    state->row_open = false;
  }
  if (!state->any_null) col->valid.clear();
}

}  // namespace d3p::interop::parquet::internal
