// parquet.thrift's footer and page headers in the thrift compact protocol: the fields d3p
// uses are decoded, every other field is skipped; encoding writes what pyarrow and DuckDB
// need to read a file (and the statistics they use).
#include "interop/thrift_parquet.h"

#include <stdexcept>
#include <string>

#include "interop/thrift.h"

namespace d3p::interop::parquet::internal {
namespace {

// Runs `on_field(id, type)` for each field of the struct at the reader's position; the
// callback returns false for a field it did not consume, which is then skipped.
template <typename F>
void ForFields(ThriftReader& r, F on_field) {
  r.BeginStruct();
  int16_t id;
  TType t;
  while (r.NextField(&id, &t))
    if (!on_field(id, t)) r.Skip(t);
  r.EndStruct();
}

void ExpectType(TType got, TType want, const char* field) {
  if (got != want)
    throw std::runtime_error(std::string("thrift: field ") + field + " has the wrong type");
}

template <typename F>
void ForList(ThriftReader& r, TType t, TType elem_want, const char* field, F on_elem) {
  ExpectType(t, TType::kList, field);
  TType elem;
  uint32_t n;
  r.ReadListHeader(&elem, &n);
  if (n > 0 && elem != elem_want)
    throw std::runtime_error(std::string("thrift: list ") + field + " has the wrong element type");
  for (uint32_t i = 0; i < n; ++i) on_elem();
}

Statistics ReadStatistics(ThriftReader& r) {
  Statistics s;
  std::string legacy_min, legacy_max;
  bool has_legacy_min = false, has_legacy_max = false;
  ForFields(r, [&](int16_t id, TType t) {
    switch (id) {
      case 1:
        ExpectType(t, TType::kBinary, "max");
        legacy_max = r.ReadBinary();
        has_legacy_max = true;
        return true;
      case 2:
        ExpectType(t, TType::kBinary, "min");
        legacy_min = r.ReadBinary();
        has_legacy_min = true;
        return true;
      case 3:
        s.null_count = r.ReadVarInt(t);
        s.has_null_count = true;
        return true;
      case 5:
        ExpectType(t, TType::kBinary, "max_value");
        s.max_value = r.ReadBinary();
        s.has_max = true;
        return true;
      case 6:
        ExpectType(t, TType::kBinary, "min_value");
        s.min_value = r.ReadBinary();
        s.has_min = true;
        return true;
      default:
        return false;
    }
  });
  if (!s.has_min && has_legacy_min)
    s.min_value = legacy_min, s.has_min = true, s.legacy_min_max = true;
  if (!s.has_max && has_legacy_max)
    s.max_value = legacy_max, s.has_max = true, s.legacy_min_max = true;
  return s;
}

LogicalType ReadLogicalType(ThriftReader& r) {
  LogicalType lt;
  ForFields(r, [&](int16_t id, TType t) {
    if (t != TType::kStruct) return false;
    lt.kind = id;
    if (id == kLogicalInteger) {
      ForFields(r, [&](int16_t f, TType ft) {
        if (f == 1) {
          lt.bit_width = static_cast<int>(r.ReadVarInt(ft));
          return true;
        }
        if (f == 2) {
          lt.is_signed = r.ReadBool(ft);
          return true;
        }
        return false;
      });
      return true;
    }
    return false;  // the member's own fields (TIMESTAMP unit, DECIMAL scale) are skipped
  });
  return lt;
}

SchemaElement ReadSchemaElement(ThriftReader& r) {
  SchemaElement e;
  ForFields(r, [&](int16_t id, TType t) {
    switch (id) {
      case 1:
        e.type = r.ReadI32(t);
        return true;
      case 2:
        e.type_length = r.ReadI32(t);
        return true;
      case 3:
        e.repetition = r.ReadI32(t);
        return true;
      case 4:
        ExpectType(t, TType::kBinary, "name");
        e.name = r.ReadBinary();
        return true;
      case 5:
        e.num_children = r.ReadI32(t);
        return true;
      case 6:
        e.converted_type = r.ReadI32(t);
        return true;
      case 10:
        ExpectType(t, TType::kStruct, "logicalType");
        e.logical = ReadLogicalType(r);
        return true;
      default:
        return false;
    }
  });
  return e;
}

ColumnMetaData ReadColumnMetaData(ThriftReader& r) {
  ColumnMetaData m;
  ForFields(r, [&](int16_t id, TType t) {
    switch (id) {
      case 1:
        m.type = r.ReadI32(t);
        return true;
      case 2:
        ForList(r, t, TType::kI32, "encodings",
                [&] { m.encodings.push_back(r.ReadI32(TType::kI32)); });
        return true;
      case 3:
        ForList(r, t, TType::kBinary, "path_in_schema",
                [&] { m.path_in_schema.push_back(r.ReadBinary()); });
        return true;
      case 4:
        m.codec = r.ReadI32(t);
        return true;
      case 5:
        m.num_values = r.ReadVarInt(t);
        return true;
      case 6:
        m.total_uncompressed_size = r.ReadVarInt(t);
        return true;
      case 7:
        m.total_compressed_size = r.ReadVarInt(t);
        return true;
      case 9:
        m.data_page_offset = r.ReadVarInt(t);
        return true;
      case 11:
        m.dictionary_page_offset = r.ReadVarInt(t);
        return true;
      case 12:
        ExpectType(t, TType::kStruct, "statistics");
        m.statistics = ReadStatistics(r);
        m.has_statistics = true;
        return true;
      default:
        return false;
    }
  });
  return m;
}

ColumnChunk ReadColumnChunk(ThriftReader& r) {
  ColumnChunk c;
  ForFields(r, [&](int16_t id, TType t) {
    switch (id) {
      case 1:
        ExpectType(t, TType::kBinary, "file_path");
        c.file_path = r.ReadBinary();
        return true;
      case 2:
        c.file_offset = r.ReadVarInt(t);
        return true;
      case 3:
        ExpectType(t, TType::kStruct, "meta_data");
        c.meta_data = ReadColumnMetaData(r);
        c.has_meta_data = true;
        return true;
      default:
        return false;
    }
  });
  return c;
}

RowGroup ReadRowGroup(ThriftReader& r) {
  RowGroup g;
  ForFields(r, [&](int16_t id, TType t) {
    switch (id) {
      case 1:
        ForList(r, t, TType::kStruct, "columns", [&] { g.columns.push_back(ReadColumnChunk(r)); });
        return true;
      case 2:
        g.total_byte_size = r.ReadVarInt(t);
        return true;
      case 3:
        g.num_rows = r.ReadVarInt(t);
        return true;
      case 5:
        g.file_offset = r.ReadVarInt(t);
        return true;
      case 6:
        g.total_compressed_size = r.ReadVarInt(t);
        return true;
      default:
        return false;
    }
  });
  return g;
}

KeyValue ReadKeyValue(ThriftReader& r) {
  KeyValue kv;
  ForFields(r, [&](int16_t id, TType t) {
    if (id == 1 && t == TType::kBinary) {
      kv.key = r.ReadBinary();
      return true;
    }
    if (id == 2 && t == TType::kBinary) {
      kv.value = r.ReadBinary();
      return true;
    }
    return false;
  });
  return kv;
}

void WriteStatistics(ThriftWriter& w, int16_t id, const Statistics& s) {
  w.FieldStruct(id);
  if (s.legacy_min_max && s.has_max) w.FieldBinary(1, s.max_value);
  if (s.legacy_min_max && s.has_min) w.FieldBinary(2, s.min_value);
  if (s.has_null_count) w.FieldI64(3, s.null_count);
  if (s.has_max) w.FieldBinary(5, s.max_value);
  if (s.has_min) w.FieldBinary(6, s.min_value);
  w.EndStruct();
}

}  // namespace

const char* EncodingName(int e) {
  switch (e) {
    case kPlain:
      return "PLAIN";
    case kPlainDictionary:
      return "PLAIN_DICTIONARY";
    case kRle:
      return "RLE";
    case kBitPacked:
      return "BIT_PACKED";
    case kDeltaBinaryPacked:
      return "DELTA_BINARY_PACKED";
    case kDeltaLengthByteArray:
      return "DELTA_LENGTH_BYTE_ARRAY";
    case kDeltaByteArray:
      return "DELTA_BYTE_ARRAY";
    case kRleDictionary:
      return "RLE_DICTIONARY";
    case kByteStreamSplit:
      return "BYTE_STREAM_SPLIT";
    default:
      return "unknown encoding";
  }
}

const char* CodecName(int c) {
  switch (c) {
    case kUncompressed:
      return "UNCOMPRESSED";
    case kSnappy:
      return "SNAPPY";
    case kGzip:
      return "GZIP";
    case kLzo:
      return "LZO";
    case kBrotli:
      return "BROTLI";
    case kLz4:
      return "LZ4";
    case kZstd:
      return "ZSTD";
    case kLz4Raw:
      return "LZ4_RAW";
    default:
      return "unknown codec";
  }
}

FileMetaData DecodeFileMetaData(const uint8_t* data, size_t size) {
  ThriftReader r(data, size);
  FileMetaData m;
  bool has_schema = false, has_row_groups = false;
  ForFields(r, [&](int16_t id, TType t) {
    switch (id) {
      case 1:
        m.version = r.ReadI32(t);
        return true;
      case 2:
        ForList(r, t, TType::kStruct, "schema", [&] { m.schema.push_back(ReadSchemaElement(r)); });
        has_schema = true;
        return true;
      case 3:
        m.num_rows = r.ReadVarInt(t);
        return true;
      case 4:
        ForList(r, t, TType::kStruct, "row_groups",
                [&] { m.row_groups.push_back(ReadRowGroup(r)); });
        has_row_groups = true;
        return true;
      case 5:
        ForList(r, t, TType::kStruct, "key_value_metadata",
                [&] { m.key_value_metadata.push_back(ReadKeyValue(r)); });
        return true;
      case 6:
        ExpectType(t, TType::kBinary, "created_by");
        m.created_by = r.ReadBinary();
        return true;
      case 8:
        m.encrypted = true;
        return false;
      default:
        return false;
    }
  });
  if (!has_schema) throw std::runtime_error("thrift: FileMetaData has no schema");
  if (!has_row_groups) throw std::runtime_error("thrift: FileMetaData has no row_groups");
  return m;
}

std::string EncodeFileMetaData(const FileMetaData& m) {
  ThriftWriter w;
  w.BeginStruct();
  w.FieldI32(1, m.version);
  w.FieldList(2, TType::kStruct, static_cast<uint32_t>(m.schema.size()));
  for (const SchemaElement& e : m.schema) {
    w.ListStruct();
    if (e.type >= 0) w.FieldI32(1, e.type);
    if (e.repetition >= 0) w.FieldI32(3, e.repetition);
    w.FieldBinary(4, e.name);
    if (e.num_children >= 0) w.FieldI32(5, e.num_children);
    if (e.converted_type >= 0) w.FieldI32(6, e.converted_type);
    if (e.logical.kind != kLogicalNone) {
      w.FieldStruct(10);
      w.FieldStruct(static_cast<int16_t>(e.logical.kind));
      if (e.logical.kind == kLogicalInteger) {
        w.FieldByte(1, static_cast<int8_t>(e.logical.bit_width));
        w.FieldBool(2, e.logical.is_signed);
      }
      w.EndStruct();
      w.EndStruct();
    }
    w.EndStruct();
  }
  w.FieldI64(3, m.num_rows);
  w.FieldList(4, TType::kStruct, static_cast<uint32_t>(m.row_groups.size()));
  for (const RowGroup& g : m.row_groups) {
    w.ListStruct();
    w.FieldList(1, TType::kStruct, static_cast<uint32_t>(g.columns.size()));
    for (const ColumnChunk& c : g.columns) {
      w.ListStruct();
      w.FieldI64(2, c.file_offset);
      w.FieldStruct(3);
      const ColumnMetaData& cm = c.meta_data;
      w.FieldI32(1, cm.type);
      w.FieldList(2, TType::kI32, static_cast<uint32_t>(cm.encodings.size()));
      for (int e : cm.encodings) w.I32(e);
      w.FieldList(3, TType::kBinary, static_cast<uint32_t>(cm.path_in_schema.size()));
      for (const std::string& p : cm.path_in_schema) w.Binary(p);
      w.FieldI32(4, cm.codec);
      w.FieldI64(5, cm.num_values);
      w.FieldI64(6, cm.total_uncompressed_size);
      w.FieldI64(7, cm.total_compressed_size);
      w.FieldI64(9, cm.data_page_offset);
      if (cm.dictionary_page_offset >= 0) w.FieldI64(11, cm.dictionary_page_offset);
      if (cm.has_statistics) WriteStatistics(w, 12, cm.statistics);
      w.EndStruct();
      w.EndStruct();
    }
    w.FieldI64(2, g.total_byte_size);
    w.FieldI64(3, g.num_rows);
    if (g.file_offset >= 0) w.FieldI64(5, g.file_offset);
    if (g.total_compressed_size >= 0) w.FieldI64(6, g.total_compressed_size);
    w.EndStruct();
  }
  if (!m.key_value_metadata.empty()) {
    w.FieldList(5, TType::kStruct, static_cast<uint32_t>(m.key_value_metadata.size()));
    for (const KeyValue& kv : m.key_value_metadata) {
      w.ListStruct();
      w.FieldBinary(1, kv.key);
      w.FieldBinary(2, kv.value);
      w.EndStruct();
    }
  }
  if (!m.created_by.empty()) w.FieldBinary(6, m.created_by);
  if (m.column_orders > 0) {
    w.FieldList(7, TType::kStruct, static_cast<uint32_t>(m.column_orders));
    for (int i = 0; i < m.column_orders; ++i) {
      w.ListStruct();
      w.FieldStruct(1);  // TYPE_ORDER
      w.EndStruct();
      w.EndStruct();
    }
  }
  w.EndStruct();
  return w.bytes();
}

PageHeader DecodePageHeader(const uint8_t* data, size_t size, size_t* header_bytes) {
  ThriftReader r(data, size);
  PageHeader h;
  bool has_type = false, has_sizes = false;
  ForFields(r, [&](int16_t id, TType t) {
    switch (id) {
      case 1:
        h.type = r.ReadI32(t);
        has_type = true;
        return true;
      case 2:
        h.uncompressed_page_size = r.ReadI32(t);
        has_sizes = true;
        return true;
      case 3:
        h.compressed_page_size = r.ReadI32(t);
        return true;
      case 5:
        ExpectType(t, TType::kStruct, "data_page_header");
        ForFields(r, [&](int16_t f, TType ft) {
          switch (f) {
            case 1:
              h.num_values = r.ReadI32(ft);
              return true;
            case 2:
              h.encoding = r.ReadI32(ft);
              return true;
            case 3:
              h.definition_level_encoding = r.ReadI32(ft);
              return true;
            case 4:
              h.repetition_level_encoding = r.ReadI32(ft);
              return true;
            default:
              return false;
          }
        });
        if (h.type == kDataPage) h.has_header = true;
        return true;
      case 7:
        ExpectType(t, TType::kStruct, "dictionary_page_header");
        ForFields(r, [&](int16_t f, TType ft) {
          switch (f) {
            case 1:
              h.num_values = r.ReadI32(ft);
              return true;
            case 2:
              h.encoding = r.ReadI32(ft);
              return true;
            default:
              return false;
          }
        });
        if (h.type == kDictionaryPage) h.has_header = true;
        return true;
      case 8:
        ExpectType(t, TType::kStruct, "data_page_header_v2");
        ForFields(r, [&](int16_t f, TType ft) {
          switch (f) {
            case 1:
              h.num_values = r.ReadI32(ft);
              return true;
            case 2:
              h.num_nulls = r.ReadI32(ft);
              return true;
            case 3:
              h.num_rows = r.ReadI32(ft);
              return true;
            case 4:
              h.encoding = r.ReadI32(ft);
              return true;
            case 5:
              h.definition_levels_byte_length = r.ReadI32(ft);
              return true;
            case 6:
              h.repetition_levels_byte_length = r.ReadI32(ft);
              return true;
            case 7:
              h.is_compressed = r.ReadBool(ft);
              return true;
            default:
              return false;
          }
        });
        if (h.type == kDataPageV2) h.has_header = true;
        return true;
      default:
        return false;
    }
  });
  if (!has_type || !has_sizes)
    throw std::runtime_error("thrift: page header lacks its type or sizes");
  *header_bytes = r.consumed();
  return h;
}

std::string EncodePageHeader(const PageHeader& h) {
  ThriftWriter w;
  w.BeginStruct();
  w.FieldI32(1, h.type);
  w.FieldI32(2, h.uncompressed_page_size);
  w.FieldI32(3, h.compressed_page_size);
  if (h.type == kDataPage) {
    w.FieldStruct(5);
    w.FieldI32(1, h.num_values);
    w.FieldI32(2, h.encoding);
    w.FieldI32(3, h.definition_level_encoding);
    w.FieldI32(4, h.repetition_level_encoding);
    w.EndStruct();
  } else if (h.type == kDictionaryPage) {
    w.FieldStruct(7);
    w.FieldI32(1, h.num_values);
    w.FieldI32(2, h.encoding);
    w.EndStruct();
  } else if (h.type == kDataPageV2) {
    w.FieldStruct(8);
    w.FieldI32(1, h.num_values);
    w.FieldI32(2, h.num_nulls);
    w.FieldI32(3, h.num_rows);
    w.FieldI32(4, h.encoding);
    w.FieldI32(5, h.definition_levels_byte_length);
    w.FieldI32(6, h.repetition_levels_byte_length);
    w.FieldBool(7, h.is_compressed);
    w.EndStruct();
  } else {
    throw std::logic_error("EncodePageHeader: unknown page type");
  }
  w.EndStruct();
  return w.bytes();
}

}  // namespace d3p::interop::parquet::internal
