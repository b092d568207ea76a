// The MCAP writer (d3p record's spools and raw files, the bench recording), read back by the MCAP
// reader (which checks the data and summary CRCs).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <vector>

#include "ingest/recording.h"

namespace d3p::ingest {
namespace {

namespace fs = std::filesystem;

std::string TempPath(const std::string& name) {
  return (fs::temp_directory_path() /
          ("d3p_mcap_writer_test_" + std::to_string(getpid()) + "_" + name))
      .string();
}

struct Got {
  std::string topic, type, encoding;
  int64_t log_ns;
  std::vector<uint8_t> bytes;
};

std::vector<Got> ReadAll(const std::string& path, std::vector<std::string>* warnings = nullptr) {
  std::unique_ptr<Recording> rec = OpenMcap(ByteSource::OpenFile(path));
  std::vector<Got> out;
  rec->Read([](int) { return true; },
            [&](const MessageView& m) {
              const TopicMeta& t = rec->topics()[m.topic];
              out.push_back({t.name, t.type, t.encoding, m.log_time_ns,
                             std::vector<uint8_t>(m.data, m.data + m.size)});
            });
  if (warnings) *warnings = rec->warnings();
  return out;
}

TEST(McapWriter, IngestReadsBackEveryMessageInOrder) {
  std::string path = TempPath("a.mcap");
  {
    McapWriter w(path, true, "test");
    uint16_t cam = w.Channel("/cam", "sensor_msgs/msg/Image", "uint8[] data");
    uint16_t js = w.Channel("/joint_states", "sensor_msgs/msg/JointState", "string[] name");
    EXPECT_EQ(w.Channel("/cam", "sensor_msgs/msg/Image", "uint8[] data"), cam);
    for (int i = 0; i < 50; ++i) {
      std::vector<uint8_t> b = {0, 1, 0, 0, static_cast<uint8_t>(i), 7, 7};
      w.Write(i % 3 == 0 ? cam : js, 1000 + i, 900 + i, b.data(), b.size());
    }
    EXPECT_EQ(w.messages(), 50);
    w.Close();
  }
  EXPECT_FALSE(fs::exists(path + ".partial"));
  std::vector<std::string> warnings;
  std::vector<Got> got = ReadAll(path, &warnings);
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  ASSERT_EQ(got.size(), 50u);
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(got[i].topic, i % 3 == 0 ? "/cam" : "/joint_states");
    EXPECT_EQ(got[i].type, i % 3 == 0 ? "sensor_msgs/msg/Image" : "sensor_msgs/msg/JointState");
    EXPECT_EQ(got[i].encoding, "cdr");
    EXPECT_EQ(got[i].log_ns, 1000 + i);
    EXPECT_EQ(got[i].bytes, (std::vector<uint8_t>{0, 1, 0, 0, static_cast<uint8_t>(i), 7, 7}));
  }
  // The summary lists both channels (d3p topics' counts come from it).
  std::vector<TopicSummary> sum = OpenMcap(ByteSource::OpenFile(path))->Summarize();
  ASSERT_EQ(sum.size(), 2u);
  EXPECT_EQ(sum[0].count + sum[1].count, 50);
  fs::remove(path);
}

TEST(McapWriter, DamagedBytesFailTheCrc) {
  std::string path = TempPath("b.mcap");
  {
    McapWriter w(path, false, "test");
    uint16_t c = w.Channel("/x", "std_msgs/msg/String", "string data");
    std::vector<uint8_t> b = {0, 1, 0, 0, 2, 0, 0, 0, 'a', 0};
    w.Write(c, 5, 5, b.data(), b.size());
    w.Close();
  }
  std::vector<char> bytes(fs::file_size(path));
  std::ifstream(path, std::ios::binary).read(bytes.data(), bytes.size());
  std::vector<Got> got = ReadAll(path);
  ASSERT_EQ(got.size(), 1u);
  // Flip the 'a' of the payload: the data-section CRC in Data End no longer matches.
  size_t at = std::string(bytes.begin(), bytes.end()).find(std::string("\x02\0\0\0a", 5));
  ASSERT_NE(at, std::string::npos);
  bytes[at + 4] = 'b';
  std::ofstream(path, std::ios::binary).write(bytes.data(), bytes.size());
  EXPECT_THROW(ReadAll(path), std::runtime_error);
  fs::remove(path);
}

TEST(McapWriter, UnclosedFileStaysReadableAsPartial) {
  std::string path = TempPath("c.mcap");
  {
    McapWriter w(path, false, "test");
    uint16_t c = w.Channel("/x", "std_msgs/msg/String", "string data");
    for (int i = 0; i < 10; ++i) {
      std::vector<uint8_t> b = {0, 1, 0, 0, 2, 0, 0, 0, static_cast<uint8_t>('a' + i), 0};
      w.Write(c, i, i, b.data(), b.size());
    }
    w.Flush();
  }  // destroyed without Close(), like a killed recorder
  EXPECT_FALSE(fs::exists(path));
  ASSERT_TRUE(fs::exists(path + ".partial"));
  std::vector<std::string> warnings;
  EXPECT_EQ(ReadAll(path + ".partial", &warnings).size(), 10u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("Footer"), std::string::npos) << warnings[0];
  fs::remove(path + ".partial");
}

TEST(McapWriter, CloseTwiceIsHarmlessAndWritingAfterCloseThrows) {
  std::string path = TempPath("d.mcap");
  McapWriter w(path, true, "test");
  uint16_t c = w.Channel("/x", "std_msgs/msg/String", "string data");
  std::vector<uint8_t> b = {0, 1, 0, 0, 2, 0, 0, 0, 'a', 0};
  w.Write(c, 5, 5, b.data(), b.size());
  w.Close();
  const uintmax_t size = fs::file_size(path);
  w.Close();
  EXPECT_EQ(fs::file_size(path), size);
  EXPECT_THROW(w.Write(c, 6, 6, b.data(), b.size()), std::runtime_error);
  EXPECT_EQ(ReadAll(path).size(), 1u);
  fs::remove(path);
}

TEST(McapWriter, UncreatablePathNamesIt) {
  try {
    McapWriter w("/nonexistent-dir/x.mcap", false, "test");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.mcap.partial"), std::string::npos);
  }
}

}  // namespace
}  // namespace d3p::ingest
