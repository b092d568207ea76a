// d3p::model: the D3P networks in LibTorch (paper §III, reference §3): view encoders, DKO
// (K, V), fusion, latent policy, ConditionalUnet1D; the diffusion schedule and its one reverse
// step (diffusers' DDPMScheduler.step); the training objective (§4) and its seeded draws;
// checkpoint and tensor-file I/O; parameter counting. train/ (the loop) and export/ (the
// runtime) both sit on it.
//
// This header is the module's umbrella (LibTorch): it includes every public header of model/,
// one per concern, and a file may include just the one it needs:
//   model/config.h      torch-free: ModelConfig, its enums, NoiseSchedule, RunState
//   model/networks.h    the networks, Policy, BuildPolicy, CountParameters
//   model/losses.h      TensorBatch, Draws / MakeDraws, Losses / ComputeLosses, the D3P-CM
//                       solver timesteps and scalings
//   model/schedule.h    SamplingTimesteps, DdpmStep, AlphasCumprod
//   model/checkpoint.h  NamedTensors, WriteTensorFile, Save / Verify / Load checkpoints
//   model/flops.h       FLOPs counted from the layer shapes, the machine's measured ceiling
//
// Input/output: ModelConfig (model/config.h) and torch tensors. Depends on LibTorch, the
// standard library and nlohmann_json (header-only) only: it builds on its own against any
// LibTorch (Debian's CPU 1.13, or the CUDA LibTorch bundled with PyTorch 2.x).
// Shapes: B batch, V views, S image side, Z = V * feature_dim, l chunk, Da action dims.
#pragma once

#include "model/checkpoint.h"
#include "model/config.h"
#include "model/flops.h"
#include "model/losses.h"
#include "model/networks.h"
#include "model/schedule.h"
