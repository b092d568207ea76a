// Hand-built parquet files: what d3p reads but does not write (data page v2 with and without
// compression, RLE booleans, legacy 2-level and bare repeated lists, int8 / int16 / uint32),
// what it refuses by name (maps, structs, nested lists, INT96, decimals, uint64, LZ4_RAW,
// DELTA_*, null list elements), and hostile files (truncations, bad magic, sizes and counts
// past the bytes, byte flips), which must give std::runtime_error naming the file (and the
// column), never a crash, a hang or a huge allocation.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "interop/parquet.h"
#include "interop/thrift_parquet.h"

namespace pq = d3p::interop::parquet;
namespace pi = d3p::interop::parquet::internal;

namespace {

const char kName[] = "built.parquet";

std::string Le32(uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

std::string Hybrid(const std::vector<uint32_t>& v, int bw) {
  std::string s;
  pi::EncodeHybrid(v, bw, &s);
  return s;
}
std::string LevelsV1(const std::vector<uint32_t>& v, int bw) {
  std::string h = Hybrid(v, bw);
  return Le32(static_cast<uint32_t>(h.size())) + h;
}
template <typename T>
std::string Plain(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
std::string PlainStrings(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += Le32(static_cast<uint32_t>(x.size())) + x;
  return s;
}

std::string Compress(int codec, const std::string& s) {
  return pi::Compress(codec, reinterpret_cast<const uint8_t*>(s.data()), s.size());
}

std::string PageV1(int32_t n, int encoding, const std::string& payload,
                   int codec = pi::kUncompressed) {
  pi::PageHeader h;
  h.type = pi::kDataPage;
  h.num_values = n;
  h.encoding = encoding;
  std::string body = Compress(codec, payload);
  h.uncompressed_page_size = static_cast<int32_t>(payload.size());
  h.compressed_page_size = static_cast<int32_t>(body.size());
  return pi::EncodePageHeader(h) + body;
}

std::string PageV2(int32_t n, int32_t nulls, int32_t rows, int encoding, const std::string& rep,
                   const std::string& def, const std::string& values, int codec, bool compress) {
  pi::PageHeader h;
  h.type = pi::kDataPageV2;
  h.num_values = n;
  h.num_nulls = nulls;
  h.num_rows = rows;
  h.encoding = encoding;
  h.repetition_levels_byte_length = static_cast<int32_t>(rep.size());
  h.definition_levels_byte_length = static_cast<int32_t>(def.size());
  h.is_compressed = compress;
  std::string body = compress ? Compress(codec, values) : values;
  h.uncompressed_page_size = static_cast<int32_t>(rep.size() + def.size() + values.size());
  h.compressed_page_size = static_cast<int32_t>(rep.size() + def.size() + body.size());
  return pi::EncodePageHeader(h) + rep + def + body;
}

std::string DictPage(int32_t n, const std::string& payload, int codec = pi::kUncompressed) {
  pi::PageHeader h;
  h.type = pi::kDictionaryPage;
  h.num_values = n;
  h.encoding = pi::kPlain;
  std::string body = Compress(codec, payload);
  h.uncompressed_page_size = static_cast<int32_t>(payload.size());
  h.compressed_page_size = static_cast<int32_t>(body.size());
  return pi::EncodePageHeader(h) + body;
}

pi::SchemaElement Leaf(const std::string& name, int type, int rep) {
  pi::SchemaElement e;
  e.name = name;
  e.type = type;
  e.repetition = rep;
  return e;
}
pi::SchemaElement Group(const std::string& name, int rep, int children, int converted = -1) {
  pi::SchemaElement e;
  e.name = name;
  e.repetition = rep;
  e.num_children = children;
  e.converted_type = converted;
  if (converted == pi::kList) e.logical.kind = pi::kLogicalList;
  return e;
}

// One leaf's column chunk: its pages and metadata (offsets filled in by Build).
struct Chunk {
  std::string pages;
  int type = pi::kInt32;
  int codec = pi::kUncompressed;
  int64_t num_values = 0;
  std::vector<std::string> path;
  bool dictionary = false;  // the first page is a dictionary page
};

// A file of one row group. `schema` excludes the root.
std::string Build(const std::vector<pi::SchemaElement>& schema, int top_children,
                  const std::vector<Chunk>& chunks, int64_t rows,
                  pi::FileMetaData* meta_out = nullptr) {
  std::string file = "PAR1";
  pi::FileMetaData m;
  pi::SchemaElement root;
  root.name = "schema";
  root.num_children = top_children;
  m.schema.push_back(root);
  m.schema.insert(m.schema.end(), schema.begin(), schema.end());
  m.num_rows = rows;
  pi::RowGroup g;
  g.num_rows = rows;
  for (const Chunk& c : chunks) {
    pi::ColumnChunk cc;
    cc.has_meta_data = true;
    cc.meta_data.type = c.type;
    cc.meta_data.codec = c.codec;
    cc.meta_data.num_values = c.num_values;
    cc.meta_data.path_in_schema = c.path;
    cc.meta_data.encodings = {pi::kPlain, pi::kRle};
    cc.meta_data.total_compressed_size = static_cast<int64_t>(c.pages.size());
    cc.meta_data.total_uncompressed_size = static_cast<int64_t>(c.pages.size());
    if (c.dictionary) cc.meta_data.dictionary_page_offset = static_cast<int64_t>(file.size());
    cc.meta_data.data_page_offset = static_cast<int64_t>(file.size());
    if (c.dictionary) {  // the data pages start after the dictionary page
      size_t hb;
      pi::PageHeader h = pi::DecodePageHeader(reinterpret_cast<const uint8_t*>(c.pages.data()),
                                              c.pages.size(), &hb);
      cc.meta_data.data_page_offset += static_cast<int64_t>(hb + h.compressed_page_size);
    }
    file += c.pages;
    g.columns.push_back(cc);
  }
  m.row_groups.push_back(g);
  if (meta_out) *meta_out = m;
  std::string footer = pi::EncodeFileMetaData(m);
  return file + footer + Le32(static_cast<uint32_t>(footer.size())) + "PAR1";
}

std::unique_ptr<pq::Reader> Open(const std::string& bytes) {
  return pq::Reader::OpenBytes(bytes, kName);
}

// Runs `f`, expecting a std::runtime_error whose message holds every one of `parts`.
template <typename F>
void ExpectError(F f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one naming " << parts[0];
  } catch (const std::runtime_error& e) {
    for (const auto& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

// An optional int32 "x" over 6 rows in two v2 pages (snappy-compressed values, then raw
// values), a 3-level optional list<float> "l" with an empty and a null list, a dictionary
// string "s" in a v2 page, an RLE-encoded boolean "b".
TEST(ParquetBuilt, DataPageV2) {
  const int sn = pi::kSnappy;
  Chunk x;
  x.path = {"x"};
  x.codec = sn;
  x.num_values = 6;
  x.pages =
      PageV2(3, 1, 3, pi::kPlain, "", Hybrid({1, 0, 1}, 1), Plain<int32_t>({7, -9}), sn, true) +
      PageV2(3, 0, 3, pi::kPlain, "", Hybrid({1, 1, 1}, 1), Plain<int32_t>({1, 2, 3}), sn, false);
  Chunk l;
  l.path = {"l", "list", "element"};
  l.type = pi::kFloat;
  l.codec = pi::kZstd;
  // rows: [1.5, 2.5], [], null, [4], [5, 6, 7], [8]
  std::vector<uint32_t> rep = {0, 1, 0, 0, 0, 0, 1, 1, 0}, def = {3, 3, 1, 0, 3, 3, 3, 3, 3};
  l.num_values = 9;
  l.pages = PageV2(9, 2, 6, pi::kPlain, Hybrid(rep, 1), Hybrid(def, 2),
                   Plain<float>({1.5f, 2.5f, 4, 5, 6, 7, 8}), pi::kZstd, true);
  Chunk s;
  s.path = {"s"};
  s.type = pi::kByteArray;
  s.codec = pi::kGzip;
  s.num_values = 6;
  s.dictionary = true;
  s.pages = DictPage(2, PlainStrings({"left", "right"}), pi::kGzip) +
            PageV2(6, 0, 6, pi::kRleDictionary, "", "",
                   std::string(1, '\1') + Hybrid({1, 0, 0, 1, 1, 1}, 1), pi::kGzip, true);
  Chunk b;
  b.path = {"b"};
  b.type = pi::kBoolean;
  b.num_values = 6;
  std::string bits = Hybrid({1, 1, 0, 1, 0, 0}, 1);
  b.pages = PageV2(6, 0, 6, pi::kRle, "", "", Le32(static_cast<uint32_t>(bits.size())) + bits,
                   pi::kUncompressed, false);
  pi::SchemaElement sl = Leaf("s", pi::kByteArray, pi::kRequired);
  sl.converted_type = pi::kUtf8;
  const std::string bytes =
      Build({Leaf("x", pi::kInt32, pi::kOptional), Group("l", pi::kOptional, 1, pi::kList),
             Group("list", pi::kRepeated, 1), Leaf("element", pi::kFloat, pi::kOptional), sl,
             Leaf("b", pi::kBoolean, pi::kRequired)},
            4, {x, l, s, b}, 6);
  // D3P_PARQUET_SEEDS=DIR saves the file (fuzz/corpus/parquet/built_v2.parquet came from here).
  if (const char* dir = std::getenv("D3P_PARQUET_SEEDS"))
    std::ofstream(std::string(dir) + "/built_v2.parquet", std::ios::binary) << bytes;
  auto r = Open(bytes);
  ASSERT_EQ(r->columns().size(), 4u);
  pq::Column cx = r->Read("x");
  EXPECT_EQ(cx.i64, (std::vector<int64_t>{7, 0, -9, 1, 2, 3}));
  EXPECT_EQ(cx.valid, (std::vector<uint8_t>{1, 0, 1, 1, 1, 1}));
  pq::Column cl = r->Read("l");
  EXPECT_TRUE(cl.info.list && cl.info.optional);
  EXPECT_EQ(cl.info.type, pq::Type::kFloat);
  EXPECT_EQ(cl.f64, (std::vector<double>{1.5, 2.5, 4, 5, 6, 7, 8}));
  EXPECT_EQ(cl.offsets, (std::vector<int64_t>{0, 2, 2, 2, 3, 6, 7}));
  EXPECT_EQ(cl.valid, (std::vector<uint8_t>{1, 1, 0, 1, 1, 1}));
  EXPECT_EQ(r->Read("s").str,
            (std::vector<std::string>{"right", "left", "left", "right", "right", "right"}));
  EXPECT_EQ(r->Read("b").i64, (std::vector<int64_t>{1, 1, 0, 1, 0, 0}));
}

// pyarrow's dictionary fallback: a dictionary page, a dictionary-encoded data page, then PLAIN
// pages once the dictionary grew too large, in one chunk (float values, optional).
TEST(ParquetBuilt, DictionaryThenPlainFallback) {
  Chunk f;
  f.path = {"f"};
  f.type = pi::kFloat;
  f.codec = pi::kSnappy;
  f.num_values = 7;
  f.dictionary = true;
  f.pages =
      DictPage(3, Plain<float>({0.5f, -1, 8}), pi::kSnappy) +
      PageV1(4, pi::kRleDictionary,
             LevelsV1({1, 1, 0, 1}, 1) + std::string(1, '\2') + Hybrid({2, 0, 1}, 2), pi::kSnappy) +
      PageV1(3, pi::kPlain, LevelsV1({1, 0, 1}, 1) + Plain<float>({3.25f, 9}), pi::kSnappy);
  pq::Column c = Open(Build({Leaf("f", pi::kFloat, pi::kOptional)}, 1, {f}, 7))->Read("f");
  EXPECT_EQ(c.f64, (std::vector<double>{8, 0.5, 0, -1, 3.25, 0, 9}));
  EXPECT_EQ(c.valid, (std::vector<uint8_t>{1, 1, 0, 1, 1, 0, 1}));
}

// Legacy lists: a 2-level list (the repeated leaf is the element), a bare repeated leaf, and
// int8 / int16 / uint32 INT32 columns.
TEST(ParquetBuilt, LegacyListsAndSmallInts) {
  Chunk a;
  a.path = {"a", "array"};
  a.num_values = 5;  // rows: [1, 2], null, [], [3]
  a.pages = PageV1(
      5, pi::kPlain,
      LevelsV1({0, 1, 0, 0, 0}, 1) + LevelsV1({2, 2, 0, 1, 2}, 2) + Plain<int32_t>({1, 2, 3}));
  Chunk b;
  b.path = {"b"};
  b.type = pi::kInt64;
  b.num_values = 5;  // rows: [10], [11, 12], [], [13]
  b.pages = PageV1(5, pi::kPlain,
                   LevelsV1({0, 0, 1, 0, 0}, 1) + LevelsV1({1, 1, 1, 0, 1}, 1) +
                       Plain<int64_t>({10, 11, 12, 13}));
  auto small = [](const std::string& n, int bits, bool is_signed, std::vector<int32_t> v) {
    Chunk c;
    c.path = {n};
    c.num_values = 4;
    c.pages = PageV1(4, pi::kPlain, Plain<int32_t>(v));
    pi::SchemaElement e = Leaf(n, pi::kInt32, pi::kRequired);
    e.logical.kind = pi::kLogicalInteger;
    e.logical.bit_width = bits;
    e.logical.is_signed = is_signed;
    return std::make_pair(c, e);
  };
  auto i8 = small("i8", 8, true, {-128, 127, 0, -1});
  auto i16 = small("i16", 16, true, {-32768, 32767, 5, -5});
  auto u32 = small("u32", 32, false, {-1, 0, static_cast<int32_t>(4000000000u), 1});
  Chunk u64;
  u64.path = {"u64"};
  u64.type = pi::kInt64;
  u64.num_values = 4;
  u64.pages = PageV1(4, pi::kPlain, Plain<int64_t>({1, 2, 3, 4}));
  pi::SchemaElement eu64 = Leaf("u64", pi::kInt64, pi::kRequired);
  eu64.converted_type = pi::kUint64;
  auto r =
      Open(Build({Group("a", pi::kOptional, 1, pi::kList), Leaf("array", pi::kInt32, pi::kRepeated),
                  Leaf("b", pi::kInt64, pi::kRepeated), i8.second, i16.second, u32.second, eu64},
                 6, {a, b, i8.first, i16.first, u32.first, u64}, 4));
  pq::Column ca = r->Read("a");
  EXPECT_EQ(ca.i64, (std::vector<int64_t>{1, 2, 3}));
  EXPECT_EQ(ca.offsets, (std::vector<int64_t>{0, 2, 2, 2, 3}));
  EXPECT_EQ(ca.valid, (std::vector<uint8_t>{1, 0, 1, 1}));
  pq::Column cb = r->Read("b");
  EXPECT_TRUE(cb.info.list);
  EXPECT_EQ(cb.i64, (std::vector<int64_t>{10, 11, 12, 13}));
  EXPECT_EQ(cb.offsets, (std::vector<int64_t>{0, 1, 3, 3, 4}));
  EXPECT_EQ(r->Read("i8").i64, (std::vector<int64_t>{-128, 127, 0, -1}));
  EXPECT_EQ(r->Read("i16").info.type, pq::Type::kInt32);
  pq::Column cu = r->Read("u32");
  EXPECT_EQ(cu.info.type, pq::Type::kInt64);
  EXPECT_EQ(cu.i64, (std::vector<int64_t>{4294967295LL, 0, 4000000000LL, 1}));
  ASSERT_EQ(r->unsupported().size(), 1u);
  EXPECT_EQ(r->unsupported()[0].second, "uint64 column");
  EXPECT_FALSE(r->Has("u64"));
  ExpectError([&] { r->Read("u64"); }, {kName, "'u64'", "uint64 column"});
}

TEST(ParquetBuilt, UnsupportedFeaturesAreNamed) {
  // Schema-level: map, struct, list of struct, nested list, INT96, FIXED_LEN_BYTE_ARRAY,
  // decimal; each listed by unsupported() while the plain column next to them reads.
  Chunk ok;
  ok.path = {"ok"};
  ok.num_values = 1;
  ok.pages = PageV1(1, pi::kPlain, Plain<int32_t>({42}));
  auto dummy = [](std::vector<std::string> path, int type) {
    Chunk c;
    c.path = path;
    c.type = type;
    c.num_values = 1;
    c.pages = PageV1(1, pi::kPlain, std::string(12, '\0'));
    return c;
  };
  pi::SchemaElement dec = Leaf("dec", pi::kInt64, pi::kRequired);
  dec.converted_type = pi::kDecimal;
  std::vector<pi::SchemaElement> schema = {Leaf("ok", pi::kInt32, pi::kRequired),
                                           Group("m", pi::kOptional, 1, pi::kMap),
                                           Group("key_value", pi::kRepeated, 2),
                                           Leaf("key", pi::kByteArray, pi::kRequired),
                                           Leaf("value", pi::kInt32, pi::kOptional),
                                           Group("st", pi::kOptional, 1),
                                           Leaf("x", pi::kDouble, pi::kRequired),
                                           Group("ls", pi::kOptional, 1, pi::kList),
                                           Group("list", pi::kRepeated, 1),
                                           Group("element", pi::kOptional, 1),
                                           Leaf("y", pi::kInt32, pi::kOptional),
                                           Group("nl", pi::kOptional, 1, pi::kList),
                                           Group("list", pi::kRepeated, 1),
                                           Group("element", pi::kOptional, 1, pi::kList),
                                           Group("list", pi::kRepeated, 1),
                                           Leaf("element", pi::kInt32, pi::kOptional),
                                           Leaf("t96", pi::kInt96, pi::kRequired),
                                           Leaf("flba", pi::kFixedLenByteArray, pi::kRequired),
                                           dec};
  auto r = Open(Build(
      schema, 8,
      {ok, dummy({"m", "key_value", "key"}, pi::kByteArray),
       dummy({"m", "key_value", "value"}, pi::kInt32), dummy({"st", "x"}, pi::kDouble),
       dummy({"ls", "list", "element", "y"}, pi::kInt32),
       dummy({"nl", "list", "element", "list", "element"}, pi::kInt32), dummy({"t96"}, pi::kInt96),
       dummy({"flba"}, pi::kFixedLenByteArray), dummy({"dec"}, pi::kInt64)},
      1));
  ASSERT_EQ(r->columns().size(), 1u);
  EXPECT_EQ(r->Read("ok").i64, std::vector<int64_t>{42});
  const std::vector<std::pair<std::string, std::string>> want = {
      {"m", "map column"},
      {"st", "struct column"},
      {"ls", "list of struct column"},
      {"nl", "nested list column"},
      {"t96", "INT96 column"},
      {"flba", "FIXED_LEN_BYTE_ARRAY column"},
      {"dec", "decimal column"}};
  EXPECT_EQ(r->unsupported(), want);
  for (const auto& [n, why] : want) ExpectError([&] { r->Read(n); }, {kName, "'" + n + "'", why});

  // Chunk-level: codecs and encodings.
  auto one = [](int codec, int encoding, const std::string& payload) {
    Chunk c;
    c.path = {"v"};
    c.codec = codec;
    c.num_values = 1;
    c.pages = PageV1(1, encoding, payload);
    return Open(Build({Leaf("v", pi::kInt32, pi::kRequired)}, 1, {c}, 1));
  };
  ExpectError([&] { one(pi::kLz4Raw, pi::kPlain, "1234")->Read("v"); },
              {kName, "'v'", "LZ4_RAW codec"});
  ExpectError([&] { one(pi::kBrotli, pi::kPlain, "1234")->Read("v"); }, {kName, "BROTLI codec"});
  ExpectError([&] { one(pi::kLz4, pi::kPlain, "1234")->Read("v"); }, {"LZ4 codec"});
  ExpectError([&] { one(pi::kUncompressed, pi::kDeltaBinaryPacked, "1234")->Read("v"); },
              {kName, "'v'", "DELTA_BINARY_PACKED encoding"});
  ExpectError([&] { one(pi::kUncompressed, pi::kByteStreamSplit, "1234")->Read("v"); },
              {"BYTE_STREAM_SPLIT encoding"});

  // A null element inside a list.
  Chunk l;
  l.path = {"l", "list", "element"};
  l.num_values = 2;
  l.pages = PageV1(2, pi::kPlain, LevelsV1({0, 1}, 1) + LevelsV1({3, 2}, 2) + Plain<int32_t>({1}));
  auto rl = Open(Build({Group("l", pi::kOptional, 1, pi::kList), Group("list", pi::kRepeated, 1),
                        Leaf("element", pi::kInt32, pi::kOptional)},
                       1, {l}, 1));
  ExpectError([&] { rl->Read("l"); }, {kName, "'l'", "null element"});
}

// A small valid file with a dictionary, nulls and a list, for the hostile tests to damage.
std::string Valid() {
  Chunk s;
  s.path = {"s"};
  s.type = pi::kByteArray;
  s.codec = pi::kSnappy;
  s.num_values = 4;
  s.dictionary = true;
  s.pages =
      DictPage(2, PlainStrings({"a", "b"}), pi::kSnappy) +
      PageV1(4, pi::kRleDictionary,
             LevelsV1({1, 1, 0, 1}, 1) + std::string(1, '\1') + Hybrid({1, 0, 1}, 1), pi::kSnappy);
  Chunk l;
  l.path = {"l", "list", "element"};
  l.type = pi::kDouble;
  l.codec = pi::kZstd;
  l.num_values = 6;  // rows: [1, 2], [], [3, 4], []
  l.pages = PageV1(6, pi::kPlain,
                   LevelsV1({0, 1, 0, 0, 1, 0}, 1) + LevelsV1({1, 1, 0, 1, 1, 0}, 1) +
                       Plain<double>({1, 2, 3, 4}),
                   pi::kZstd);
  return Build({Leaf("s", pi::kByteArray, pi::kOptional), Group("l", pi::kRequired, 1, pi::kList),
                Group("list", pi::kRepeated, 1), Leaf("element", pi::kDouble, pi::kRequired)},
               2, {s, l}, 4);
}

TEST(ParquetHostile, ValidBaseline) {
  auto r = Open(Valid());
  pq::Column s = r->Read("s");
  EXPECT_EQ(s.str, (std::vector<std::string>{"b", "a", "", "b"}));
  EXPECT_EQ(s.valid, (std::vector<uint8_t>{1, 1, 0, 1}));
  pq::Column l = r->Read("l");
  EXPECT_EQ(l.f64, (std::vector<double>{1, 2, 3, 4}));
  EXPECT_EQ(l.offsets, (std::vector<int64_t>{0, 2, 2, 4, 4}));
}

TEST(ParquetHostile, MissingShortAndBadMagic) {
  ExpectError([] { pq::Reader::Open("/nonexistent/x.parquet"); }, {"/nonexistent/x.parquet"});
  ExpectError([] { Open("PAR1PAR1"); }, {kName, "too short"});
  std::string v = Valid();
  std::string bad = v;
  bad[0] = 'X';
  ExpectError([&] { Open(bad); }, {kName, "bad magic"});
  bad = v;
  bad[bad.size() - 1] = 'X';
  ExpectError([&] { Open(bad); }, {kName, "bad magic"});
  bad = v;
  std::string big = Le32(0x7fffffff);
  bad.replace(bad.size() - 8, 4, big);
  ExpectError([&] { Open(bad); }, {kName, "footer"});
  bad.replace(bad.size() - 8, 4, Le32(0));
  ExpectError([&] { Open(bad); }, {kName, "footer"});
}

TEST(ParquetHostile, EveryTruncationFailsCleanly) {
  const std::string v = Valid();
  for (size_t n = 0; n < v.size(); ++n) {
    // A truncated file loses its tail magic; the footer of one cut inside the footer is garbage.
    EXPECT_THROW(Open(v.substr(0, n)), std::runtime_error) << n;
    std::string cut = v.substr(0, n) + v.substr(v.size() - 8);  // tail kept, middle cut
    try {
      auto r = Open(cut);
      for (const auto& c : r->columns()) r->Read(c.name);
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(kName), std::string::npos) << e.what();
    }
  }
}

TEST(ParquetHostile, ByteFlipsNeverCrash) {
  const std::string v = Valid();
  std::mt19937 rng(5);
  int errors = 0;
  for (int it = 0; it < 4000; ++it) {
    std::string b = v;
    for (int k = 1 + rng() % 3; k > 0; --k) b[rng() % b.size()] = static_cast<char>(rng());
    try {
      auto r = Open(b);
      for (const auto& c : r->columns()) r->Read(c.name);
    } catch (const std::runtime_error& e) {
      ++errors;
      EXPECT_NE(std::string(e.what()).find(kName), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(errors, 100);
}

TEST(ParquetHostile, SizesAndCountsPastTheBytes) {
  auto int_file = [](const std::string& pages, int64_t num_values, int64_t rows,
                     int codec = pi::kUncompressed) {
    Chunk c;
    c.path = {"v"};
    c.codec = codec;
    c.num_values = num_values;
    c.pages = pages;
    return Open(Build({Leaf("v", pi::kInt32, pi::kRequired)}, 1, {c}, rows));
  };
  const std::string four = Plain<int32_t>({1, 2, 3, 4});
  EXPECT_EQ(int_file(PageV1(4, pi::kPlain, four), 4, 4)->Read("v").i64.size(), 4u);
  // Page size past the end of the chunk.
  pi::PageHeader h;
  h.type = pi::kDataPage;
  h.num_values = 4;
  h.uncompressed_page_size = h.compressed_page_size = 1 << 30;
  ExpectError([&] { int_file(pi::EncodePageHeader(h) + four, 4, 4)->Read("v"); },
              {kName, "'v'", "runs past the column chunk"});
  // Absurd num_values in the page header, in the chunk, in the row group.
  ExpectError([&] { int_file(PageV1(0x7fffffff, pi::kPlain, four), 4, 4)->Read("v"); },
              {kName, "'v'", "2147483647 values"});
  ExpectError([&] { int_file(PageV1(4, pi::kPlain, four), int64_t{1} << 40, 4)->Read("v"); },
              {kName, "'v'", "values"});
  ExpectError([&] { int_file(PageV1(4, pi::kPlain, four), 4, int64_t{1} << 40)->Read("v"); },
              {kName, "values"});
  // More values than the page's bytes hold.
  ExpectError([&] { int_file(PageV1(4, pi::kPlain, four.substr(0, 12)), 4, 4)->Read("v"); },
              {kName, "'v'", "need 16 bytes"});
  // A snappy page that claims to decompress to 1 GiB.
  h.uncompressed_page_size = 1 << 30;
  std::string body = Compress(pi::kSnappy, four);
  h.compressed_page_size = static_cast<int32_t>(body.size());
  ExpectError([&] { int_file(pi::EncodePageHeader(h) + body, 4, 4, pi::kSnappy)->Read("v"); },
              {kName, "'v'", "SNAPPY"});
  // The same with zstd and gzip: impossible ratios are refused before allocating.
  body = Compress(pi::kZstd, four);
  h.compressed_page_size = static_cast<int32_t>(body.size());
  ExpectError([&] { int_file(pi::EncodePageHeader(h) + body, 4, 4, pi::kZstd)->Read("v"); },
              {"ZSTD"});
  body = Compress(pi::kGzip, four);
  h.compressed_page_size = static_cast<int32_t>(body.size());
  ExpectError([&] { int_file(pi::EncodePageHeader(h) + body, 4, 4, pi::kGzip)->Read("v"); },
              {"GZIP"});
  // Too few pages for the chunk's values.
  ExpectError([&] { int_file(PageV1(2, pi::kPlain, four.substr(0, 8)), 4, 4)->Read("v"); },
              {kName, "ends after 2 of its 4 values"});
  // A dictionary index past the dictionary.
  Chunk d;
  d.path = {"v"};
  d.num_values = 2;
  d.dictionary = true;
  d.pages = DictPage(1, Plain<int32_t>({9})) +
            PageV1(2, pi::kRleDictionary, std::string(1, '\2') + Hybrid({0, 3}, 2));
  ExpectError([&] { Open(Build({Leaf("v", pi::kInt32, pi::kRequired)}, 1, {d}, 2))->Read("v"); },
              {kName, "dictionary index 3"});
  // An RLE run claiming 2^31 levels is cut at the page's values, not allocated.
  Chunk o;
  o.path = {"v"};
  o.num_values = 3;
  std::string run = {static_cast<char>(0xfe),
                     static_cast<char>(0xff),
                     static_cast<char>(0xff),
                     static_cast<char>(0xff),
                     0x0f,
                     1};
  o.pages = PageV1(3, pi::kPlain,
                   Le32(static_cast<uint32_t>(run.size())) + run + Plain<int32_t>({5, 6, 7}));
  auto ro = Open(Build({Leaf("v", pi::kInt32, pi::kOptional)}, 1, {o}, 3));
  EXPECT_EQ(ro->Read("v").i64, (std::vector<int64_t>{5, 6, 7}));
}

TEST(ParquetHostile, FooterContradictions) {
  pi::FileMetaData m;
  std::string v = Valid();
  Build({}, 0, {}, 0, &m);  // just to get a FileMetaData shape
  auto rebuild = [&](auto mutate) {
    std::string bytes = Valid();
    uint32_t len;
    std::memcpy(&len, bytes.data() + bytes.size() - 8, 4);
    pi::FileMetaData fm = pi::DecodeFileMetaData(
        reinterpret_cast<const uint8_t*>(bytes.data()) + bytes.size() - 8 - len, len);
    mutate(fm);
    std::string footer = pi::EncodeFileMetaData(fm);
    return bytes.substr(0, bytes.size() - 8 - len) + footer +
           Le32(static_cast<uint32_t>(footer.size())) + "PAR1";
  };
  ExpectError([&] { Open(rebuild([](pi::FileMetaData& f) { f.num_rows = 5; })); },
              {kName, "row groups hold 4 rows"});
  ExpectError(
      [&] { Open(rebuild([](pi::FileMetaData& f) { f.row_groups[0].num_rows = 1 << 30; })); },
      {kName, "row group 0"});
  ExpectError(
      [&] { Open(rebuild([](pi::FileMetaData& f) { f.row_groups[0].columns.pop_back(); })); },
      {kName, "column chunks"});
  ExpectError([&] { Open(rebuild([](pi::FileMetaData& f) { f.schema[0].num_children = 9; })); },
              {kName, "schema"});
  ExpectError(
      [&] {
        Open(rebuild([](pi::FileMetaData& f) {
          f.row_groups[0].columns[1].meta_data.data_page_offset = 1 << 30;
        }))->Read("l");
      },
      {kName, "'l'", "outside"});
  ExpectError(
      [&] {
        Open(rebuild([](pi::FileMetaData& f) {
          f.row_groups[0].columns[1].meta_data.type = pi::kInt32;
        }))->Read("l");
      },
      {kName, "'l'", "type"});
  ExpectError(
      [&] {
        Open(rebuild([](pi::FileMetaData& f) {
          f.row_groups[0].columns[1].meta_data.num_values = int64_t{1} << 40;
        }))->Read("l");
      },
      {kName, "'l'", "num_values"});
  // A schema nested 100 deep, and a footer of 100 nested structs in an unknown field.
  std::vector<pi::SchemaElement> deep;
  for (int i = 0; i < 100; ++i) deep.push_back(Group("g" + std::to_string(i), pi::kOptional, 1));
  deep.push_back(Leaf("x", pi::kInt32, pi::kOptional));
  ExpectError([&] { Open(Build(deep, 1, {}, 0)); }, {kName, "deeper"});
  std::string nest;
  for (int i = 0; i < 100; ++i) nest += static_cast<char>(0xfc);  // field delta 15, struct
  std::string footer = std::string("\x15\x02") + nest;            // version = 1, then the nesting
  std::string f = "PAR1" + footer + Le32(static_cast<uint32_t>(footer.size())) + "PAR1";
  ExpectError([&] { Open(f); }, {kName, "corrupt footer"});
}

}  // namespace
