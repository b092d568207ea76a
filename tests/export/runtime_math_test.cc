#include "export/runtime_math.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "export/bundle.h"

namespace d3p::export_::internal {
namespace {

// A chunk whose row i, dim d holds tag*100 + i + d/10: every row says where it came from.
std::vector<float> Chunk(int tag, int l = 16, int da = 2) {
  std::vector<float> c;
  for (int i = 0; i < l; ++i)
    for (int d = 0; d < da; ++d) c.push_back(tag * 100 + i + d / 10.0f);
  return c;
}

TEST(Aggregator, FirstQueryTakesTheLowerLossChunkTiesToFused) {
  Aggregator agg({}, 2);
  Plan p = agg.Add({Chunk(1), Chunk(2)}, {0.5f, 0.2f});
  EXPECT_EQ(p.actions, Chunk(2));
  EXPECT_EQ(p.branch, std::vector<int>(16, 1));
  agg.Reset();
  p = agg.Add({Chunk(1), Chunk(2)}, {0.3f, 0.3f});
  EXPECT_EQ(p.branch[0], 1);
  agg.Reset();
  p = agg.Add({Chunk(1), Chunk(2)}, {0.1f, 0.3f});
  EXPECT_EQ(p.actions, Chunk(1));
}

TEST(Aggregator, PerStepArgmaxOfDecayOverLoss) {
  Aggregator agg({}, 2);
  agg.Add({Chunk(1), Chunk(2)}, {1.0f, 1.0f});
  // Second query, every loss equal: the newest rows win everywhere (higher temporal weight
  // 0.97^c against 0.97^(c+4)); between the two new chunks the tie goes to the first stored
  // (visual), as numpy's argmax in the authors' code.
  Plan p = agg.Add({Chunk(3), Chunk(4)}, {1.0f, 1.0f});
  for (int c = 0; c < 16; ++c) {
    EXPECT_EQ(p.age[c], 0);
    EXPECT_EQ(p.branch[c], 0);
  }
  Plan q = agg.Add({Chunk(5), Chunk(6)}, {10.0f, 10.0f});
  // Losses now: age-1 chunks 3,4 have 1.0; age-2 chunks 1,2 have 1.0; new ones 10.
  // Shares: 1/24 vs 10/24 -> old rows score ~10x higher, the age-1 rows (index c+4) beat
  // the age-2 rows (index c+8) where both exist; c >= 12 only the new rows exist.
  for (int c = 0; c < 12; ++c) {
    EXPECT_EQ(q.age[c], 1) << c;
    EXPECT_EQ(q.index[c], c + 4);
    EXPECT_FLOAT_EQ(q.actions[c * 2], 300 + c + 4);
  }
  for (int c = 12; c < 16; ++c) {
    EXPECT_EQ(q.age[c], 0);
    EXPECT_FLOAT_EQ(q.actions[c * 2 + 1], 500 + c + 0.1f);
  }
}

TEST(Aggregator, LowLossFusedRowsReplaceHighLossVisualOnes) {
  Aggregator agg({}, 2);
  agg.Add({Chunk(1), Chunk(2)}, {1.0f, 1.0f});
  Plan p = agg.Add({Chunk(3), Chunk(4)}, {5.0f, 0.5f});
  for (int c = 0; c < 16; ++c) {
    EXPECT_EQ(p.branch[c], 1);
    EXPECT_EQ(p.age[c], 0);  // 0.97^c/0.5 share beats 0.97^(c+4)/1 share
  }
}

TEST(Aggregator, ForgetsChunksThatNoLongerOverlap) {
  AggregatorOptions o;
  o.chunk = 4;
  o.horizon = 2;
  Aggregator agg(o, 1);
  std::vector<float> good{1, 1, 1, 1}, bad{9, 9, 9, 9};
  agg.Add({good, good}, {0.001f, 0.001f});
  agg.Add({bad, bad}, {100.0f, 100.0f});
  Plan p = agg.Add({bad, bad}, {100.0f, 100.0f});
  // The first chunk (age 2 now) would start at index 4 = chunk: gone; only high-loss rows.
  for (int c = 0; c < 4; ++c) EXPECT_EQ(p.actions[c], 9.0f);
}

TEST(Aggregator, RpAggrAndSingleBranchRules) {
  AggregatorOptions o;
  o.rule = AggregationRule::kLowestLoss;
  Aggregator a(o, 2);
  a.Add({Chunk(1), Chunk(2)}, {0.1f, 0.2f});
  EXPECT_EQ(a.Add({Chunk(3), Chunk(4)}, {0.3f, 0.2f}).actions, Chunk(4));
  o.rule = AggregationRule::kBranch0;
  Aggregator b(o, 2);
  EXPECT_EQ(b.Add({Chunk(1), Chunk(2)}, {9.0f, 0.1f}).actions, Chunk(1));
  EXPECT_THROW(b.Add({Chunk(1)}, {1.0f}), std::invalid_argument);
  EXPECT_THROW(b.Add({Chunk(1), Chunk(2)}, {NAN, 1.0f}), std::invalid_argument);
}

// Runs scipy.signal.savgol_filter on x and returns its output (the judge).
std::vector<float> Scipy(const std::vector<float>& x, int n, int dim, int window, int order) {
  const std::string in = "/tmp/d3p_savgol_in_" + std::to_string(getpid()) + ".txt";
  const std::string out = in + ".out";
  {
    std::ofstream f(in);
    f.precision(9);
    for (float v : x) f << v << "\n";
  }
  std::ostringstream cmd;
  cmd << "/usr/bin/python3 -c \"import numpy as np, scipy.signal as s; x = np.loadtxt('" << in
      << "').reshape(" << n << "," << dim << "); np.savetxt('" << out << "', s.savgol_filter(x, "
      << window << ", " << order << ", axis=0, mode='interp').ravel(), fmt='%.9g')\"";
  EXPECT_EQ(std::system(cmd.str().c_str()), 0);
  std::ifstream f(out);
  std::vector<float> y;
  for (double v; f >> v;) y.push_back(static_cast<float>(v));
  std::remove(in.c_str());
  std::remove(out.c_str());
  return y;
}

TEST(SavitzkyGolay, MatchesScipyForGeneralWindowsAndOrders) {
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0, 1);
  const int n = 17, dim = 3;
  std::vector<float> x;
  for (int i = 0; i < n * dim; ++i) x.push_back(std::sin(i * 0.3f) + 0.2f * noise(rng));
  for (auto [w, o] : {std::pair{3, 2}, {5, 2}, {5, 3}, {7, 1}, {9, 4}, {17, 3}, {3, 0}}) {
    std::vector<float> mine = SavitzkyGolay(x, n, dim, w, o);
    std::vector<float> want = Scipy(x, n, dim, w, o);
    ASSERT_EQ(mine.size(), want.size());
    for (size_t i = 0; i < mine.size(); ++i)
      ASSERT_NEAR(mine[i], want[i], 2e-5) << "window " << w << " order " << o << " at " << i;
  }
}

TEST(SavitzkyGolay, AuthorsDefaultIsTheIdentity) {
  // Window 3, order 2 fits three points exactly (d3p_reference.md 6.4).
  std::vector<float> plan = Chunk(7, 16, 8), prev(8, 0.5f);
  std::vector<float> y = SmoothPlan(plan, 16, 8, prev, 3, 2, {});
  for (size_t i = 0; i < y.size(); ++i) EXPECT_NEAR(y[i], plan[i], 1e-4);
  EXPECT_THROW(SavitzkyGolay(plan, 16, 8, 4, 2), std::invalid_argument);
  EXPECT_THROW(SavitzkyGolay(plan, 16, 8, 5, 5), std::invalid_argument);
  EXPECT_THROW(SavitzkyGolay(plan, 16, 8, 19, 2), std::invalid_argument);
}

TEST(Safetensors, RoundTripsAndRejectsDamage) {
  const std::string path = std::string(D3P_BINARY_DIR) + "/test_weights.safetensors";
  std::vector<float> w{1.5f, -2.0f, 3.25f, 0.0f, 7.0f, 8.0f};
  Tensor a{"layer.weight", "F32", {2, 3}, {}};
  a.data.resize(24);
  std::memcpy(a.data.data(), w.data(), 24);
  Tensor b{"a.bias", "I64", {1}, std::vector<uint8_t>(8, 0)};
  b.data[0] = 42;
  WriteSafetensors(path, {a, b}, {{"format", "pt"}, {"d3p", "1"}});
  std::map<std::string, std::string> meta;
  std::vector<Tensor> got = ReadSafetensors(path, &meta);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(meta["d3p"], "1");
  for (const Tensor& t : got)
    if (t.name == "layer.weight") {
      EXPECT_EQ(t.shape, (std::vector<int64_t>{2, 3}));
      EXPECT_EQ(t.data, a.data);
    } else {
      EXPECT_EQ(t.data[0], 42);
    }
  // Judge: numpy reads the file by the format's definition.
  std::string cmd = "/usr/bin/python3 -c \"import json, struct, numpy as np; b = open('" + path +
                    "', 'rb').read(); n = struct.unpack('<Q', b[:8])[0]; h = json.loads(b[8:8+n]); "
                    "e = h['layer.weight']; s, t = e['data_offsets']; "
                    "x = np.frombuffer(b[8+n+s:8+n+t], '<f4').reshape(e['shape']); "
                    "assert (x == np.array([[1.5, -2, 3.25], [0, 7, 8]], 'f4')).all(), x\"";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 5);
  try {
    ReadSafetensors(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("outside the data"), std::string::npos) << e.what();
  }
  Tensor bad{"x", "F32", {3}, std::vector<uint8_t>(8)};
  EXPECT_THROW(WriteSafetensors(path, {bad}, {}), std::invalid_argument);
  std::remove(path.c_str());
}

