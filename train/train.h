// d3p::train: the D3P policy (paper §III, Alg. 1) and the Diffusion Policy baselines, trained
// with LibTorch on windows of a d3p dataset.
//
// Input: a TrainConfig (a preset YAML from configs/ plus overrides) and a dataset file read with
// dataset::Reader. Output: a run folder OUT/ with checkpoint.pt (model, EMA, optimizer, sampler
// and RNG state, config, dataset fingerprint), config.yaml, log.jsonl and curves.png.
// Depends on: model (the networks and losses), dataset, augment, base, LibTorch and yaml-cpp;
// this header includes only the standard library and d3p public headers without torch, so
// tools/ users compile without torch.
//
// This header is the module's umbrella: it includes every public header of train/, one per
// concern, and a file may include just the one it needs:
//   train/config.h  TrainConfig, NormGuard, presets, ApplyYaml / LoadPreset / ValidateConfig,
//                   ConfigToYaml, ReadRunConfig, CountParameters
//   train/loop.h    TrainCallbacks, TrainResult, Train (one process or one rank)
//   train/launch.h  Launch, DetectLaunch, ExpandHostList, ParallelOptions
//   train/log.h     LogRow, ReadLog, PlotCurves
//   train/bench.h   Bench, BenchJson, BenchRank (`d3p bench train`)
//   train/batches.h HostBatch, BatchShape, MakeNormalizer, BatchStream (the loader's batches)
// (train/testing.h, the hooks of the module's tests and peers, is not public.)
#pragma once

#include "augment/augment.h"
#include "model/config.h"
#include "train/batches.h"
#include "train/bench.h"
#include "train/config.h"
#include "train/launch.h"
#include "train/log.h"
#include "train/loop.h"
