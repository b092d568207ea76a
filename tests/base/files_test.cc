// SameFile compares by identity (device + inode, or where a new path lands), not by spelling;
// RequireRegularFile refuses FIFOs, folders and devices and names missing files; ReadFile reads
// a file whole.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "base/base.h"

namespace fs = std::filesystem;
using d3p::base::RequireRegularFile;
using d3p::base::SameFile;

namespace {

std::string TempDir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("d3p-files-" + std::to_string(getpid()) + "-" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

std::string ErrorOf(const std::string& path) {
  try {
    RequireRegularFile(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(SameFile, ComparesByIdentityNotBySpelling) {
  const std::string dir = TempDir("same");
  std::ofstream(dir + "/a.h5") << "a";
  std::ofstream(dir + "/b.h5") << "b";
  fs::create_directories(dir + "/sub");
  EXPECT_TRUE(SameFile(dir + "/a.h5", dir + "/a.h5"));
  EXPECT_TRUE(SameFile(dir + "/a.h5", dir + "/./a.h5"));
  EXPECT_TRUE(SameFile(dir + "/a.h5", dir + "/sub/../a.h5"));
  EXPECT_FALSE(SameFile(dir + "/a.h5", dir + "/b.h5"));
  // A hard link and a symlink are the same file.
  fs::create_hard_link(dir + "/a.h5", dir + "/hard.h5");
  fs::create_symlink(dir + "/a.h5", dir + "/soft.h5");
  EXPECT_TRUE(SameFile(dir + "/a.h5", dir + "/hard.h5"));
  EXPECT_TRUE(SameFile(dir + "/soft.h5", dir + "/a.h5"));
  // Relative to the working folder.
  const fs::path cwd = fs::current_path();
  fs::current_path(dir);
  EXPECT_TRUE(SameFile("a.h5", "./a.h5"));
  EXPECT_TRUE(SameFile("./a.h5", dir + "/a.h5"));
  EXPECT_FALSE(SameFile("a.h5", "b.h5"));
  fs::current_path(cwd);
}

TEST(SameFile, NewPathComparesWhereItWouldLand) {
  const std::string dir = TempDir("new");
  std::ofstream(dir + "/a.h5") << "a";
  fs::create_directories(dir + "/sub");
  // Neither exists: same resolved place, or not.
  EXPECT_TRUE(SameFile(dir + "/new.h5", dir + "/sub/../new.h5"));
  EXPECT_FALSE(SameFile(dir + "/new.h5", dir + "/other.h5"));
  EXPECT_FALSE(SameFile(dir + "/a.h5", dir + "/sub/a.h5"));
  EXPECT_FALSE(SameFile(dir + "/a.h5", dir + "/missing-dir/a.h5"));
  EXPECT_FALSE(SameFile("", dir + "/a.h5"));
  EXPECT_FALSE(SameFile(dir + "/a.h5", ""));
}

TEST(RequireRegularFile, RefusesFifosFoldersAndDevices) {
  const std::string dir = TempDir("kind");
  std::ofstream(dir + "/f.h5") << "x";
  EXPECT_NO_THROW(RequireRegularFile(dir + "/f.h5"));
  fs::create_symlink(dir + "/f.h5", dir + "/link.h5");
  EXPECT_NO_THROW(RequireRegularFile(dir + "/link.h5"));

  ASSERT_EQ(mkfifo((dir + "/fifo.h5").c_str(), 0600), 0);
  EXPECT_EQ(ErrorOf(dir + "/fifo.h5"), dir + "/fifo.h5: not a regular file (a FIFO)");
  EXPECT_EQ(ErrorOf(dir), dir + ": not a regular file (a directory)");
  EXPECT_EQ(ErrorOf("/dev/null"), "/dev/null: not a regular file (a character device)");
  EXPECT_EQ(ErrorOf(dir + "/missing.h5"), dir + "/missing.h5: no such file");
  EXPECT_EQ(ErrorOf(dir + "/f.h5/below"), dir + "/f.h5/below: no such file");
}

TEST(ReadFile, ReadsBytesWholeAndNamesTheFile) {
  const std::string dir = TempDir("read");
  const std::string bytes("a\0b\r\nc", 6);
  std::ofstream(dir + "/f.bin", std::ios::binary) << bytes;
  EXPECT_EQ(d3p::base::ReadFile(dir + "/f.bin"), bytes);
  std::ofstream(dir + "/empty.txt");
  EXPECT_EQ(d3p::base::ReadFile(dir + "/empty.txt"), "");
  auto error_of = [](const std::string& path) {
    try {
      d3p::base::ReadFile(path);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error_of(dir + "/missing.txt"), dir + "/missing.txt: no such file");
  ASSERT_EQ(mkfifo((dir + "/fifo").c_str(), 0600), 0);
  EXPECT_EQ(error_of(dir + "/fifo"), dir + "/fifo: not a regular file (a FIFO)");
  if (geteuid() != 0) {  // root reads anything
    std::ofstream(dir + "/locked.txt") << "x";
    fs::permissions(dir + "/locked.txt", fs::perms::none);
    EXPECT_EQ(error_of(dir + "/locked.txt").rfind(dir + "/locked.txt: cannot read: ", 0), 0u);
  }
}

}  // namespace
