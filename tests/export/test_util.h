// Shared helpers of the export tests: one tiny trained run and its bundle, made once per build
// tree (atomically, so parallel test processes share it) and reused by every test.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include "dataset/dataset.h"
#include "export/export.h"
#include "train/train.h"

namespace d3p::export_::testing {

inline std::string TempDir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() /
           ("d3p_export_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

// The tiny preset at its smallest widths on 4 synthetic episodes (64 px), 3 steps.
inline train::TrainConfig TinyConfig(const std::string& data, const std::string& out) {
  train::TrainConfig c = train::LoadPreset("tiny");
  c.data = data;
  c.out = out;
  c.steps = 3;
  c.batch_size = 2;
  c.workers = 1;
  c.threads = 1;
  c.log_every = 1;
  c.checkpoint_every = c.val_every = 1000;
  c.warmup_steps = 1;
  return c;
}

// FIXTURE/data.h5, FIXTURE/run, FIXTURE/bundle under the build tree; returns FIXTURE.
inline std::string Fixture() {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(D3P_BINARY_DIR) / "tests" / "export_fixture";
  if (fs::exists(root / "bundle" / "bundle.json")) return root.string();
  const fs::path tmp = root.string() + ".partial." + std::to_string(::getpid());
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  dataset::SyntheticOptions so;
  so.episodes = 4;
  so.min_frames = 20;
  so.max_frames = 26;
  so.height = so.width = 64;
  dataset::WriterOptions wo;
  wo.threads = 1;
  const std::string data = (tmp / "data.h5").string();
  dataset::WriteSyntheticDataset(data, so, wo);
  train::Train(TinyConfig(data, (tmp / "run").string()), false);
  ExportOptions eo;
  eo.run = (tmp / "run").string();
  eo.out = (tmp / "bundle").string();
  ExportBundle(eo);
  std::error_code ec;
  fs::rename(tmp, root, ec);  // another process may have won: then use its fixture
  if (ec) fs::remove_all(tmp, ec);
  return root.string();
}

// The recorded observation at global frame `frame` of the fixture dataset.
inline Observation ObservationAt(const dataset::Reader& r, int64_t frame) {
  Observation o;
  for (size_t c = 0; c < r.info().cameras.size(); ++c) {
    CameraImage im;
    im.name = r.info().cameras[c].name;
    im.height = r.info().cameras[c].height;
    im.width = r.info().cameras[c].width;
    r.ReadImage(static_cast<int>(c), frame, &im.pixels);
    o.cameras.push_back(std::move(im));
  }
  const int dq = r.info().qpos_dim;
  o.qpos.assign(r.qpos().begin() + frame * dq, r.qpos().begin() + (frame + 1) * dq);
  return o;
}

}  // namespace d3p::export_::testing
