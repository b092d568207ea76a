// d3p::export: from a trained run to something a robot runs.
//
//   - ExportBundle: a run folder (train/) -> a bundle folder (schemas/bundle_v1.md): the EMA
//     weights as safetensors, the architecture config, cameras and image size, h, l, K, the
//     normalisation stats and provenance; optionally the observation encoder and one denoiser
//     call as ONNX graphs.
//   - Policy: loads a bundle and runs the paper's inference (§III-D, Alg. 2; the authors' rules
//     in reference §6): both branches sampled in one batched pass, the test-time loss (10 draws
//     of (k, eps) per branch, one batched denoiser call), aggregation of the overlapping chunks
//     of recent queries (eta = 0.97, the authors' argmax rule), Savitzky-Golay smoothing and
//     de-normalisation. Also the single-branch systems, the 'rp. Aggr.' rule of Table III and
//     fewer sampling steps (diffusers' "leading" spacing).
//   - Replay: open-loop replay of a recorded episode (`d3p infer`), with a Fig. 6-like plot.
//   - BenchInfer: per-query latency broken down like the paper's Table IV, batched vs the
//     authors' sequential passes, in the same run (`d3p bench infer`).
//
// This header is the module's umbrella: it includes every public header of export/, one per
// concern, and a file may include just the one it needs:
//   export/bundle.h  BundleInfo, ReadBundleInfo, ExportBundle, the bundle format limits
//   export/policy.h  BranchChoice, Aggregation, PolicyOptions, Observation, ActResult, Policy
//   export/replay.h  Replay (`d3p infer`)
//   export/bench.h   BenchInfer (`d3p bench infer`)
//
// Input: run folders, bundles, Observation (plain arrays). Output: ActResult (plain arrays).
// Units: images uint8 RGB [H, W, 3]; qpos and actions in the dataset's raw units (rad, m,
// gripper 0..1); times in milliseconds.
// Depends on: model (the networks), train (its config), LibTorch, OpenCV, Eigen and
// onnx/protobuf, all PRIVATE: this header includes only the standard library and the torch-free
// model/config.h. Must not depend on ingest.
#pragma once

#include "export/bench.h"
#include "export/bundle.h"
#include "export/policy.h"
#include "export/replay.h"
#include "model/config.h"
