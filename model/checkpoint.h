// d3p::model, checkpoint and tensor-file I/O: a module's named tensors, the d3p tensor file,
// and run checkpoints (checkpoint.pt: model, EMA, optimizer and RunState; save, verify, read
// the state, load).
//
// Input/output: Policy modules, RunState (model/config.h), files on disk.
// Depends on: LibTorch and the standard library; part of model/model.h.
#pragma once

#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

#include "model/config.h"
#include "model/networks.h"

namespace d3p::model {

// Every named parameter and buffer, in registration order.
std::vector<std::pair<std::string, torch::Tensor>> NamedTensors(torch::nn::Module& m);
// Writes tensors as the d3p tensor file: "D3PT" magic, u64 header length, JSON header
// [{name, shape, offset}], then raw little-endian float32 data.
void WriteTensorFile(const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                     const std::string& path);

// ---- run checkpoints (checkpoint.cc) ----
//
// checkpoint.pt is one torch archive: sub-archives "model", "ema" and "optim" (AdamW state),
// and the string IValue "state", the JSON of RunState (model/config.h).

// Writes PATH.partial, fsyncs, renames over PATH.
void SaveCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer& optim, const RunState& state);
// checkpoint.pt is a zip archive (members stored, as LibTorch and PyTorch write them). Checks
// the end records and every member against the central directory: the local header, the bounds
// and the CRC-32 of its data. Throws std::runtime_error, one line naming the path (and the
// member). ReadCheckpointState and LoadCheckpoint call it before LibTorch reads the file.
void VerifyCheckpoint(const std::string& path);
// Reads the state JSON only. Throws std::runtime_error naming the path.
RunState ReadCheckpointState(const std::string& path);
// Loads weights (and the optimizer state when `optim` is not null) into built modules. Throws
// std::runtime_error, one line naming the path.
void LoadCheckpoint(const std::string& path, Policy& model, Policy& ema,
                    torch::optim::Optimizer* optim);

}  // namespace d3p::model
