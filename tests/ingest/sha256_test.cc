// The provenance hash (ingest/sha256.cc): SHA-256 (SHA-NI or portable path, whichever this CPU
// takes) matches Python's hashlib on the same bytes.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "ingest/source.h"

namespace d3p::ingest::internal {
namespace {

std::vector<uint8_t> Pattern(size_t n) {
  std::vector<uint8_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = static_cast<uint8_t>((i * 7 + 3) % 251);
  return v;
}

TEST(Sha256, MatchesHashlib) {
  // Digests from /usr/bin/python3 hashlib.sha256 of the same bytes.
  EXPECT_EQ(Sha256Hex("abc", 3),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("", 0), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  std::vector<uint8_t> a(1000000, 'a');
  EXPECT_EQ(Sha256Hex(a.data(), a.size()),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  std::vector<uint8_t> p = Pattern(1000003);  // not a multiple of the 64-byte block
  const std::string want = "cfac01d21a4a2bf8dc11816e3b83d63d19e7f04b1921d5ae47379a08cf856cdd";
  EXPECT_EQ(Sha256Hex(p.data(), p.size()), want);
  std::string path =
      (std::filesystem::temp_directory_path() /
       ("d3p-sha-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed())))
          .string();
  {
    std::ofstream f(path, std::ios::binary);
    f.write(reinterpret_cast<const char*>(p.data()), static_cast<std::streamsize>(p.size()));
  }
  EXPECT_EQ(Sha256File(path), want);
  std::remove(path.c_str());
}

TEST(Sha256, EveryPaddingCase) {
  // Lengths around the 56-byte padding boundary, one and two final blocks; digests from
  // /usr/bin/python3 hashlib.sha256 of the same Pattern bytes.
  const std::pair<size_t, const char*> cases[] = {
      {55, "1deace58c745f3ecadde68a5923f494c3703fa73f0306483ccb898a5826e8d70"},
      {56, "06dbe23685750e4d3881ded95047abaf93fa8f9c5d3501dc57c717a72ff1398e"},
      {57, "011f4bced20a249afb834d24b3e4eca31ad5ea2bdd1d8a1a564c2d2410398e69"},
      {63, "47fb38b12335c9298d09280515c0666489a189d1554bb0ac1a0740806ce9d8b6"},
      {64, "dfa798724b1a8014994f363e5da7474ed26ce3757fb29e07aa47ad5a9352d37b"},
      {65, "dd2eab5a5507d7717c63ce953d9ac61752c21e664425ad1227054722a0d97f69"},
      {119, "c6e0f435df5d7d265baacca31e0602c00aa22fa6d3819aed664649294c743756"},
      {120, "17eb8960823a644bde3065620bb9d45931fe8993fd8eb692a17aff0fd725db6a"},
  };
  for (const auto& [n, want] : cases) {
    std::vector<uint8_t> p = Pattern(n);
    EXPECT_EQ(Sha256Hex(p.data(), p.size()), want) << n << " bytes";
  }
}

}  // namespace
}  // namespace d3p::ingest::internal