// Issue 30: the action layout from a dataset's facts, and where the first plan is smoothed
// from: the proprio only for joint positions of the proprio's joints; the grippers (by name, not
// "the last dim") are never smoothed into.
TEST(Actions, GripperDimsComeFromTheNames) {
  const std::vector<std::string> builtin = {"joint1", "joint2", "joint3", "joint4",
                                            "joint5", "joint6", "joint7", "gripper_open"};
  ActionLayout a = DescribeActions("joint_position", builtin, "", 8);
  EXPECT_EQ(a.kind, "joint_position");
  EXPECT_EQ(a.names, builtin);
  EXPECT_EQ(a.gripper_dims, std::vector<int>{7});
  std::vector<std::string> aloha;  // sim/aloha.cc's qpos (= action) names
  for (const char* arm : {"left_", "right_"})
    for (const char* j :
         {"waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate", "gripper"})
      aloha.push_back(std::string(arm) + j);
  EXPECT_EQ(DescribeActions("joint_position", aloha, "", 14).gripper_dims,
            (std::vector<int>{6, 13}));
  // Meta-World: qpos names are the hand's, action names in the writer's provenance.
  const std::string prov =
      R"({"options": {"action_names": ["delta_x", "delta_y", "delta_z", "grab_effort"]}})";
  a = DescribeActions("ee_delta", {"hand_x", "hand_y", "hand_z", "gripper_distance"}, prov, 4);
  EXPECT_EQ(a.kind, "ee_delta");
  EXPECT_EQ(a.names, (std::vector<std::string>{"delta_x", "delta_y", "delta_z", "grab_effort"}));
  EXPECT_EQ(a.gripper_dims, std::vector<int>{3});
  // No names: joint positions keep the schema's gripper-last; other kinds claim none.
  EXPECT_EQ(DescribeActions("", {}, "", 8).gripper_dims, std::vector<int>{7});
  EXPECT_EQ(DescribeActions("", {}, "", 8).kind, "joint_position");
  EXPECT_TRUE(DescribeActions("robomimic:OSC_POSE", {}, "not json", 7).gripper_dims.empty());
  EXPECT_TRUE(
      DescribeActions("ee_delta", {}, R"({"options": {"action_names": ["a"]}})", 4).names.empty());
}

