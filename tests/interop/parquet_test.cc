// parquet::Writer -> parquet::Reader round trips for every type, codec and layout; the
// writer's atomicity, validation, statistics and encodings; hand-built files for what d3p does
// not write but must read (data page v2, legacy 2-level and bare repeated lists, int8/16,
// uint32); the RLE / bit-packed hybrid.
#include "interop/parquet.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "interop/thrift_parquet.h"

namespace pq = d3p::interop::parquet;
namespace pi = d3p::interop::parquet::internal;
namespace fs = std::filesystem;

namespace {

std::string TempDir() {
  std::string d = fs::temp_directory_path() / ("d3p_parquet_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::string Slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

pi::FileMetaData Footer(const std::string& bytes) {
  uint32_t len;
  std::memcpy(&len, bytes.data() + bytes.size() - 8, 4);
  return pi::DecodeFileMetaData(
      reinterpret_cast<const uint8_t*>(bytes.data()) + bytes.size() - 8 - len, len);
}

pq::Column Col(const std::string& name, pq::Type t, bool list = false, bool optional = false) {
  pq::Column c;
  c.info = {name, t, list, optional};
  if (list) c.offsets.push_back(0);
  return c;
}

// One column of every kind, `rows` rows, values drawn from `seed`.
std::vector<pq::Column> Sample(int64_t rows, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<pq::Column> c = {
      Col("bool", pq::Type::kBool),
      Col("i32", pq::Type::kInt32),
      Col("i64", pq::Type::kInt64),
      Col("f32", pq::Type::kFloat),
      Col("f64", pq::Type::kDouble),
      Col("task", pq::Type::kString),
      Col("uniq", pq::Type::kString),
      Col("opt_i64", pq::Type::kInt64, false, true),
      Col("opt_f64", pq::Type::kDouble, false, true),
      Col("opt_s", pq::Type::kString, false, true),
      Col("opt_b", pq::Type::kBool, false, true),
      Col("state", pq::Type::kFloat, true),
      Col("ragged", pq::Type::kDouble, true, true),
      Col("tags", pq::Type::kString, true),
      Col("ids", pq::Type::kInt64, true, true),
      Col("flags", pq::Type::kBool, true),
  };
  for (auto& col : c) col.rows = rows;
  for (int64_t r = 0; r < rows; ++r) {
    c[0].i64.push_back(rng() % 2);
    c[1].i64.push_back(static_cast<int32_t>(rng()));
    c[2].i64.push_back((static_cast<int64_t>(rng()) << 32) ^ rng());
    c[3].f64.push_back(static_cast<float>(std::ldexp(static_cast<double>(rng()) - 2e9, -20)));
    c[4].f64.push_back(std::ldexp(static_cast<double>(rng()), -7) - 1e7);
    c[5].str.push_back(std::string("task ") + std::to_string(rng() % 3));
    c[6].str.push_back("u" + std::to_string(r) + std::string(rng() % 5, 'x'));
    const bool p7 = rng() % 4 != 0;
    c[7].i64.push_back(p7 ? static_cast<int64_t>(rng()) - (1LL << 31) : 0);
    c[7].valid.push_back(p7);
    const bool p8 = rng() % 3 != 0;
    c[8].f64.push_back(p8 ? rng() * 0.25 : 0);
    c[8].valid.push_back(p8);
    const bool p9 = rng() % 2 != 0;
    c[9].str.push_back(p9 ? std::string(rng() % 20, static_cast<char>('a' + r % 26)) : "");
    c[9].valid.push_back(p9);
    const bool p10 = rng() % 5 != 0;
    c[10].i64.push_back(p10 ? rng() % 2 : 0);
    c[10].valid.push_back(p10);
    for (int k = 0; k < 6; ++k) c[11].f64.push_back(static_cast<float>(r * 0.5 + k));
    c[11].offsets.push_back(c[11].f64.size());
    const bool p12 = rng() % 7 != 0;
    c[12].valid.push_back(p12);
    if (p12)
      for (uint32_t k = rng() % 5; k > 0; --k) c[12].f64.push_back(rng() * 1e-3);
    c[12].offsets.push_back(c[12].f64.size());
    for (uint32_t k = rng() % 3; k > 0; --k) c[13].str.push_back(k % 2 ? "odd" : "even");
    c[13].offsets.push_back(c[13].str.size());
    const bool p14 = rng() % 3 != 0;
    c[14].valid.push_back(p14);
    if (p14)
      for (uint32_t k = rng() % 4; k > 0; --k) c[14].i64.push_back(rng() % 1000);
    c[14].offsets.push_back(c[14].i64.size());
    for (uint32_t k = rng() % 4; k > 0; --k) c[15].i64.push_back(rng() % 2);
    c[15].offsets.push_back(c[15].i64.size());
  }
  return c;
}

std::vector<pq::ColumnInfo> Infos(const std::vector<pq::Column>& cols) {
  std::vector<pq::ColumnInfo> out;
  for (const auto& c : cols) out.push_back(c.info);
  return out;
}

void ExpectSame(const pq::Column& want, const pq::Column& got) {
  const std::string& n = want.info.name;
  EXPECT_EQ(got.info.type, want.info.type) << n;
  EXPECT_EQ(got.info.list, want.info.list) << n;
  EXPECT_EQ(got.info.optional, want.info.optional) << n;
  ASSERT_EQ(got.rows, want.rows) << n;
  EXPECT_EQ(got.i64, want.i64) << n;
  EXPECT_EQ(got.str, want.str) << n;
  ASSERT_EQ(got.f64.size(), want.f64.size()) << n;
  for (size_t k = 0; k < want.f64.size(); ++k) {
    const double w =
        want.info.type == pq::Type::kFloat ? static_cast<float>(want.f64[k]) : want.f64[k];
    ASSERT_EQ(got.f64[k], w) << n << " value " << k;
  }
  EXPECT_EQ(got.offsets, want.offsets) << n;
  // Nulls are the same rows; a column written with no null reads with `valid` empty.
  std::vector<uint8_t> wv = want.valid;
  if (std::count(wv.begin(), wv.end(), 0) == 0) wv.clear();
  EXPECT_EQ(got.valid, wv) << n;
}

class RoundTrip : public ::testing::TestWithParam<std::tuple<pq::Codec, bool>> {};

TEST_P(RoundTrip, EveryTypeComesBackExactly) {
  const auto [codec, dictionary] = GetParam();
  const std::string path =
      TempDir() + "/rt_" + pq::Name(codec) + (dictionary ? "_d" : "_p") + ".parquet";
  const int64_t rows = 2500;
  std::vector<pq::Column> cols = Sample(rows, 7);
  pq::WriterOptions o;
  o.codec = codec;
  o.dictionary = dictionary;
  o.row_group_rows = 1000;
  o.metadata = {{"huggingface", "{\"info\": 1}"}, {"empty", ""}};
  auto w = pq::Writer::Create(path, Infos(cols), o);
  w->Append(cols);
  EXPECT_GT(w->BytesWritten(), 0);
  const int64_t size = w->Close();
  EXPECT_EQ(size, static_cast<int64_t>(fs::file_size(path)));

  auto r = pq::Reader::Open(path);
  EXPECT_EQ(r->rows(), rows);
  EXPECT_EQ(r->row_groups(), 3);
  ASSERT_EQ(r->columns().size(), cols.size());
  EXPECT_TRUE(r->unsupported().empty());
  EXPECT_EQ(r->Metadata("huggingface"), "{\"info\": 1}");
  EXPECT_EQ(r->Metadata("missing"), "");
  for (const auto& c : cols) {
    EXPECT_TRUE(r->Has(c.info.name));
    ExpectSame(c, r->Read(c.info.name));
  }
  EXPECT_FALSE(r->Has("nope"));
  EXPECT_THROW(r->Read("nope"), std::runtime_error);

  const pi::FileMetaData m = Footer(Slurp(path));
  EXPECT_EQ(m.created_by.rfind("d3p ", 0), 0u) << m.created_by;
  const int want_codec = codec == pq::Codec::kNone     ? pi::kUncompressed
                         : codec == pq::Codec::kSnappy ? pi::kSnappy
                         : codec == pq::Codec::kZstd   ? pi::kZstd
                                                       : pi::kGzip;
  ASSERT_EQ(m.row_groups.size(), 3u);
  for (const auto& g : m.row_groups)
    for (const auto& cc : g.columns) EXPECT_EQ(cc.meta_data.codec, want_codec);
}

INSTANTIATE_TEST_SUITE_P(Codecs, RoundTrip,
                         ::testing::Combine(::testing::Values(pq::Codec::kNone, pq::Codec::kSnappy,
                                                              pq::Codec::kZstd, pq::Codec::kGzip),
                                            ::testing::Bool()));

TEST(ParquetWriter, SmallAppendsAndRowGroupsAcrossThem) {
  const std::string path = TempDir() + "/batches.parquet";
  std::vector<pq::Column> all = Sample(777, 3);
  auto w = pq::Writer::Create(path, Infos(all), {pq::Codec::kZstd, 100, true, {}});
  // Appends one row at a time for a while, then the rest at once.
  auto rows_of = [&](int64_t begin, int64_t end) {
    std::vector<pq::Column> part;
    for (const auto& c : all) {
      pq::Column p = Col(c.info.name, c.info.type, c.info.list, c.info.optional);
      p.rows = end - begin;
      const int64_t v0 = c.info.list ? c.offsets[begin] : begin;
      const int64_t v1 = c.info.list ? c.offsets[end] : end;
      if (!c.i64.empty()) p.i64.assign(c.i64.begin() + v0, c.i64.begin() + v1);
      if (!c.f64.empty()) p.f64.assign(c.f64.begin() + v0, c.f64.begin() + v1);
      if (!c.str.empty()) p.str.assign(c.str.begin() + v0, c.str.begin() + v1);
      if (c.info.list) {
        p.offsets.clear();
        for (int64_t r = begin; r <= end; ++r) p.offsets.push_back(c.offsets[r] - v0);
      }
      if (!c.valid.empty()) p.valid.assign(c.valid.begin() + begin, c.valid.begin() + end);
      part.push_back(p);
    }
    return part;
  };
  for (int64_t r = 0; r < 150; ++r) w->Append(rows_of(r, r + 1));
  w->Append(rows_of(150, 777));
  w->Close();
  auto r = pq::Reader::Open(path);
  EXPECT_EQ(r->row_groups(), 8);
  for (const auto& c : all) ExpectSame(c, r->Read(c.info.name));
}

TEST(ParquetWriter, EmptyFileHasSchemaAndNoRows) {
  const std::string path = TempDir() + "/empty.parquet";
  auto w = pq::Writer::Create(path, {{"a", pq::Type::kInt64}, {"l", pq::Type::kFloat, true}});
  w->Close();
  auto r = pq::Reader::Open(path);
  EXPECT_EQ(r->rows(), 0);
  EXPECT_EQ(r->row_groups(), 0);
  ASSERT_EQ(r->columns().size(), 2u);
  pq::Column l = r->Read("l");
  EXPECT_EQ(l.rows, 0);
  EXPECT_EQ(l.offsets, std::vector<int64_t>{0});
}

TEST(ParquetWriter, PartialFileUntilCloseAndRemovedWithoutClose) {
  const std::string dir = TempDir();
  const std::string path = dir + "/atomic.parquet";
  {
    std::ofstream(path) << "old contents";
    auto w = pq::Writer::Create(path, {{"a", pq::Type::kInt64}});
    pq::Column a = Col("a", pq::Type::kInt64);
    a.rows = 3;
    a.i64 = {1, 2, 3};
    w->Append({a});
    EXPECT_TRUE(fs::exists(path + ".partial"));
    EXPECT_EQ(Slurp(path), "old contents");
  }  // destroyed without Close
  EXPECT_FALSE(fs::exists(path + ".partial"));
  EXPECT_EQ(Slurp(path), "old contents");
  auto w = pq::Writer::Create(path, {{"a", pq::Type::kInt64}});
  w->Close();
  EXPECT_FALSE(fs::exists(path + ".partial"));
  EXPECT_EQ(pq::Reader::Open(path)->rows(), 0);
  EXPECT_THROW(w->Close(), std::invalid_argument);
}

TEST(ParquetWriter, RefusesMismatchedAppends) {
  const std::string path = TempDir() + "/bad.parquet";
  auto w = pq::Writer::Create(path, {{"a", pq::Type::kInt32}, {"l", pq::Type::kFloat, true}});
  pq::Column a = Col("a", pq::Type::kInt32), l = Col("l", pq::Type::kFloat, true);
  a.rows = l.rows = 2;
  a.i64 = {1, 2};
  l.f64 = {1, 2, 3};
  l.offsets = {0, 1, 3};
  w->Append({a, l});  // fine
  auto bad = [&](std::vector<pq::Column> cols) {
    EXPECT_THROW(w->Append(cols), std::invalid_argument);
  };
  bad({a});     // column count
  bad({l, a});  // order / names
  pq::Column t = a;
  t.info.type = pq::Type::kInt64;
  bad({t, l});  // type
  t = a;
  t.i64 = {1LL << 40, 0};
  bad({t, l});  // not an int32
  t = a;
  t.valid = {1, 0};
  bad({t, l});  // null in a required column
  pq::Column m = l;
  m.offsets = {0, 2, 1};
  bad({a, m});  // decreasing offsets
  m.offsets = {0, 1, 4};
  bad({a, m});  // past the values
  m = l;
  m.rows = 3;
  bad({a, m});  // row counts differ
  m = l;
  m.info.optional = true;
  m.valid = {1, 0};
  bad({a, m});  // nulls in a list column that is not optional
  EXPECT_THROW(pq::Writer::Create(path, {}), std::invalid_argument);
  EXPECT_THROW(pq::Writer::Create(path, {{"x", pq::Type::kBool}, {"x", pq::Type::kBool}}),
               std::invalid_argument);
  w->Close();
  EXPECT_EQ(pq::Reader::Open(path)->rows(), 2);
}

TEST(ParquetWriter, NullListsMustBeEmpty) {
  const std::string path = TempDir() + "/nulllist.parquet";
  auto w = pq::Writer::Create(path, {{"l", pq::Type::kInt64, true, true}});
  pq::Column l = Col("l", pq::Type::kInt64, true, true);
  l.rows = 2;
  l.i64 = {1, 2};
  l.offsets = {0, 1, 2};
  l.valid = {1, 0};
  EXPECT_THROW(w->Append({l}), std::invalid_argument);
  l.i64 = {1};
  l.offsets = {0, 1, 1};
  w->Append({l});
  w->Close();
  pq::Column got = pq::Reader::Open(path)->Read("l");
  EXPECT_EQ(got.valid, (std::vector<uint8_t>{1, 0}));
  EXPECT_EQ(got.offsets, (std::vector<int64_t>{0, 1, 1}));
}

TEST(ParquetWriter, SchemaStatisticsAndDictionaries) {
  const std::string path = TempDir() + "/stats.parquet";
  std::vector<pq::Column> cols = {Col("x", pq::Type::kInt64, false, true),
                                  Col("s", pq::Type::kString), Col("u", pq::Type::kString),
                                  Col("v", pq::Type::kFloat, true), Col("d", pq::Type::kDouble)};
  for (int r = 0; r < 100; ++r) {
    cols[0].i64.push_back(r % 10 == 0 ? 0 : 50 - r);
    cols[0].valid.push_back(r % 10 != 0);
    cols[1].str.push_back(r % 2 ? "beta" : "alpha");
    cols[2].str.push_back("unique-" + std::to_string(r));
    cols[3].f64.insert(cols[3].f64.end(), {r * 1.0, -r * 1.0});
    cols[3].offsets.push_back(cols[3].f64.size());
    cols[4].f64.push_back(r == 5 ? NAN : r * 0.5);
  }
  for (auto& c : cols) c.rows = 100;
  auto w = pq::Writer::Create(path, Infos(cols), {pq::Codec::kSnappy, 1000, true, {}});
  w->Append(cols);
  w->Close();
  const pi::FileMetaData m = Footer(Slurp(path));
  // schema: root, x, s, u, v (LIST) > list (repeated) > element, d
  ASSERT_EQ(m.schema.size(), 8u);
  EXPECT_EQ(m.schema[0].num_children, 5);
  EXPECT_EQ(m.schema[1].repetition, pi::kOptional);
  EXPECT_EQ(m.schema[2].converted_type, pi::kUtf8);
  EXPECT_EQ(m.schema[2].logical.kind, pi::kLogicalString);
  EXPECT_EQ(m.schema[4].converted_type, pi::kList);
  EXPECT_EQ(m.schema[4].logical.kind, pi::kLogicalList);
  EXPECT_EQ(m.schema[5].name, "list");
  EXPECT_EQ(m.schema[5].repetition, pi::kRepeated);
  EXPECT_EQ(m.schema[6].name, "element");
  EXPECT_EQ(m.schema[6].type, pi::kFloat);
  const auto& cc = m.row_groups.at(0).columns;
  ASSERT_EQ(cc.size(), 5u);
  auto le64 = [](const std::string& b) {
    int64_t v;
    std::memcpy(&v, b.data(), 8);
    return v;
  };
  const pi::Statistics& sx = cc[0].meta_data.statistics;
  EXPECT_EQ(sx.null_count, 10);
  EXPECT_EQ(le64(sx.min_value), 50 - 99);
  EXPECT_EQ(le64(sx.max_value), 49);
  EXPECT_EQ(cc[1].meta_data.statistics.min_value, "alpha");
  EXPECT_EQ(cc[1].meta_data.statistics.max_value, "beta");
  auto has = [](const std::vector<int>& e, int x) {
    return std::find(e.begin(), e.end(), x) != e.end();
  };
  EXPECT_TRUE(has(cc[1].meta_data.encodings, pi::kRleDictionary));   // two values: pays
  EXPECT_FALSE(has(cc[2].meta_data.encodings, pi::kRleDictionary));  // unique: does not
  EXPECT_GE(cc[1].meta_data.dictionary_page_offset, 4);
  EXPECT_EQ(cc[3].meta_data.path_in_schema, (std::vector<std::string>{"v", "list", "element"}));
  EXPECT_EQ(cc[3].meta_data.num_values, 200);
  float lo, hi;
  std::memcpy(&lo, cc[3].meta_data.statistics.min_value.data(), 4);
  std::memcpy(&hi, cc[3].meta_data.statistics.max_value.data(), 4);
  EXPECT_EQ(lo, -99.0f);
  EXPECT_EQ(hi, 99.0f);
  double dlo, dhi;  // NaN is left out of min / max
  std::memcpy(&dlo, cc[4].meta_data.statistics.min_value.data(), 8);
  std::memcpy(&dhi, cc[4].meta_data.statistics.max_value.data(), 8);
  EXPECT_EQ(dlo, -0.0);
  EXPECT_TRUE(std::signbit(dlo));
  EXPECT_EQ(dhi, 49.5);
  auto r = pq::Reader::Open(path);
  pq::Column d = r->Read("d");
  EXPECT_TRUE(std::isnan(d.f64[5]));
  EXPECT_EQ(d.f64[6], 3.0);
}

TEST(ParquetNames, CodecsAndTypes) {
  for (pq::Codec c : {pq::Codec::kNone, pq::Codec::kSnappy, pq::Codec::kZstd, pq::Codec::kGzip})
    EXPECT_EQ(pq::ParseCodec(pq::Name(c)), c);
  EXPECT_EQ(pq::ParseCodec("uncompressed"), pq::Codec::kNone);
  EXPECT_THROW(pq::ParseCodec("lz4"), std::invalid_argument);
  EXPECT_STREQ(pq::Name(pq::Type::kString), "string");
  EXPECT_STREQ(pq::Name(pq::Type::kBool), "bool");
}

TEST(ParquetHybrid, EncodeDecodeEveryBitWidth) {
  std::mt19937 rng(11);
  for (int bw = 0; bw <= 32; ++bw) {
    std::vector<uint32_t> v;
    const uint64_t mask = bw == 32 ? 0xffffffffu : (uint64_t{1} << bw) - 1;
    for (int i = 0; i < 1000; ++i) {
      // Long runs and noise, so both run kinds appear.
      const uint32_t x = static_cast<uint32_t>(rng() & mask);
      const int n = rng() % 3 == 0 ? 1 + rng() % 40 : 1;
      v.insert(v.end(), n, x);
    }
    std::string enc;
    pi::EncodeHybrid(v, bw, &enc);
    std::vector<uint32_t> dec;
    pi::DecodeHybrid(reinterpret_cast<const uint8_t*>(enc.data()), enc.size(), bw, v.size(), &dec);
    EXPECT_EQ(dec, v) << "bit width " << bw;
    if (bw > 0) {
      dec.clear();
      EXPECT_THROW(pi::DecodeHybrid(reinterpret_cast<const uint8_t*>(enc.data()), enc.size() / 2,
                                    bw, v.size(), &dec),
                   std::runtime_error);
    }
  }
}

}  // namespace
