// d3p::interop::parquet::internal: parquet's on-disk structures and the page payload codecs
// shared by the reader and the writer. The footer and page headers (parquet.thrift's
// FileMetaData, SchemaElement, RowGroup, ColumnChunk, ColumnMetaData, Statistics, KeyValue,
// LogicalType, PageHeader with DataPageHeader v1 / v2 and DictionaryPageHeader) as plain
// structs holding the fields d3p uses, decoded from and encoded to the thrift compact
// protocol (unknown fields skipped); the RLE / bit-packed hybrid; the page codecs. Decoders
// throw std::runtime_error without a file name: the reader adds it. No dependencies past
// thrift.h, zlib, zstd and snappy (in the .cc files).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "interop/parquet.h"

namespace d3p::interop::parquet::internal {

// parquet.thrift enum values.
enum PhysicalType {
  kBoolean = 0,
  kInt32 = 1,
  kInt64 = 2,
  kInt96 = 3,
  kFloat = 4,
  kDouble = 5,
  kByteArray = 6,
  kFixedLenByteArray = 7
};
enum Repetition { kRequired = 0, kOptional = 1, kRepeated = 2 };
enum ConvertedType {
  kUtf8 = 0,
  kMap = 1,
  kMapKeyValue = 2,
  kList = 3,
  kEnum = 4,
  kDecimal = 5,
  kDate = 6,
  kTimeMillis = 7,
  kTimeMicros = 8,
  kTimestampMillis = 9,
  kTimestampMicros = 10,
  kUint8 = 11,
  kUint16 = 12,
  kUint32 = 13,
  kUint64 = 14,
  kInt8 = 15,
  kInt16 = 16,
  kInt32Conv = 17,
  kInt64Conv = 18,
  kJson = 19,
  kBson = 20,
  kInterval = 21
};
enum Encoding {
  kPlain = 0,
  kPlainDictionary = 2,
  kRle = 3,
  kBitPacked = 4,
  kDeltaBinaryPacked = 5,
  kDeltaLengthByteArray = 6,
  kDeltaByteArray = 7,
  kRleDictionary = 8,
  kByteStreamSplit = 9
};
enum CompressionCodec {
  kUncompressed = 0,
  kSnappy = 1,
  kGzip = 2,
  kLzo = 3,
  kBrotli = 4,
  kLz4 = 5,
  kZstd = 6,
  kLz4Raw = 7
};
enum PageType { kDataPage = 0, kIndexPage = 1, kDictionaryPage = 2, kDataPageV2 = 3 };
// LogicalType union members (their field ids).
enum LogicalKind {
  kLogicalNone = 0,
  kLogicalString = 1,
  kLogicalMap = 2,
  kLogicalList = 3,
  kLogicalEnum = 4,
  kLogicalDecimal = 5,
  kLogicalDate = 6,
  kLogicalTime = 7,
  kLogicalTimestamp = 8,
  kLogicalInteger = 10,
  kLogicalUnknown = 11,
  kLogicalJson = 12,
  kLogicalBson = 13,
  kLogicalUuid = 14,
  kLogicalFloat16 = 15
};

const char* EncodingName(int e);  // "PLAIN", "DELTA_BINARY_PACKED", ... or "encoding 42"
const char* CodecName(int c);     // "SNAPPY", "LZ4_RAW", ... or "codec 42"

struct Statistics {
  bool has_min = false, has_max = false, has_null_count = false;
  std::string min_value, max_value;  // PLAIN bytes (strings without the length prefix)
  int64_t null_count = 0;
  bool legacy_min_max = false;  // writer: also write the deprecated min / max fields
};

struct LogicalType {
  int kind = kLogicalNone;
  int bit_width = 0;      // kLogicalInteger
  bool is_signed = true;  // kLogicalInteger
};

struct SchemaElement {
  int type = -1;  // PhysicalType; -1 for a group
  int type_length = 0;
  int repetition = -1;  // Repetition; -1 when absent (the root)
  std::string name;
  int num_children = -1;  // -1 when absent (a leaf)
  int converted_type = -1;
  LogicalType logical;
};

struct ColumnMetaData {
  int type = -1;
  std::vector<int> encodings;
  std::vector<std::string> path_in_schema;
  int codec = kUncompressed;
  int64_t num_values = 0;
  int64_t total_uncompressed_size = 0;
  int64_t total_compressed_size = 0;
  int64_t data_page_offset = 0;
  int64_t dictionary_page_offset = -1;  // -1 when absent
  bool has_statistics = false;
  Statistics statistics;
};

struct ColumnChunk {
  std::string file_path;  // non-empty: the data is in another file (unsupported)
  int64_t file_offset = 0;
  bool has_meta_data = false;
  ColumnMetaData meta_data;
};

struct RowGroup {
  std::vector<ColumnChunk> columns;
  int64_t total_byte_size = 0;
  int64_t num_rows = 0;
  int64_t file_offset = -1;            // -1 when absent
  int64_t total_compressed_size = -1;  // -1 when absent
};

struct KeyValue {
  std::string key, value;
};

struct FileMetaData {
  int32_t version = 1;
  std::vector<SchemaElement> schema;
  int64_t num_rows = 0;
  std::vector<RowGroup> row_groups;
  std::vector<KeyValue> key_value_metadata;
  std::string created_by;
  bool encrypted = false;  // encryption_algorithm present (unsupported)
  int column_orders = 0;   // writer: TYPE_ORDER entries to write (one per leaf)
};

struct PageHeader {
  int type = -1;
  int32_t uncompressed_page_size = 0;
  int32_t compressed_page_size = 0;
  // kDataPage
  int32_t num_values = 0;
  int encoding = kPlain;
  int definition_level_encoding = kRle;
  int repetition_level_encoding = kRle;
  // kDataPageV2 (num_values and encoding above too)
  int32_t num_nulls = 0;
  int32_t num_rows = 0;
  int32_t definition_levels_byte_length = 0;
  int32_t repetition_levels_byte_length = 0;
  bool is_compressed = true;
  // kDictionaryPage: num_values and encoding above.
  bool has_header = false;  // the sub-header matching `type` was present
};

// Decodes the footer's FileMetaData from exactly these bytes.
FileMetaData DecodeFileMetaData(const uint8_t* data, size_t size);
std::string EncodeFileMetaData(const FileMetaData& m);
// Decodes one page header at the start of `data`; *header_bytes is its encoded length.
PageHeader DecodePageHeader(const uint8_t* data, size_t size, size_t* header_bytes);
// The writer uses data page v1 and dictionary pages; tests also encode data page v2.
std::string EncodePageHeader(const PageHeader& h);

// ---- page payloads ----

// Decodes exactly `count` values of the RLE / bit-packed hybrid (no length prefix) of
// `bit_width` (0..32) bits into `out` (appended). Throws when the bytes run out first.
void DecodeHybrid(const uint8_t* data, size_t size, int bit_width, size_t count,
                  std::vector<uint32_t>* out);
// Encodes `values` (each < 2^bit_width) as the hybrid, appended to `out` (no length prefix).
void EncodeHybrid(const std::vector<uint32_t>& values, int bit_width, std::string* out);
// Bits needed for values 0..max_value.
int BitWidth(uint64_t max_value);

// Largest page or decompressed buffer accepted (declared sizes beyond it are corrupt).
constexpr uint64_t kMaxPageBytes = uint64_t{1} << 30;
// Decompresses `size` bytes of `codec` into exactly `expected` bytes. Throws naming the codec
// for unsupported codecs, sizes impossible for the input, corrupt data, a size mismatch.
void Decompress(int codec, const uint8_t* data, size_t size, uint64_t expected,
                std::vector<uint8_t>* out);
// Compresses with `codec` (kUncompressed, kSnappy, kZstd, kGzip).
std::string Compress(int codec, const uint8_t* data, size_t size);

// ---- column chunks (parquet_pages.cc) ----

// How a top-level column's single leaf maps to rows.
struct LeafSpec {
  ColumnInfo info;
  int physical = -1;        // PhysicalType
  bool unsigned32 = false;  // INT32 holding uint32: zero-extended
  int max_def = 0, max_rep = 0;
  int empty_def = 0;  // lists: def level of a present, empty list (below it: a null list)
};
// Carried from chunk to chunk while one column is read.
struct ChunkState {
  bool row_open = false;  // lists: the last row may continue on the next page
  bool any_null = false;
};
// Decodes one column chunk (its pages: at most one dictionary page first, then data pages v1
// / v2, index pages skipped) of `num_values` level entries and `rows` rows, appending to `col`
// (values, offsets, valid). Throws std::runtime_error naming the page and the feature.
void DecodeChunk(const uint8_t* data, size_t size, const LeafSpec& leaf, int codec,
                 int64_t num_values, int64_t rows, int64_t max_values, Column* col,
                 ChunkState* state);
// Closes the last list row and drops `valid` when nothing was null.
void FinishColumn(Column* col, ChunkState* state);

}  // namespace d3p::interop::parquet::internal