TEST(Actions, FirstPlanStartsFromTheProprioOnlyForJointPositions) {
  BundleInfo b;
  b.qpos_dim = b.action_dim = 4;
  b.gripper_dims = {3};
  const std::vector<float> qpos = {0.1f, 0.6f, 0.2f, 0.9f};
  const std::vector<float> plan = {1, 2, 3, 4, 5, 6, 7, 8};  // 2 rows of 4
  b.action_kind = "joint_position";
  FirstPlanStart s = StartOfFirstPlan(b, qpos, plan);
  EXPECT_EQ(s.anchor, qpos);
  EXPECT_EQ(s.skip, std::vector<int>{3});
  b.action_kind = "ee_delta";  // Meta-World: qpos (hand xyz + finger gap) is 4-d as well
  s = StartOfFirstPlan(b, qpos, plan);
  EXPECT_EQ(s.anchor, (std::vector<float>{1, 2, 3, 4}));
  EXPECT_EQ(s.skip, std::vector<int>{3});
  b.action_kind = "joint_position";
  b.qpos_dim = 5;  // joint actions of another width than the proprio
  EXPECT_EQ(StartOfFirstPlan(b, {0, 0, 0, 0, 0}, plan).anchor, (std::vector<float>{1, 2, 3, 4}));
  BundleInfo aloha;
  aloha.qpos_dim = aloha.action_dim = 14;
  aloha.gripper_dims = {6, 13};
  const std::vector<float> q14(14, 0.5f), plan14(28, 1.0f);
  s = StartOfFirstPlan(aloha, q14, plan14);
  EXPECT_EQ(s.anchor, q14);
  EXPECT_EQ(s.skip, (std::vector<int>{6, 13}));
  // Smoothed from that start, both grippers keep the plan's values (a step stays a step).
  std::vector<float> p14(16 * 14, 0.f);
  for (int i = 8; i < 16; ++i) p14[i * 14 + 6] = p14[i * 14 + 13] = 1.f;
  const std::vector<float> y = SmoothPlan(p14, 16, 14, s.anchor, 5, 2, s.skip);
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(y[i * 14 + 6], p14[i * 14 + 6]) << i;
    EXPECT_EQ(y[i * 14 + 13], p14[i * 14 + 13]) << i;
  }
}

}  // namespace
}  // namespace d3p::export_::internal
