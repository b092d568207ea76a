// Test helper for the DuckDB judge (parquet_judge.sh):
//   parquet_tool dump FILE...   one JSON object per file: rows, row groups, the columns' values
//                               (null for nulls, arrays for lists), unsupported columns, and
//                               for a column Read refuses, its error message
//   parquet_tool pages FILE     the page types of every column chunk ("DATA_PAGE_V2": 3, ...)
//   parquet_tool write DIR [ROWS]
//                               d3p's own files (every codec, dictionary on and off, lists,
//                               strings, nulls) of ROWS rows (default 1000) in four row groups,
//                               and DIR/expected.json of what was written
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "interop/parquet.h"
#include "interop/thrift_parquet.h"

namespace pq = d3p::interop::parquet;

namespace {

std::string Quote(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\')
      o += '\\', o += static_cast<char>(c);
    else if (c < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else
      o += static_cast<char>(c);
  }
  return o + "\"";
}

std::string Value(const pq::Column& c, size_t k) {
  switch (c.info.type) {
    case pq::Type::kBool:
      return c.i64[k] ? "true" : "false";
    case pq::Type::kInt32:
    case pq::Type::kInt64:
      return std::to_string(c.i64[k]);
    case pq::Type::kFloat:
    case pq::Type::kDouble: {
      char b[40];
      std::snprintf(b, sizeof b, "%.17g", c.f64[k]);
      return b;
    }
    case pq::Type::kString:
      return Quote(c.str[k]);
  }
  return "null";
}

// A column as a JSON array of rows.
std::string ColumnJson(const pq::Column& c) {
  std::string o = "[";
  for (int64_t r = 0; r < c.rows; ++r) {
    if (r) o += ",";
    if (!c.valid.empty() && !c.valid[r]) {
      o += "null";
      continue;
    }
    if (!c.info.list) {
      o += Value(c, r);
      continue;
    }
    o += "[";
    for (int64_t k = c.offsets[r]; k < c.offsets[r + 1]; ++k) {
      if (k > c.offsets[r]) o += ",";
      o += Value(c, k);
    }
    o += "]";
  }
  return o + "]";
}

int Dump(int argc, char** argv) {
  std::cout << "{";
  for (int i = 2; i < argc; ++i) {
    auto r = pq::Reader::Open(argv[i]);
    std::string name = argv[i];
    name = name.substr(name.find_last_of('/') + 1);
    std::cout << (i > 2 ? ",\n" : "") << Quote(name) << ":{\"rows\":" << r->rows()
              << ",\"row_groups\":" << r->row_groups() << ",\"types\":{";
    bool first = true;
    for (const pq::ColumnInfo& c : r->columns()) {
      std::cout << (first ? "" : ",") << Quote(c.name) << ":"
                << Quote(std::string(c.list ? "list<" : "") + pq::Name(c.type) +
                         (c.list ? ">" : ""));
      first = false;
    }
    std::cout << "},\"unsupported\":{";
    first = true;
    for (const auto& [n, why] : r->unsupported()) {
      std::cout << (first ? "" : ",") << Quote(n) << ":" << Quote(why);
      first = false;
    }
    std::cout << "},\"errors\":{";
    std::string columns;
    first = true;
    for (const pq::ColumnInfo& c : r->columns()) {
      try {
        pq::Column col = r->Read(c.name);
        columns += (columns.empty() ? "" : ",") + Quote(c.name) + ":" + ColumnJson(col);
      } catch (const std::runtime_error& e) {
        std::cout << (first ? "" : ",") << Quote(c.name) << ":" << Quote(e.what());
        first = false;
      }
    }
    std::cout << "},\"columns\":{" << columns << "}}";
  }
  std::cout << "}\n";
  return 0;
}

int Pages(const std::string& path) {
  using namespace d3p::interop::parquet::internal;
  std::ifstream f(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  uint32_t len;
  std::memcpy(&len, bytes.data() + bytes.size() - 8, 4);
  FileMetaData m = DecodeFileMetaData(
      reinterpret_cast<const uint8_t*>(bytes.data()) + bytes.size() - 8 - len, len);
  std::map<std::string, int> counts;
  static const char* const kNames[] = {"DATA_PAGE", "INDEX_PAGE", "DICTIONARY_PAGE",
                                       "DATA_PAGE_V2"};
  for (const RowGroup& g : m.row_groups)
    for (const ColumnChunk& c : g.columns) {
      int64_t pos = c.meta_data.dictionary_page_offset > 0 ? c.meta_data.dictionary_page_offset
                                                           : c.meta_data.data_page_offset;
      int64_t seen = 0;
      while (seen < c.meta_data.num_values) {
        size_t hb;
        PageHeader h = DecodePageHeader(reinterpret_cast<const uint8_t*>(bytes.data()) + pos,
                                        bytes.size() - pos, &hb);
        counts[h.type >= 0 && h.type < 4 ? kNames[h.type] : "?"]++;
        if (h.type == kDataPage || h.type == kDataPageV2) seen += h.num_values;
        pos += hb + h.compressed_page_size;
      }
    }
  std::cout << "{";
  bool first = true;
  for (const auto& [k, v] : counts)
    std::cout << (first ? "" : ",") << Quote(k) << ":" << v, first = false;
  std::cout << "}\n";
  return 0;
}

// Deterministic contents for the written files.
std::vector<pq::Column> Contents(int64_t rows) {
  std::vector<pq::Column> cols(12);
  auto info = [](const char* n, pq::Type t, bool list = false, bool opt = false) {
    return pq::ColumnInfo{n, t, list, opt};
  };
  cols[0].info = info("i64", pq::Type::kInt64);
  cols[1].info = info("i32", pq::Type::kInt32);
  cols[2].info = info("f64", pq::Type::kDouble);
  cols[3].info = info("f32", pq::Type::kFloat);
  cols[4].info = info("flag", pq::Type::kBool);
  cols[5].info = info("task", pq::Type::kString);               // low cardinality
  cols[6].info = info("note", pq::Type::kString);               // unique values
  cols[7].info = info("maybe", pq::Type::kInt64, false, true);  // nulls
  cols[8].info = info("maybe_s", pq::Type::kString, false, true);
  cols[9].info = info("state", pq::Type::kFloat, true);           // fixed-size list
  cols[10].info = info("ragged", pq::Type::kDouble, true, true);  // empty and null lists
  cols[11].info = info("ids", pq::Type::kInt32, true);
  const char* tasks[] = {"pick the cube", "place it", "h\xc3\xa9llo \xe2\x9c\x93"};
  for (auto& c : cols) {
    c.rows = rows;
    if (c.info.list) c.offsets.push_back(0);
  }
  for (int64_t r = 0; r < rows; ++r) {
    cols[0].i64.push_back(r * 1000003 - 5000000000LL);
    cols[1].i64.push_back(static_cast<int32_t>(r % 7) - 3);
    cols[2].f64.push_back(r * 0.1 - 3.25);
    cols[3].f64.push_back(static_cast<float>(r) / 3.0f);
    cols[4].i64.push_back(r % 3 == 0);
    cols[5].str.push_back(tasks[r % 3]);
    cols[6].str.push_back("row " + std::to_string(r) + (r % 2 ? " \"quoted\"" : ""));
    cols[7].i64.push_back(r % 4 == 1 ? 0 : r * r);
    cols[7].valid.push_back(r % 4 != 1);
    cols[8].str.push_back(r % 5 == 2 ? "" : "s" + std::to_string(r % 9));
    cols[8].valid.push_back(r % 5 != 2);
    for (int k = 0; k < 7; ++k) cols[9].f64.push_back(static_cast<float>(r + k * 0.5));
    cols[9].offsets.push_back(cols[9].f64.size());
    const int len = static_cast<int>(r % 4);  // 0 .. 3 values; every 6th row null
    cols[10].valid.push_back(r % 6 != 5);
    if (r % 6 != 5)
      for (int k = 0; k < len; ++k) cols[10].f64.push_back(r * 1.5 + k);
    cols[10].offsets.push_back(cols[10].f64.size());
    for (int k = 0; k < static_cast<int>(r % 3); ++k) cols[11].i64.push_back(k * 10 + r % 5);
    cols[11].offsets.push_back(cols[11].i64.size());
  }
  return cols;
}

int Write(const std::string& dir, int64_t rows) {
  std::ofstream expected(dir + "/expected.json");
  expected << "{";
  bool first = true;
  for (pq::Codec codec : {pq::Codec::kNone, pq::Codec::kSnappy, pq::Codec::kZstd, pq::Codec::kGzip})
    for (bool dict : {true, false}) {
      std::vector<pq::Column> cols = Contents(rows);
      std::vector<pq::ColumnInfo> infos;
      for (const auto& c : cols) infos.push_back(c.info);
      pq::WriterOptions o;
      o.codec = codec;
      o.dictionary = dict;
      o.row_group_rows = rows * 3 / 10;  // four row groups
      o.metadata = {{"d3p.test", "codec " + std::string(pq::Name(codec))}};
      const std::string name =
          std::string("d3p_") + pq::Name(codec) + (dict ? "_dict" : "_plain") + ".parquet";
      auto w = pq::Writer::Create(dir + "/" + name, infos, o);
      // Appended in uneven batches so that row groups cut across Append calls.
      int64_t done = 0;
      for (int64_t batch :
           {rows / 1000, rows / 4, rows - rows / 1000 - rows / 4 - rows * 3 / 10, rows * 3 / 10}) {
        std::vector<pq::Column> part;
        for (const auto& c : cols) {
          pq::Column p;
          p.info = c.info;
          p.rows = batch;
          const int64_t v0 = c.info.list ? c.offsets[done] : done;
          const int64_t v1 = c.info.list ? c.offsets[done + batch] : done + batch;
          if (!c.i64.empty()) p.i64.assign(c.i64.begin() + v0, c.i64.begin() + v1);
          if (!c.f64.empty()) p.f64.assign(c.f64.begin() + v0, c.f64.begin() + v1);
          if (!c.str.empty()) p.str.assign(c.str.begin() + v0, c.str.begin() + v1);
          if (c.info.list)
            for (int64_t r = done; r <= done + batch; ++r) p.offsets.push_back(c.offsets[r] - v0);
          if (!c.valid.empty())
            p.valid.assign(c.valid.begin() + done, c.valid.begin() + done + batch);
          part.push_back(p);
        }
        w->Append(part);
        done += batch;
      }
      w->Close();
      expected << (first ? "" : ",\n") << Quote(name) << ":{\"rows\":" << rows
               << ",\"row_groups\":4,\"kv\":{\"d3p.test\":" << Quote(o.metadata[0].second)
               << "},\"columns\":{";
      first = false;
      for (size_t i = 0; i < cols.size(); ++i)
        expected << (i ? "," : "") << Quote(cols[i].info.name) << ":" << ColumnJson(cols[i]);
      expected << "}}";
    }
  expected << "}\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string cmd = argc > 1 ? argv[1] : "";
    if (cmd == "dump" && argc > 2) return Dump(argc, argv);
    if (cmd == "pages" && argc == 3) return Pages(argv[2]);
    if (cmd == "write" && (argc == 3 || argc == 4))
      return Write(argv[2], argc == 4 ? std::stoll(argv[3]) : 1000);
    std::cerr << "usage: parquet_tool dump FILE... | pages FILE | write DIR\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "parquet_tool: " << e.what() << "\n";
    return 1;
  }
}
