// The main() of every GoogleTest binary (d3p_test in cmake/d3p_module.cmake). Each test process
// gets a temporary folder of its own, $TMPDIR/d3p-test-<pid> (TMPDIR is pointed at it, so
// std::filesystem::temp_directory_path, mkstemp and child processes use it), removed when the
// process's tests have passed. The suite then leaves nothing behind in /tmp however a test
// names its scratch files (a run of it used to leave several hundred MB there); a failed
// process keeps its folder and names it, for the post-mortem.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <system_error>

namespace {

class TempDirEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path base = fs::temp_directory_path(ec);
    if (ec) return;  // no usable TMPDIR: leave it to the tests to fail
    dir_ = base / ("d3p-test-" + std::to_string(::getpid()));
    fs::remove_all(dir_, ec);
    if (!fs::create_directories(dir_, ec) || ec) {
      dir_.clear();
      return;
    }
    ::setenv("TMPDIR", dir_.c_str(), 1);
  }
  void TearDown() override {
    if (dir_.empty()) return;
    if (!::testing::UnitTest::GetInstance()->Passed()) {
      std::cerr << "test temporary files kept in " << dir_.string() << "\n";
      return;
    }
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

 private:
  std::filesystem::path dir_;
};

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::AddGlobalTestEnvironment(new TempDirEnvironment);
  return RUN_ALL_TESTS();
}
