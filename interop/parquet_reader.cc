// parquet::Reader: the footer (magic, length, FileMetaData), the schema tree resolved into
// top-level columns (scalars, 3-level and legacy lists), and column chunks decoded page by
// page (dictionary, data page v1 and v2) into a Column. Every size and count read from the
// file is checked against the bytes that hold it before it is used.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>

#include "base/base.h"
#include "interop/parquet.h"
#include "interop/thrift_parquet.h"

namespace d3p::interop::parquet {
namespace internal {
namespace {

constexpr int kMaxSchemaDepth = 64;
constexpr uint32_t kMagic = 0x31524150;  // "PAR1"

// Random access to the file's bytes.
class Source {
 public:
  virtual ~Source() = default;
  virtual uint64_t size() const = 0;
  // Reads [off, off + n), which the caller has checked lies inside size().
  virtual void Read(uint64_t off, size_t n, uint8_t* dst) = 0;
};

class FileSource : public Source {
 public:
  explicit FileSource(const std::string& path) : path_(path) {
    base::RequireRegularFile(path);
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd_, &st) != 0) {
      ::close(fd_);
      throw std::runtime_error(path + ": cannot stat: " + std::strerror(errno));
    }
    size_ = static_cast<uint64_t>(st.st_size);
  }
  ~FileSource() override { ::close(fd_); }
  uint64_t size() const override { return size_; }
  void Read(uint64_t off, size_t n, uint8_t* dst) override {
    size_t done = 0;
    while (done < n) {
      ssize_t r = ::pread(fd_, dst + done, n - done, static_cast<off_t>(off + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0)
        throw std::runtime_error(
            path_ + ": read failed at byte " + std::to_string(off + done) +
            (r < 0 ? std::string(": ") + std::strerror(errno) : ": file shrank"));
      done += static_cast<size_t>(r);
    }
  }

 private:
  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
};

class MemSource : public Source {
 public:
  explicit MemSource(std::string bytes) : bytes_(std::move(bytes)) {}
  uint64_t size() const override { return bytes_.size(); }
  void Read(uint64_t off, size_t n, uint8_t* dst) override {
    std::memcpy(dst, bytes_.data() + off, n);
  }

 private:
  std::string bytes_;
};

uint32_t Le32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

struct Node {
  int index = 0;  // into FileMetaData::schema
  std::vector<Node> children;
};

// One top-level field: its leaf's levels (spec.info is the ColumnInfo) and chunk index.
struct Field {
  LeafSpec spec;
  std::string unsupported;  // non-empty: the feature that makes it unreadable
  int leaf = -1;            // column chunk index in each row group
};

class ReaderImpl : public Reader {
 public:
  ReaderImpl(std::unique_ptr<Source> src, std::string name, int64_t max_values)
      : src_(std::move(src)), name_(std::move(name)), max_values_(max_values) {
    ParseFooter();
    ResolveSchema();
  }
  int64_t rows() const override { return meta_.num_rows; }
  int row_groups() const override { return static_cast<int>(meta_.row_groups.size()); }
  const std::vector<ColumnInfo>& columns() const override { return columns_; }
  const std::vector<std::pair<std::string, std::string>>& unsupported() const override {
    return unsupported_;
  }
  bool Has(const std::string& name) const override {
    auto it = by_name_.find(name);
    return it != by_name_.end() && fields_[it->second].unsupported.empty();
  }
  std::string Metadata(const std::string& key) const override {
    for (const KeyValue& kv : meta_.key_value_metadata)
      if (kv.key == key) return kv.value;
    return "";
  }
  Column Read(const std::string& name) override;

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error(name_ + ": " + what);
  }
  void ParseFooter();
  void ResolveSchema();
  Node BuildTree(size_t* next, int depth);
  int CountLeaves(const Node& n) const;
  void Classify(const Node& top, Field* f);
  void ClassifyLeaf(const SchemaElement& e, Field* f);

