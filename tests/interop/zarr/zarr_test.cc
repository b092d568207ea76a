// Diffusion Policy / UMI zarr replay buffers (interop/zarr*.cc): directory and zip stores
// written by python3-zarr + numcodecs with every supported codec, ingested with Ingest(), judged
// by zarr + h5py (fixtures.py); and the errors a damaged store gives.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <tuple>

#include "dataset/dataset.h"
#include "ingest/ingest.h"
#include "tests/interop/foreign/test_util.h"

namespace d3p::ingest {
namespace {

using testing::Fixture;
using testing::Options;
using testing::TempDir;
namespace fs = std::filesystem;

constexpr int kStoredSize = 12;  // fixtures.py's H = W: no resize

// `writer`: "write" (zarr's own stores) or "deflate" (a directory store zipped with deflate).
void IngestAndJudge(const std::string& variant, const std::string& store_name, ActionSource action,
                    const std::string& action_name, const std::string& qpos_keys,
                    const std::string& joints = "", const std::string& writer = "write") {
  TempDir dir;
  std::string in = dir / store_name, out = dir / "out.h5";
  ASSERT_EQ(Fixture(writer + " " + variant + " " + in), 0) << variant;
  EXPECT_EQ(DetectFormat(in), "zarr") << variant;
  IngestOptions o = Options(in, out, kStoredSize);
  o.mapping.action = action;
  o.mapping.joints = joints;
  o.jobs = 2;
  IngestReport r = Ingest(o);
  EXPECT_EQ(r.episodes.size(), 3u) << variant;
  EXPECT_EQ(r.skipped, 0) << variant;
  EXPECT_EQ(Fixture("check " + out + " " + in + " " + action_name + " " + qpos_keys), 0)
      << variant << " " << store_name;
  EXPECT_TRUE(dataset::Validate(out).empty()) << variant;
}

TEST(Zarr, EveryCodecInADirectoryStore) {
  for (const char* v :
       {"blosc_lz4_shuffle", "blosc_zstd_bitshuffle", "blosc_zlib_noshuffle", "blosc_blosclz",
        "zstd_nested", "lz4_fortran", "zlib_bigendian", "gzip_ints", "none_i8", "float_images"})
    IngestAndJudge(v, "replay.zarr", ActionSource::kCommandTopic, "command", "state");
}

TEST(Zarr, ZipStores) {
  for (const char* v : {"blosc_lz4_shuffle", "blosc_zstd_bitshuffle", "zlib_bigendian", "none_i8"})
    IngestAndJudge(v, "replay.zarr.zip", ActionSource::kCommandTopic, "command", "state");
  // deflated entries, with the missing chunk of the directory store it was zipped from
  IngestAndJudge("zstd_nested", "zipped.zarr.zip", ActionSource::kCommandTopic, "command", "state",
                 "", "deflate");
}

TEST(Zarr, RobomimicKeysAndActionConventions) {
  const std::string keys = "robot0_eef_pos,robot0_eef_quat,robot0_gripper_qpos";
  IngestAndJudge("robomimic", "image.zarr.zip", ActionSource::kCommandTopic, "command", keys);
  IngestAndJudge("robomimic", "image.zarr", ActionSource::kObservedState, "observed", keys);
  IngestAndJudge("blosc_lz4_shuffle", "replay.zarr", ActionSource::kNextState, "next", "state");
  // --joints picks and orders the qpos arrays; a [N, 9, 2] array is flattened to 18 dims
  IngestAndJudge("zstd_nested", "replay.zarr", ActionSource::kCommandTopic, "command",
                 "keypoint,state", "keypoint,state");
}

// Issue 33 items 15 and 16: with the defaults (no --action, --image-size 128) a store's own
// data/action are the dataset's actions, and its 12 px cameras keep their size, both said in
// the provenance and the report; --action observed still gives a_t = q_t, and says the recorded
// actions were not used; an explicit size upscales, with an issue saying so.
TEST(Zarr, DefaultsKeepTheRecordedActionsAndTheSourceSize) {
  TempDir dir;
  std::string in = dir / "replay.zarr", out = dir / "out.h5";
  ASSERT_EQ(Fixture("write blosc_lz4_shuffle " + in), 0);
  IngestOptions o;  // d3p ingest IN -o OUT
  o.inputs = {in};
  o.output = out;
  IngestReport r = Ingest(o);
  EXPECT_EQ(Fixture("check " + out + " " + in + " command state"), 0);  // zarr + h5py judge
  dataset::DatasetInfo info = dataset::ReadInfo(out);
  EXPECT_EQ(info.action_kind, "replay_buffer:action");
  ASSERT_FALSE(info.cameras.empty());
  EXPECT_EQ(info.cameras[0].height, kStoredSize);
  const std::string& p = info.provenance_json;
  EXPECT_NE(p.find("\"action\":{\"note\":\"the source's recorded actions, the default"),
            std::string::npos)
      << p;
  EXPECT_NE(p.find("\"recorded\":\"data/action\""), std::string::npos) << p;
  EXPECT_NE(p.find("\"options\":{\"action\":\"command\""), std::string::npos) << p;
  EXPECT_NE(p.find("\"kept_source_size\""), std::string::npos) << p;
  ASSERT_EQ(r.notes.size(), 1u);
  EXPECT_NE(r.notes[0].find("12x12 kept at"), std::string::npos) << r.notes[0];
  EXPECT_NE(r.notes[0].find("never upscaled"), std::string::npos) << r.notes[0];

  o.mapping.action = ActionSource::kObservedState;  // --action observed, asked for
  Ingest(o);
  EXPECT_EQ(Fixture("check " + out + " " + in + " observed state"), 0);
  info = dataset::ReadInfo(out);
  EXPECT_NE(info.provenance_json.find("(data/action) were not used"), std::string::npos)
      << info.provenance_json;

  o.mapping.action = ActionSource::kDefault;
  o.image_size = 24;
  o.upscale = true;  // --image-size 24 given
  r = Ingest(o);
  info = dataset::ReadInfo(out);
  EXPECT_EQ(info.cameras[0].height, 24);
  EXPECT_TRUE(r.notes.empty());
  bool said = false;
  for (const Issue& i : r.issues) said |= i.message.find("upscaled from 12x12 to 24x24") == 0;
  EXPECT_TRUE(said) << "no issue says the cameras were upscaled";
}

TEST(Zarr, CameraMappingRateAndProvenance) {
  TempDir dir;
  std::string in = dir / "replay.zarr", out = dir / "out.h5";
  ASSERT_EQ(Fixture("write blosc_lz4_shuffle " + in), 0);
  IngestOptions o = Options(in, out, 8);  // resized 12 -> 8
  o.mapping.cameras = {{"front", "img"}};
  o.mapping.action = ActionSource::kCommandTopic;
  o.rate_hz = 5;
  Ingest(o);
  dataset::DatasetInfo info = dataset::ReadInfo(out);
  ASSERT_EQ(info.cameras.size(), 1u);
  EXPECT_EQ(info.cameras[0].name, "front");
  EXPECT_EQ(info.cameras[0].height, 8);
  EXPECT_EQ(info.fps, 5.0);
  EXPECT_EQ(info.action_kind, "replay_buffer:action");
  EXPECT_EQ(info.qpos_dim, 5);
  EXPECT_EQ(info.action_dim, 2);
  ASSERT_EQ(info.joint_names.size(), 5u);
  EXPECT_EQ(info.joint_names[0], "state[0]");
  EXPECT_NE(info.provenance_json.find("\"rate_hz\":5"), std::string::npos) << info.provenance_json;
  EXPECT_NE(info.provenance_json.find("\"format\":\"zarr\""), std::string::npos)
      << info.provenance_json;
  EXPECT_TRUE(dataset::Validate(out).empty());
  // --action-topic names another array for --action command; a missing one is named
  o.mapping.action_topic = "nope";
  try {
    Ingest(o);
    ADD_FAILURE() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("data/nope"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("keypoint"), std::string::npos)
        << "lists arrays: " << e.what();
  }
}

// Damaged stores: the error names the array (or file) and the problem, and no output is left.
TEST(Zarr, ClearErrors) {
  for (auto [how, name, want1, want2] : {
           std::tuple{"unknown_compressor", "r.zarr", "data/img", "imagecodecs_jpegxl"},
           std::tuple{"filter", "r.zarr", "data/state", "delta"},
           std::tuple{"order", "r.zarr", "data/state", "order \"K\""},
           std::tuple{"dtype", "r.zarr", "data/state", "<c8"},
           std::tuple{"v3", "r.zarr", "zarr v3", "zarr.json"},
           std::tuple{"truncated_chunk", "r.zarr", "data/state: chunk 0.0", "blosc"},
           std::tuple{"oversized_chunk", "r.zarr", "data/state: chunk 0.0",
                      "decompresses to 140 bytes, expected 120"},
           std::tuple{"rank", "r.zarr", "data/state/.zarray",
                      "chunks [7] and shape [20, 5] differ in rank"},
           std::tuple{"huge_shape", "r.zarr", "data/state: rows [0, 10000000)",
                      "more than its chunk files can hold"},
           std::tuple{"wrong_size_chunk", "r.zarr", "data/state: chunk 0.0",
                      "288 bytes, expected 280"},
           std::tuple{"ends_past_end", "r.zarr", "meta/episode_ends", "past the end of data/"},
           std::tuple{"ends_not_increasing", "r.zarr", "meta/episode_ends: entry 1 (5)",
                      "increase"},
           std::tuple{"truncated_zip", "r.zarr.zip", "r.zarr.zip", "zip"},
           std::tuple{"huge_chunk", "r.zarr", "data/state", "times what the shape [20, 5]"},
           std::tuple{"zip_bomb", "r.zarr.zip", "data/state/0.0", "refused before it is read"},
       }) {
    TempDir dir;
    std::string in = dir / name, out = dir / "out.h5";
    ASSERT_EQ(Fixture(std::string("break ") + how + " " + in), 0) << how;
    IngestOptions o = Options(in, out, kStoredSize);
    o.format = "zarr";
    o.mapping.action = ActionSource::kCommandTopic;
    o.strict = true;
    try {
      Ingest(o);
      ADD_FAILURE() << how << ": expected an error";
    } catch (const std::exception& e) {
      std::string m = e.what();
      EXPECT_NE(m.find(want1), std::string::npos) << how << ": " << m;
      EXPECT_NE(m.find(want2), std::string::npos) << how << ": " << m;
      EXPECT_NE(m.find(in), std::string::npos) << how << " names the store: " << m;
    }
    EXPECT_FALSE(fs::exists(out)) << how;
  }
}

}  // namespace
}  // namespace d3p::ingest
