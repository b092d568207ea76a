#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>

#include "tests/dataset/test_util.h"

namespace d3p::dataset {
namespace {

using testing::MakeEpisode;

class ValidateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Writer w = Writer::Create(path_, testing::SmallOptions(2, 4));
    w.Add(MakeEpisode(5, 0));
    w.Add(MakeEpisode(6, 10));
    w.Finish();
    ASSERT_TRUE(Validate(path_).empty());
    ReadInfo(path_);  // registers the zstd filter for the raw edits below
  }
  // Overwrites element `index` of a 1-D/2-D dataset through the HDF5 C API.
  template <typename T>
  void Poke(const char* dset, hsize_t row, hsize_t col, T value, hid_t type) {
    hid_t f = H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t d = H5Dopen2(f, dset, H5P_DEFAULT);
    hid_t space = H5Dget_space(d);
    int rank = H5Sget_simple_extent_ndims(space);
    hsize_t start[2] = {row, col}, count[2] = {1, 1};
    H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
    hsize_t one = 1;
    hid_t mem = H5Screate_simple(1, &one, nullptr);
    ASSERT_GE(H5Dwrite(d, type, mem, space, H5P_DEFAULT, &value), 0);
    (void)rank;
    H5Sclose(mem);
    H5Sclose(space);
    H5Dclose(d);
    H5Fclose(f);
  }
  std::string Problems() {
    std::string all;
    for (const Problem& p : Validate(path_)) all += p.object + ": " + p.message + "\n";
    return all;
  }
  testing::TempDir dir_;
  std::string path_ = dir_ / "d.h5";
};

TEST_F(ValidateTest, FindsNaNNamingFrameAndDim) {
  Poke("/frames/qpos", 7, 1, std::nanf(""), H5T_NATIVE_FLOAT);
  std::string p = Problems();
  EXPECT_NE(p.find("/frames/qpos: 1 non-finite values; first: frame 7 dim 1"), std::string::npos)
      << p;
  EXPECT_NE(p.find("/stats/qpos"), std::string::npos) << p;
}

TEST_F(ValidateTest, FindsTimestampsGoingBack) {
  Poke<int64_t>("/frames/timestamp_ns", 8, 0, 0, H5T_NATIVE_INT64);
  EXPECT_NE(Problems().find("/frames/timestamp_ns: episode 1 frame 3"), std::string::npos);
}

TEST_F(ValidateTest, FindsStatsInconsistentWithData) {
  Poke("/stats/action/max", 1, 0, 99.0f, H5T_NATIVE_FLOAT);
  EXPECT_NE(Problems().find("/stats/action/max: dim 1 is 99"), std::string::npos);
}

TEST_F(ValidateTest, FindsWindowsOutsideEpisodes) {
  Poke<int64_t>("/index/windows", 0, 0, 4, H5T_NATIVE_INT64);
  EXPECT_NE(Problems().find("/index/windows: 7 windows, 1 outside"), std::string::npos);
}

TEST_F(ValidateTest, FindsCorruptImageChunk) {
  // Flip bytes inside one stored chunk.
  hid_t f = H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  hid_t d = H5Dopen2(f, "/frames/images/cam1", H5P_DEFAULT);
  hsize_t offset[4] = {3, 0, 0, 0};
  hsize_t size = 0;
  H5Dget_chunk_storage_size(d, offset, &size);
  std::vector<uint8_t> raw(size);
  uint32_t mask = 0;
  H5Dread_chunk(d, H5P_DEFAULT, offset, &mask, raw.data());
  for (size_t i = 4; i < raw.size(); ++i) raw[i] ^= 0x5A;
  H5Dwrite_chunk(d, H5P_DEFAULT, 0, offset, raw.size(), raw.data());
  H5Dclose(d);
  H5Fclose(f);
  EXPECT_NE(Problems().find("/frames/images/cam1: 1 corrupt frames; first: frame 3"),
            std::string::npos);
  Reader r(path_);
  std::vector<uint8_t> img;
  EXPECT_THROW(r.ReadImage(1, 3, &img), std::runtime_error);
}

TEST_F(ValidateTest, NewerVersionIsAProblemAndAReadError) {
  hid_t f = H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  hid_t a = H5Aopen_by_name(f, "/", "format_version", H5P_DEFAULT, H5P_DEFAULT);
  int64_t v = 2;
  H5Awrite(a, H5T_NATIVE_INT64, &v);
  H5Aclose(a);
  H5Fclose(f);
  EXPECT_NE(Problems().find("format_version 2"), std::string::npos);
  try {
    ReadInfo(path_);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("newer than this d3p reads"), std::string::npos);
  }
}

TEST(ValidateForeign, AnotherLayoutIsOneClearProblem) {
  testing::TempDir dir;
  const std::string p = dir / "other.h5";
  hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  hid_t g = H5Gcreate2(f, "/data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(g);
  H5Fclose(f);
  std::vector<Problem> problems = Validate(p);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].message.find("not a d3p dataset"), std::string::npos);
}

}  // namespace
}  // namespace d3p::dataset