  std::unique_ptr<Source> src_;
  std::string name_;
  int64_t max_values_;
  uint64_t data_end_ = 0;  // first byte of the footer
  FileMetaData meta_;
  std::vector<Field> fields_;
  std::map<std::string, size_t> by_name_;
  std::vector<ColumnInfo> columns_;
  std::vector<std::pair<std::string, std::string>> unsupported_;
  int leaves_ = 0;
};

void ReaderImpl::ParseFooter() {
  const uint64_t size = src_->size();
  if (size < 12) Fail("not a parquet file (" + std::to_string(size) + " bytes, too short)");
  uint8_t head[4], tail[8];
  src_->Read(0, 4, head);
  src_->Read(size - 8, 8, tail);
  if (Le32(head) == kMagic && std::memcmp(tail + 4, "PARE", 4) == 0)
    Fail("encrypted parquet files are not supported");
  if (Le32(head) != kMagic || Le32(tail + 4) != kMagic)
    Fail("not a parquet file (bad magic; \"PAR1\" expected at both ends)");
  const uint32_t footer_len = Le32(tail);
  if (footer_len == 0 || footer_len > size - 12)
    Fail("corrupt footer: length " + std::to_string(footer_len) + " does not fit in the " +
         std::to_string(size) + "-byte file (truncated?)");
  data_end_ = size - 8 - footer_len;
  std::vector<uint8_t> footer(footer_len);
  src_->Read(data_end_, footer_len, footer.data());
  try {
    meta_ = DecodeFileMetaData(footer.data(), footer.size());
  } catch (const std::runtime_error& e) {
    Fail(std::string("corrupt footer: ") + e.what());
  }
  if (meta_.encrypted) Fail("encrypted files are not supported");
  if (meta_.num_rows < 0) Fail("corrupt footer: negative num_rows");
  int64_t sum = 0;
  for (size_t g = 0; g < meta_.row_groups.size(); ++g) {
    const RowGroup& rg = meta_.row_groups[g];
    if (rg.num_rows < 0 || rg.num_rows > meta_.num_rows - sum)
      Fail("corrupt footer: row group " + std::to_string(g) + " claims " +
           std::to_string(rg.num_rows) + " rows, past the file's " +
           std::to_string(meta_.num_rows));
    sum += rg.num_rows;
  }
  if (sum != meta_.num_rows)
    Fail("corrupt footer: row groups hold " + std::to_string(sum) + " rows, the file says " +
         std::to_string(meta_.num_rows));
}

Node ReaderImpl::BuildTree(size_t* next, int depth) {
  if (depth > kMaxSchemaDepth)
    Fail("corrupt schema: nested deeper than " + std::to_string(kMaxSchemaDepth));
  if (*next >= meta_.schema.size()) Fail("corrupt schema: fewer elements than num_children says");
  Node n;
  n.index = static_cast<int>((*next)++);
  const SchemaElement& e = meta_.schema[n.index];
  if (e.num_children > 0) {
    if (static_cast<size_t>(e.num_children) > meta_.schema.size() - *next)
      Fail("corrupt schema: '" + e.name + "' has more children than the schema has elements");
    for (int i = 0; i < e.num_children; ++i) n.children.push_back(BuildTree(next, depth + 1));
  }
  return n;
}

int ReaderImpl::CountLeaves(const Node& n) const {
  if (n.children.empty()) return meta_.schema[n.index].num_children > 0 ? 0 : 1;
  int c = 0;
  for (const Node& ch : n.children) c += CountLeaves(ch);
  return c;
}

void ReaderImpl::ResolveSchema() {
  if (meta_.schema.empty()) Fail("corrupt schema: empty");
  size_t next = 0;
  Node root = BuildTree(&next, 0);
  if (next != meta_.schema.size())
    Fail("corrupt schema: " + std::to_string(meta_.schema.size() - next) +
         " elements past the root's children");
  for (const Node& top : root.children) {
    Field f;
    f.spec.info.name = meta_.schema[top.index].name;
    f.leaf = leaves_;
    const int n = CountLeaves(top);
    leaves_ += n;
    const SchemaElement& e = meta_.schema[top.index];
    if (n == 1)
      Classify(top, &f);
    else if (e.converted_type == kMap || e.converted_type == kMapKeyValue ||
             e.logical.kind == kLogicalMap)
      f.unsupported = "map column";
    else if (e.converted_type == kList || e.logical.kind == kLogicalList)
      f.unsupported = "list of struct column";
    else
      f.unsupported = n == 0 ? "empty group column" : "struct column";
    if (by_name_.count(f.spec.info.name)) continue;  // a duplicate name: the first one wins
    by_name_[f.spec.info.name] = fields_.size();
    if (f.unsupported.empty())
      columns_.push_back(f.spec.info);
    else
      unsupported_.push_back({f.spec.info.name, f.unsupported});
    fields_.push_back(f);
  }
  for (size_t g = 0; g < meta_.row_groups.size(); ++g)
    if (meta_.row_groups[g].columns.size() != static_cast<size_t>(leaves_))
      Fail("corrupt footer: row group " + std::to_string(g) + " has " +
           std::to_string(meta_.row_groups[g].columns.size()) + " column chunks, the schema " +
           std::to_string(leaves_) + " leaves");
}

void ReaderImpl::ClassifyLeaf(const SchemaElement& e, Field* f) {
  const int lt = e.logical.kind, ct = e.converted_type;
  if (lt == kLogicalDecimal || ct == kDecimal) return void(f->unsupported = "decimal column");
  f->spec.physical = e.type;
  switch (e.type) {
    case kBoolean:
      f->spec.info.type = Type::kBool;
      return;
    case kInt32:
      f->spec.info.type = Type::kInt32;
      if ((lt == kLogicalInteger && !e.logical.is_signed && e.logical.bit_width == 32) ||
          ct == kUint32) {
        f->spec.info.type = Type::kInt64;  // uint32 widened
        f->spec.unsigned32 = true;
      }
      return;
    case kInt64:
      if ((lt == kLogicalInteger && !e.logical.is_signed) || ct == kUint64)
        return void(f->unsupported = "uint64 column");
      f->spec.info.type = Type::kInt64;
      return;
    case kFloat:
      f->spec.info.type = Type::kFloat;
      return;
    case kDouble:
      f->spec.info.type = Type::kDouble;
      return;
    case kByteArray:
      f->spec.info.type = Type::kString;
      return;
    case kInt96:
      f->unsupported = "INT96 column";
      return;
    case kFixedLenByteArray:
      f->unsupported = "FIXED_LEN_BYTE_ARRAY column";
      return;
    default:
      f->unsupported = "leaf of unknown physical type " + std::to_string(e.type);
      return;
  }
}

void ReaderImpl::Classify(const Node& top, Field* f) {
  const SchemaElement& e = meta_.schema[top.index];
  const bool optional = e.repetition == kOptional;
  if (top.children.empty()) {
    if (e.repetition == kRepeated) {  // a bare repeated leaf: a list of required values
      f->spec.info.list = true;
      f->spec.max_rep = f->spec.max_def = 1;
      f->spec.empty_def = 0;
    } else {
      f->spec.info.optional = optional;
      f->spec.max_def = optional ? 1 : 0;
    }
    return ClassifyLeaf(e, f);
  }
  const bool is_list = e.converted_type == kList || e.logical.kind == kLogicalList;
  if (!is_list) {
    const bool is_map = e.converted_type == kMap || e.converted_type == kMapKeyValue ||
                        e.logical.kind == kLogicalMap;
    f->unsupported = is_map                      ? "map column"
                     : e.repetition == kRepeated ? "repeated group column"
                                                 : "struct column";
    return;
  }
  if (e.repetition == kRepeated || top.children.size() != 1)
    return void(f->unsupported = "malformed LIST column");
  const Node& rep = top.children[0];
  const SchemaElement& r = meta_.schema[rep.index];
  if (r.repetition != kRepeated) return void(f->unsupported = "malformed LIST column");
  f->spec.info.list = true;
  f->spec.info.optional = optional;
  f->spec.max_rep = 1;
  f->spec.empty_def = optional ? 1 : 0;
  if (rep.children.empty()) {  // legacy 2-level list: the repeated leaf is the element
    f->spec.max_def = f->spec.empty_def + 1;
    return ClassifyLeaf(r, f);
  }
  if (rep.children.size() != 1 || r.name == "array" || r.name == e.name + "_tuple")
    return void(f->unsupported = "list of struct column");
  const Node& el = rep.children[0];
  const SchemaElement& x = meta_.schema[el.index];
  if (!el.children.empty() || x.num_children > 0)
    return void(f->unsupported = x.converted_type == kList || x.logical.kind == kLogicalList
                                     ? "nested list column"
                                     : "list of struct column");
  if (x.repetition == kRepeated) return void(f->unsupported = "malformed LIST column");
  f->spec.max_def = f->spec.empty_def + 1 + (x.repetition == kOptional ? 1 : 0);
  ClassifyLeaf(x, f);
}

Column ReaderImpl::Read(const std::string& name) {
  auto it = by_name_.find(name);
  if (it == by_name_.end()) Fail("no column '" + name + "'");
  const Field& f = fields_[it->second];
  if (!f.unsupported.empty()) Fail("column '" + name + "': " + f.unsupported + " is not supported");
  Column col;
  col.info = f.spec.info;
  if (col.info.list) col.offsets.push_back(0);
  ChunkState state;
  for (size_t g = 0; g < meta_.row_groups.size(); ++g) {
    const RowGroup& rg = meta_.row_groups[g];
    const ColumnChunk& cc = rg.columns[f.leaf];
    const std::string where = "column '" + name + "', row group " + std::to_string(g) + ": ";
    try {
      if (!cc.file_path.empty()) throw std::runtime_error("data in another file is not supported");
      if (!cc.has_meta_data) throw std::runtime_error("column chunk has no meta_data");
      const ColumnMetaData& m = cc.meta_data;
      if (m.type != f.spec.physical)
        throw std::runtime_error("chunk type " + std::to_string(m.type) +
                                 " differs from the schema's " + std::to_string(f.spec.physical));
      int64_t start = m.data_page_offset;
      if (m.dictionary_page_offset > 0 && m.dictionary_page_offset < start)
        start = m.dictionary_page_offset;
      const int64_t len = m.total_compressed_size;
      if (start < 4 || len <= 0 || static_cast<uint64_t>(start) > data_end_ ||
          static_cast<uint64_t>(len) > data_end_ - static_cast<uint64_t>(start))
        throw std::runtime_error("chunk bytes [" + std::to_string(start) + ", +" +
                                 std::to_string(len) + ") lie outside the file's data (" +
                                 std::to_string(data_end_) + " bytes)");
      if (m.num_values < 0 || m.num_values > max_values_)
        throw std::runtime_error("implausible num_values " + std::to_string(m.num_values));
      std::vector<uint8_t> bytes(static_cast<size_t>(len));
      src_->Read(static_cast<uint64_t>(start), bytes.size(), bytes.data());
      DecodeChunk(bytes.data(), bytes.size(), f.spec, m.codec, m.num_values, rg.num_rows,
                  max_values_, &col, &state);
    } catch (const std::runtime_error& e) {
      Fail(where + e.what());
    }
  }
  FinishColumn(&col, &state);
  return col;
}

}  // namespace
}  // namespace internal

std::unique_ptr<Reader> Reader::Open(const std::string& path) {
  return std::make_unique<internal::ReaderImpl>(std::make_unique<internal::FileSource>(path), path,
                                                kMaxValues);
}

std::unique_ptr<Reader> Reader::OpenBytes(std::string bytes, const std::string& name,
                                          int64_t max_values) {
  return std::make_unique<internal::ReaderImpl>(
      std::make_unique<internal::MemSource>(std::move(bytes)), name, max_values);
}

}  // namespace d3p::interop::parquet
