// parquet::Writer: rows buffered per column until a row group is full, then one column chunk
// per column: an optional dictionary page and data pages v1 of about 1 MiB (rows never span
// pages), PLAIN or RLE_DICTIONARY values, RLE levels, statistics; the footer at Close().
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "base/base.h"
#include "interop/parquet.h"
#include "interop/thrift_parquet.h"

#ifndef D3P_VERSION
#define D3P_VERSION "0"
#endif

namespace d3p::interop::parquet {
namespace internal {
namespace {

constexpr size_t kPageBytes = size_t{1} << 20;  // target uncompressed values per data page

int PhysicalOf(Type t) {
  switch (t) {
    case Type::kBool:
      return kBoolean;
    case Type::kInt32:
      return kInt32;
    case Type::kInt64:
      return kInt64;
    case Type::kFloat:
      return kFloat;
    case Type::kDouble:
      return kDouble;
    case Type::kString:
      return kByteArray;
  }
  return kInt64;
}

int CodecOf(Codec c) {
  switch (c) {
    case Codec::kNone:
      return kUncompressed;
    case Codec::kSnappy:
      return kSnappy;
    case Codec::kZstd:
      return kZstd;
    case Codec::kGzip:
      return kGzip;
  }
  return kUncompressed;
}

bool IsFloat(Type t) { return t == Type::kFloat || t == Type::kDouble; }

size_t ValueCount(const Column& c) {
  return IsFloat(c.info.type)           ? c.f64.size()
         : c.info.type == Type::kString ? c.str.size()
                                        : c.i64.size();
}

// Bytes of a column's values before encoding and compression (the BytesWritten estimate).
int64_t RawBytes(const Column& c) {
  int64_t n = static_cast<int64_t>(8 * (c.i64.size() + c.f64.size()));
  for (const std::string& s : c.str) n += 4 + static_cast<int64_t>(s.size());
  return n;
}

void PutLe(uint64_t v, int bytes, std::string* out) {
  for (int b = 0; b < bytes; ++b) out->push_back(static_cast<char>(v >> (8 * b)));
}

// PLAIN bytes of value k (statistics drop the string length prefix).
void PlainValue(const Column& c, size_t k, bool stats, std::string* out) {
  switch (c.info.type) {
    case Type::kBool:
      out->push_back(static_cast<char>(c.i64[k] != 0));
      return;
    case Type::kInt32:
      PutLe(static_cast<uint32_t>(static_cast<int32_t>(c.i64[k])), 4, out);
      return;
    case Type::kInt64:
      PutLe(static_cast<uint64_t>(c.i64[k]), 8, out);
      return;
    case Type::kFloat: {
      float f = static_cast<float>(c.f64[k]);
      uint32_t u;
      std::memcpy(&u, &f, 4);
      PutLe(u, 4, out);
      return;
    }
    case Type::kDouble: {
      uint64_t u;
      std::memcpy(&u, &c.f64[k], 8);
      PutLe(u, 8, out);
      return;
    }
    case Type::kString:
      if (!stats) PutLe(c.str[k].size(), 4, out);
      out->append(c.str[k]);
      return;
  }
}

// PLAIN encoding of values [begin, end) (booleans bit-packed).
void PlainValues(const Column& c, size_t begin, size_t end, std::string* out) {
  if (c.info.type == Type::kBool) {
    uint8_t byte = 0;
    int bits = 0;
    for (size_t k = begin; k < end; ++k) {
      byte |= static_cast<uint8_t>((c.i64[k] != 0) << bits);
      if (++bits == 8) out->push_back(static_cast<char>(byte)), byte = 0, bits = 0;
    }
    if (bits) out->push_back(static_cast<char>(byte));
    return;
  }
  for (size_t k = begin; k < end; ++k) PlainValue(c, k, false, out);
}

Statistics MakeStatistics(const Column& c, int64_t null_count) {
  Statistics s;
  s.has_null_count = true;
  s.null_count = null_count;
  s.legacy_min_max = c.info.type != Type::kString;
  const size_t n = ValueCount(c);
  size_t lo = n, hi = n;  // indices of min and max
  const bool skip_nulls = !c.info.list && !c.valid.empty();
  for (size_t k = 0; k < n; ++k) {
    if (skip_nulls && !c.valid[k]) continue;
    if (IsFloat(c.info.type)) {
      const double v = c.info.type == Type::kFloat ? static_cast<float>(c.f64[k]) : c.f64[k];
      if (std::isnan(v)) continue;
      if (lo == n || v < c.f64[lo]) lo = k;
      if (hi == n || v > c.f64[hi]) hi = k;
    } else if (c.info.type == Type::kString) {
      if (lo == n || c.str[k] < c.str[lo]) lo = k;
      if (hi == n || c.str[k] > c.str[hi]) hi = k;
    } else {
      if (lo == n || c.i64[k] < c.i64[lo]) lo = k;
      if (hi == n || c.i64[k] > c.i64[hi]) hi = k;
    }
  }
  if (lo == n) return s;  // no values, or all NaN
  if (c.info.type == Type::kString && (c.str[lo].size() > 256 || c.str[hi].size() > 256)) return s;
  Column z;  // zeros: -0.0 as min, +0.0 as max
  z.info = c.info;
  if (IsFloat(c.info.type) && c.f64[lo] == 0) z.f64 = {-0.0}, lo = n;
  PlainValue(lo == n ? z : c, lo == n ? 0 : lo, true, &s.min_value);
  if (IsFloat(c.info.type) && c.f64[hi] == 0) z.f64 = {0.0}, hi = n;
  PlainValue(hi == n ? z : c, hi == n ? 0 : hi, true, &s.max_value);
  s.has_min = s.has_max = true;
  return s;
}

// Dictionary of a column's values, when it pays: indices[k] for value k, `dict` one column of
// the distinct values in first-seen order.
bool BuildDictionary(const Column& c, Column* dict, std::vector<uint32_t>* indices) {
  const Type t = c.info.type;
  if (t != Type::kString && t != Type::kInt32 && t != Type::kInt64) return false;
  const size_t n = ValueCount(c);
  if (n == 0) return false;
  dict->info = c.info;
  indices->reserve(n);
  size_t plain_bytes = 0, dict_bytes = 0;
  const size_t limit = std::max<size_t>(1, n / 2);
  if (t == Type::kString) {
    std::unordered_map<std::string, uint32_t> seen;
    for (size_t k = 0; k < n; ++k) {
      plain_bytes += 4 + c.str[k].size();
      auto [it, fresh] = seen.emplace(c.str[k], static_cast<uint32_t>(dict->str.size()));
      if (fresh) {
        if (dict->str.size() >= limit) return false;
        dict->str.push_back(c.str[k]);
        dict_bytes += 4 + c.str[k].size();
      }
      indices->push_back(it->second);
    }
  } else {
    const size_t width = t == Type::kInt32 ? 4 : 8;
    std::unordered_map<int64_t, uint32_t> seen;
    for (size_t k = 0; k < n; ++k) {
      plain_bytes += width;
      auto [it, fresh] = seen.emplace(c.i64[k], static_cast<uint32_t>(dict->i64.size()));
      if (fresh) {
        if (dict->i64.size() >= limit) return false;
        dict->i64.push_back(c.i64[k]);
        dict_bytes += width;
      }
      indices->push_back(it->second);
    }
  }
  const int bw = std::max(1, BitWidth(ValueCount(*dict) - 1));
  return dict_bytes + (n * bw + 7) / 8 + 16 < plain_bytes;
}

class WriterImpl : public Writer {
 public:
  WriterImpl(const std::string& path, const std::vector<ColumnInfo>& columns,
             const WriterOptions& options);
  ~WriterImpl() override;
  void Append(const std::vector<Column>& columns) override;
  int64_t Close() override;
  int64_t BytesWritten() const override { return offset_ + buffered_bytes_; }

