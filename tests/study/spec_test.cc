// study/spec.cc: the study file is strict: a key given twice anywhere is refused naming the key
// and the file (issue 33 item 11), the eval names are the enums' own, a FIFO is not read.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "study/study.h"

namespace d3p::study {
namespace {

const std::string kStudy = R"(name: s
systems:
  - {name: d3p, preset: tiny}
tasks: [push_button]
train_seeds: [0]
demos: [3]
image_size: 32
)";

// The one-line message of ParseSpec(text), or "" when it parses.
std::string Error(const std::string& text) {
  try {
    ParseSpec(text, "f.yaml");
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(StudySpec, Parses) {
  const Spec s = ParseSpec(kStudy + "train: {steps: 2}\n", "f.yaml");
  ASSERT_EQ(s.systems.size(), 1u);
  ASSERT_EQ(s.train.size(), 1u);
  EXPECT_EQ(s.train[0].second, "2");
}

// Issue 30: a preset names no cameras, so each cell trains on its task's (its demos' cameras,
// in their order): peer tasks need no per-task override, the built-ins keep front and wrist.
TEST(StudySpec, CellsTrainOnTheirTasksCameras) {
  std::string text = kStudy;
  text.replace(text.find("tasks: [push_button]"), 20,
               "tasks: [push_button, metaworld/button-press-topdown, aloha/transfer-cube]");
  const Spec s = ParseSpec(text, "f.yaml");
  const std::vector<Cell> cells = Cells(s);
  ASSERT_EQ(cells.size(), 3u);
  std::map<std::string, std::vector<std::string>> want = {
      {"push_button", {"front", "wrist"}},
      {"metaworld/button-press-topdown", {"corner2", "gripperPOV"}},
      {"aloha/transfer-cube", {"top", "left_wrist", "right_wrist"}}};
  for (const Cell& c : cells)
    EXPECT_EQ(CellConfig(s, c, "d.h5", "out", "").cameras, want.at(c.task)) << c.task;
  // A system that names its cameras keeps them.
  text.replace(text.find("{name: d3p, preset: tiny}"), 25,
               "{name: d3p, preset: tiny, set: {cameras: [wrist]}}");
  const Spec named = ParseSpec(text, "f.yaml");
  EXPECT_EQ(CellConfig(named, Cells(named)[0], "d.h5", "out", "").cameras,
            std::vector<std::string>{"wrist"});
}

TEST(StudySpec, KeyGivenTwiceIsAnErrorNamingKeyAndFile) {
  // The last one used to win: a 100-million-step training from a typo.
  EXPECT_EQ(Error(kStudy + "train: {steps: 2, steps: 100000000}\n"),
            "f.yaml: train.steps: given twice (each key may appear once)");
  EXPECT_EQ(Error(kStudy + "train:\n  steps: 2\n  lr: 0.1\n  steps: 100000000\n"),
            "f.yaml: train.steps: given twice (each key may appear once)");
  EXPECT_EQ(Error(kStudy + "image_size: 64\n"),
            "f.yaml: image_size: given twice (each key may appear once)");
  std::string sys = kStudy;
  sys.replace(sys.find("{name: d3p, preset: tiny}"), 25,
              "{name: d3p, preset: tiny, set: {batch_size: 4, batch_size: 8}}");
  EXPECT_EQ(Error(sys),
            "f.yaml: systems[0].set.batch_size: given twice (each key may appear once)");
  EXPECT_EQ(Error(kStudy + "eval: {episodes: 2, episodes: 3}\n"),
            "f.yaml: eval.episodes: given twice (each key may appear once)");
}

TEST(StudySpec, EvalNamesAreTheEnumsNames) {
  auto with_eval = [](const std::string& eval) {
    std::string t = kStudy;
    t.replace(t.find("{name: d3p, preset: tiny}"), 25,
              "{name: d3p, preset: tiny, eval: {" + eval + "}}");
    return t;
  };
  EXPECT_EQ(Error(with_eval("aggregation: best")),
            "f.yaml: systems[0].eval.aggregation: 'best' is not one of authors|lowest_loss|newest");
  EXPECT_EQ(Error(with_eval("branches: both")),
            "f.yaml: systems[0].eval.branches: 'both' is not one of auto|dual|visual|fused");
  EXPECT_EQ(Error(kStudy + "eval: {device: tpu}\n"),
            "f.yaml: eval.device: 'tpu' is not one of cpu|cuda");
  const Spec s = ParseSpec(with_eval("aggregation: newest, branches: visual"), "f.yaml");
  EXPECT_EQ(s.systems[0].aggregation, "newest");
  EXPECT_EQ(s.systems[0].branches, "visual");
  EXPECT_EQ(ParseSpec(kStudy + "eval: {device: cuda}\n", "f.yaml").device, "cuda");
}

TEST(StudySpec, AFifoIsRefusedNotRead) {
  const std::string fifo = (std::filesystem::temp_directory_path() / "fifo.yaml").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  try {
    LoadSpec(fifo);
    FAIL() << "a FIFO was read as a study file";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), fifo + ": not a regular file (a FIFO)");
  }
  EXPECT_THROW(LoadSpec(fifo + ".missing"), std::runtime_error);
}

}  // namespace
}  // namespace d3p::study