 private:
  void Write(const std::string& bytes);
  // Writes buffered rows [consumed_, consumed_ + rows) as a row group.
  void FlushRowGroup(int64_t rows);
  void Compact();  // drops the rows FlushRowGroup wrote from the buffers
  ColumnChunk WriteChunk(const Column& c);
  void WritePage(const Column& c, const std::vector<uint32_t>* indices, int bw, size_t row_begin,
                 size_t row_end, ColumnMetaData* m);

  std::string path_, partial_;
  std::vector<ColumnInfo> columns_;
  WriterOptions options_;
  int fd_ = -1;
  bool closed_ = false;
  int64_t offset_ = 0;
  int64_t buffered_bytes_ = 0;
  int64_t buffered_rows_ = 0;  // rows buffered and not yet written
  int64_t consumed_ = 0;       // leading rows of buf_ already written
  std::vector<Column> buf_;
  std::vector<RowGroup> row_groups_;
  int64_t total_rows_ = 0;
};

WriterImpl::WriterImpl(const std::string& path, const std::vector<ColumnInfo>& columns,
                       const WriterOptions& options)
    : path_(path), partial_(path + ".partial"), columns_(columns), options_(options) {
  if (columns.empty()) throw std::invalid_argument(path + ": a parquet file needs columns");
  for (size_t i = 0; i < columns.size(); ++i) {
    if (columns[i].name.empty()) throw std::invalid_argument(path + ": a column has no name");
    for (size_t j = 0; j < i; ++j)
      if (columns[j].name == columns[i].name)
        throw std::invalid_argument(path + ": column '" + columns[i].name + "' appears twice");
  }
  if (options.row_group_rows < 1)
    throw std::invalid_argument(path + ": row_group_rows must be at least 1");
  for (const ColumnInfo& info : columns) {
    Column c;
    c.info = info;
    if (info.list) c.offsets.push_back(0);
    buf_.push_back(c);
  }
  base::IgnoreFileSizeSignal();
  ::unlink(partial_.c_str());
  fd_ = ::open(partial_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error(partial_ + ": cannot create: " + std::strerror(errno));
  Write("PAR1");
}

WriterImpl::~WriterImpl() {
  if (closed_) return;
  if (fd_ >= 0) ::close(fd_);
  ::unlink(partial_.c_str());
}

void WriterImpl::Write(const std::string& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    ssize_t r = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw std::runtime_error(partial_ + ": write failed: " + std::strerror(errno));
    done += static_cast<size_t>(r);
  }
  offset_ += static_cast<int64_t>(bytes.size());
}

void WriterImpl::Append(const std::vector<Column>& columns) {
  if (closed_) throw std::invalid_argument(path_ + ": Append after Close");
  if (columns.size() != columns_.size())
    throw std::invalid_argument(path_ + ": Append got " + std::to_string(columns.size()) +
                                " columns, the schema has " + std::to_string(columns_.size()));
  const int64_t rows = columns[0].rows;
  for (size_t i = 0; i < columns.size(); ++i) {
    const Column& c = columns[i];
    const ColumnInfo& want = columns_[i];
    const std::string where = path_ + ": column '" + want.name + "': ";
    if (c.info.name != want.name || c.info.type != want.type || c.info.list != want.list)
      throw std::invalid_argument(where + "Append got '" + c.info.name + "' (" + Name(c.info.type) +
                                  (c.info.list ? " list" : "") + "), the schema says " +
                                  Name(want.type) + (want.list ? " list" : ""));
    if (c.rows != rows || c.rows < 0)
      throw std::invalid_argument(where + std::to_string(c.rows) + " rows, the first column has " +
                                  std::to_string(rows));
    const size_t n = ValueCount(c);
    if (!c.valid.empty()) {
      if (c.valid.size() != static_cast<size_t>(rows))
        throw std::invalid_argument(where + "valid has " + std::to_string(c.valid.size()) +
                                    " entries for " + std::to_string(rows) + " rows");
      if (!want.optional && std::count(c.valid.begin(), c.valid.end(), 0))
        throw std::invalid_argument(where + "nulls in a column that is not optional");
    }
    if (want.list) {
      if (c.offsets.size() != static_cast<size_t>(rows) + 1 || c.offsets[0] != 0 ||
          c.offsets.back() != static_cast<int64_t>(n))
        throw std::invalid_argument(where + "offsets must have rows + 1 entries from 0 to the " +
                                    std::to_string(n) + " values");
      for (int64_t r = 0; r < rows; ++r) {
        if (c.offsets[r + 1] < c.offsets[r])
          throw std::invalid_argument(where + "offsets decrease at row " + std::to_string(r));
        if (!c.valid.empty() && !c.valid[r] && c.offsets[r + 1] != c.offsets[r])
          throw std::invalid_argument(where + "null list at row " + std::to_string(r) +
                                      " has values");
      }
    } else if (n != static_cast<size_t>(rows)) {
      throw std::invalid_argument(where + std::to_string(n) + " values for " +
                                  std::to_string(rows) + " rows");
    }
    for (size_t k = 0; k < n; ++k) {
      if (want.type == Type::kInt32 && (c.i64[k] < INT32_MIN || c.i64[k] > INT32_MAX))
        throw std::invalid_argument(where + "value " + std::to_string(c.i64[k]) +
                                    " is not an int32");
      if (want.type == Type::kBool && c.i64[k] != 0 && c.i64[k] != 1)
        throw std::invalid_argument(where + "bool value " + std::to_string(c.i64[k]) +
                                    " is not 0 or 1");
    }
  }
  for (size_t i = 0; i < columns.size(); ++i) {
    const Column& c = columns[i];
    Column& b = buf_[i];
    b.i64.insert(b.i64.end(), c.i64.begin(), c.i64.end());
    b.f64.insert(b.f64.end(), c.f64.begin(), c.f64.end());
    b.str.insert(b.str.end(), c.str.begin(), c.str.end());
    if (c.info.list) {
      const int64_t base = b.offsets.back();
      for (int64_t r = 1; r <= rows; ++r) b.offsets.push_back(base + c.offsets[r]);
    }
    if (columns_[i].optional) {
      if (c.valid.empty())
        b.valid.insert(b.valid.end(), rows, 1);
      else
        b.valid.insert(b.valid.end(), c.valid.begin(), c.valid.end());
    }
    b.rows += rows;
    buffered_bytes_ += RawBytes(c);
  }
  buffered_rows_ += rows;
  while (buffered_rows_ >= options_.row_group_rows) FlushRowGroup(options_.row_group_rows);
  if (consumed_ > 0) Compact();
}

void WriterImpl::FlushRowGroup(int64_t rows) {
  RowGroup rg;
  rg.num_rows = rows;
  rg.file_offset = offset_;
  int64_t compressed = 0, uncompressed = 0;
  const int64_t r0 = consumed_;
  for (const Column& b : buf_) {
    // Rows [r0, r0 + rows) of the buffer as one column; Compact() drops them later.
    Column head;
    head.info = b.info;
    head.rows = rows;
    const size_t v0 = b.info.list ? static_cast<size_t>(b.offsets[r0]) : static_cast<size_t>(r0);
    const size_t v1 =
        b.info.list ? static_cast<size_t>(b.offsets[r0 + rows]) : static_cast<size_t>(r0 + rows);
    if (!b.i64.empty()) head.i64.assign(b.i64.begin() + v0, b.i64.begin() + v1);
    if (!b.f64.empty()) head.f64.assign(b.f64.begin() + v0, b.f64.begin() + v1);
    if (!b.str.empty()) head.str.assign(b.str.begin() + v0, b.str.begin() + v1);
    if (b.info.list)
      for (int64_t r = r0; r <= r0 + rows; ++r)
        head.offsets.push_back(b.offsets[r] - static_cast<int64_t>(v0));
    if (!b.valid.empty()) head.valid.assign(b.valid.begin() + r0, b.valid.begin() + r0 + rows);
    ColumnChunk cc = WriteChunk(head);
    compressed += cc.meta_data.total_compressed_size;
    uncompressed += cc.meta_data.total_uncompressed_size;
    rg.columns.push_back(cc);
  }
  rg.total_byte_size = uncompressed;
  rg.total_compressed_size = compressed;
  row_groups_.push_back(rg);
  total_rows_ += rows;
  buffered_rows_ -= rows;
  consumed_ += rows;
}

void WriterImpl::Compact() {
  for (Column& b : buf_) {
    const size_t v0 =
        b.info.list ? static_cast<size_t>(b.offsets[consumed_]) : static_cast<size_t>(consumed_);
    auto drop = [&](auto& v) { v.erase(v.begin(), v.begin() + std::min(v0, v.size())); };
    drop(b.i64);
    drop(b.f64);
    drop(b.str);
    if (b.info.list) {
      b.offsets.erase(b.offsets.begin(), b.offsets.begin() + consumed_);
      for (int64_t& o : b.offsets) o -= static_cast<int64_t>(v0);
    }
    if (!b.valid.empty()) b.valid.erase(b.valid.begin(), b.valid.begin() + consumed_);
    b.rows -= consumed_;
  }
  consumed_ = 0;
  buffered_bytes_ = 0;
  for (const Column& b : buf_) buffered_bytes_ += RawBytes(b);
}

ColumnChunk WriterImpl::WriteChunk(const Column& c) {
  ColumnChunk cc;
  ColumnMetaData& m = cc.meta_data;
  cc.has_meta_data = true;
  m.type = PhysicalOf(c.info.type);
  m.path_in_schema = {c.info.name};
  if (c.info.list) m.path_in_schema = {c.info.name, "list", "element"};
  m.codec = CodecOf(options_.codec);
  int64_t nulls = 0;
  for (uint8_t v : c.valid) nulls += v == 0;
  int64_t level_entries = c.rows;
  if (c.info.list)
    for (int64_t r = 0; r < c.rows; ++r)
      level_entries += std::max<int64_t>(0, c.offsets[r + 1] - c.offsets[r] - 1);
  m.num_values = level_entries;
  m.has_statistics = true;
  m.statistics = MakeStatistics(c, nulls);

  Column dict;
  std::vector<uint32_t> indices;
  const bool use_dict = options_.dictionary && BuildDictionary(c, &dict, &indices);
  int bw = 0;
  if (use_dict) {
    bw = std::max(1, BitWidth(ValueCount(dict) - 1));
    std::string plain;
    PlainValues(dict, 0, ValueCount(dict), &plain);
    std::string body =
        Compress(m.codec, reinterpret_cast<const uint8_t*>(plain.data()), plain.size());
    PageHeader h;
    h.type = kDictionaryPage;
    h.uncompressed_page_size = static_cast<int32_t>(plain.size());
    h.compressed_page_size = static_cast<int32_t>(body.size());
    h.num_values = static_cast<int32_t>(ValueCount(dict));
    h.encoding = kPlain;
    std::string head = EncodePageHeader(h);
    m.dictionary_page_offset = offset_;
    m.total_uncompressed_size += static_cast<int64_t>(head.size() + plain.size());
    m.total_compressed_size += static_cast<int64_t>(head.size() + body.size());
    Write(head);
    Write(body);
    m.encodings = {kPlain, kRle, kRleDictionary};
  } else {
    m.encodings = {kPlain, kRle};
  }
  m.data_page_offset = offset_;
  // Pages of whole rows, each about kPageBytes of values.
  size_t row = 0;
  const size_t rows = static_cast<size_t>(c.rows);
  do {
    size_t end = row, bytes = 0;
    while (end < rows && (bytes < kPageBytes || end == row)) {
      const size_t b0 = c.info.list ? static_cast<size_t>(c.offsets[end]) : end;
      const size_t b1 = c.info.list ? static_cast<size_t>(c.offsets[end + 1]) : end + 1;
      for (size_t k = b0; k < b1; ++k)
        bytes += c.info.type == Type::kString ? 4 + c.str[k].size() : 8;
      bytes += 1;
      ++end;
    }
    WritePage(c, use_dict ? &indices : nullptr, bw, row, end, &m);
    row = end;
  } while (row < rows);
  return cc;
}

void WriterImpl::WritePage(const Column& c, const std::vector<uint32_t>* indices, int bw,
                           size_t row_begin, size_t row_end, ColumnMetaData* m) {
  const bool optional = c.info.optional;
  std::vector<uint32_t> reps, defs;
  size_t v0, v1;
  if (c.info.list) {
    v0 = static_cast<size_t>(c.offsets[row_begin]);
    v1 = static_cast<size_t>(c.offsets[row_end]);
    const uint32_t empty_def = optional ? 1 : 0, max_def = empty_def + 2;  // element optional
    for (size_t r = row_begin; r < row_end; ++r) {
      const int64_t len = c.offsets[r + 1] - c.offsets[r];
      if (!c.valid.empty() && !c.valid[r]) {
        reps.push_back(0), defs.push_back(0);
      } else if (len == 0) {
        reps.push_back(0), defs.push_back(empty_def);
      } else {
        for (int64_t j = 0; j < len; ++j) reps.push_back(j ? 1 : 0), defs.push_back(max_def);
      }
    }
  } else {
    v0 = row_begin;
    v1 = row_end;
    if (optional)
      for (size_t r = row_begin; r < row_end; ++r) defs.push_back(c.valid.empty() || c.valid[r]);
  }
  std::string page;
  auto levels = [&](const std::vector<uint32_t>& lv, int max_level) {
    std::string enc;
    EncodeHybrid(lv, BitWidth(max_level), &enc);
    PutLe(enc.size(), 4, &page);
    page += enc;
  };
  if (c.info.list) levels(reps, 1);
  if (c.info.list)
    levels(defs, optional ? 3 : 2);
  else if (optional)
    levels(defs, 1);
  // Values of the non-null rows only.
  std::vector<size_t> keep;
  if (!c.info.list && !c.valid.empty()) {
    for (size_t r = v0; r < v1; ++r)
      if (c.valid[r]) keep.push_back(r);
  }
  const bool all = c.info.list || c.valid.empty();
  if (indices) {
    std::vector<uint32_t> idx;
    if (all)
      idx.assign(indices->begin() + v0, indices->begin() + v1);
    else
      for (size_t r : keep) idx.push_back((*indices)[r]);
    page.push_back(static_cast<char>(bw));
    EncodeHybrid(idx, bw, &page);
  } else if (all) {
    PlainValues(c, v0, v1, &page);
  } else if (c.info.type == Type::kBool) {
    Column tmp;
    tmp.info = c.info;
    for (size_t r : keep) tmp.i64.push_back(c.i64[r]);
    PlainValues(tmp, 0, tmp.i64.size(), &page);
  } else {
    for (size_t r : keep) PlainValue(c, r, false, &page);
  }
  if (page.size() > static_cast<size_t>(INT32_MAX))
    throw std::runtime_error(partial_ + ": column '" + c.info.name + "': page over 2 GiB");
  std::string body = Compress(m->codec, reinterpret_cast<const uint8_t*>(page.data()), page.size());
  PageHeader h;
  h.type = kDataPage;
  h.uncompressed_page_size = static_cast<int32_t>(page.size());
  h.compressed_page_size = static_cast<int32_t>(body.size());
  h.num_values = static_cast<int32_t>(c.info.list ? defs.size() : row_end - row_begin);
  h.encoding = indices ? kRleDictionary : kPlain;
  h.definition_level_encoding = kRle;
  h.repetition_level_encoding = kRle;
  std::string head = EncodePageHeader(h);
  m->total_uncompressed_size += static_cast<int64_t>(head.size() + page.size());
  m->total_compressed_size += static_cast<int64_t>(head.size() + body.size());
  Write(head);
  Write(body);
}

int64_t WriterImpl::Close() {
  if (closed_) throw std::invalid_argument(path_ + ": Close called twice");
  if (buffered_rows_ > 0) FlushRowGroup(buffered_rows_);
  if (consumed_ > 0) Compact();
  FileMetaData meta;
  meta.version = 1;
  SchemaElement root;
  root.name = "schema";
  root.num_children = static_cast<int>(columns_.size());
  meta.schema.push_back(root);
  for (const ColumnInfo& info : columns_) {
    SchemaElement leaf;
    leaf.type = PhysicalOf(info.type);
    if (info.type == Type::kString) {
      leaf.converted_type = kUtf8;
      leaf.logical.kind = kLogicalString;
    }
    if (info.list) {
      SchemaElement outer, rep;
      outer.name = info.name;
      outer.repetition = info.optional ? kOptional : kRequired;
      outer.num_children = 1;
      outer.converted_type = kList;
      outer.logical.kind = kLogicalList;
      rep.name = "list";
      rep.repetition = kRepeated;
      rep.num_children = 1;
      leaf.name = "element";
      leaf.repetition = kOptional;
      meta.schema.push_back(outer);
      meta.schema.push_back(rep);
    } else {
      leaf.name = info.name;
      leaf.repetition = info.optional ? kOptional : kRequired;
    }
    meta.schema.push_back(leaf);
  }
  meta.num_rows = total_rows_;
  meta.row_groups = row_groups_;
  for (const auto& [k, v] : options_.metadata) meta.key_value_metadata.push_back({k, v});
  meta.created_by = std::string("d3p ") + D3P_VERSION;
  meta.column_orders = static_cast<int>(columns_.size());
  const std::string footer = EncodeFileMetaData(meta);
  std::string tail;
  PutLe(footer.size(), 4, &tail);
  tail += "PAR1";
  Write(footer);
  Write(tail);
  if (::close(fd_) != 0) {
    fd_ = -1;
    throw std::runtime_error(partial_ + ": close failed: " + std::strerror(errno));
  }
  fd_ = -1;
  base::CommitPartial(path_);
  closed_ = true;
  return offset_;
}

}  // namespace
}  // namespace internal

std::unique_ptr<Writer> Writer::Create(const std::string& path,
                                       const std::vector<ColumnInfo>& columns,
                                       const WriterOptions& options) {
  return std::make_unique<internal::WriterImpl>(path, columns, options);
}

}  // namespace d3p::interop::parquet
