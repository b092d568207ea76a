// Names of the ModelConfig enums, as written in YAML (no torch).
#include "model/config.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "base/base.h"

namespace d3p::model {
namespace {

const base::EnumName<Branches> kBranches[] = {
    {Branches::kDual, "dual"}, {Branches::kFused, "fused"}, {Branches::kVisual, "visual"}};
const base::EnumName<FusedCondition> kFused[] = {{FusedCondition::kAttention, "attention"},
                                                 {FusedCondition::kConcat, "concat"}};
const base::EnumName<VisualCondition> kVisual[] = {{VisualCondition::kLatent, "latent"},
                                                   {VisualCondition::kFeatures, "features"},
                                                   {VisualCondition::kLstm, "lstm"}};
const base::EnumName<SwitchMode> kSwitchMode[] = {{SwitchMode::kBernoulli, "bernoulli"},
                                                  {SwitchMode::kBoth, "both"}};
const base::EnumName<SwitchPer> kSwitchPer[] = {{SwitchPer::kSample, "sample"},
                                                {SwitchPer::kBatch, "batch"}};
const base::EnumName<Device> kDevice[] = {{Device::kCpu, "cpu"}, {Device::kCuda, "cuda"}};
const base::EnumName<Prediction> kPrediction[] = {{Prediction::kEpsilon, "epsilon"},
                                                  {Prediction::kSample, "sample"}};

}  // namespace

const char* Name(Branches v) { return base::NameOf(v, kBranches); }
const char* Name(FusedCondition v) { return base::NameOf(v, kFused); }
const char* Name(VisualCondition v) { return base::NameOf(v, kVisual); }
const char* Name(SwitchMode v) { return base::NameOf(v, kSwitchMode); }
const char* Name(SwitchPer v) { return base::NameOf(v, kSwitchPer); }
Branches ParseBranches(const std::string& n) { return base::ParseName(n, "branches", kBranches); }
FusedCondition ParseFusedCondition(const std::string& n) {
  return base::ParseName(n, "fused_condition", kFused);
}
VisualCondition ParseVisualCondition(const std::string& n) {
  return base::ParseName(n, "visual_condition", kVisual);
}
SwitchMode ParseSwitchMode(const std::string& n) {
  return base::ParseName(n, "switch_mode", kSwitchMode);
}
SwitchPer ParseSwitchPer(const std::string& n) {
  return base::ParseName(n, "switch_per", kSwitchPer);
}
const char* Name(Device v) { return base::NameOf(v, kDevice); }
Device ParseDevice(const std::string& n) { return base::ParseName(n, "device", kDevice); }
const char* Name(Prediction v) { return base::NameOf(v, kPrediction); }
Prediction ParsePrediction(const std::string& n) {
  return base::ParseName(n, "prediction", kPrediction);
}

bool UsesHistory(const ModelConfig& c) {
  return c.visual_condition == VisualCondition::kLstm && !c.lstm_authors && c.lstm_frames > 1 &&
         c.branches != Branches::kFused;
}

std::string CeilingSummary(const Ceiling& c) {
  auto g = [](double v) { return v > 0 ? base::FormatFixed(v, 1) : std::string("n/a"); };
  return "ceiling (same run, " + std::to_string(c.threads) + " threads): GEMM " +
         std::to_string(c.gemm_n) + "^3 fp32 " + g(c.gemm_fp32) + " GFLOP/s, bf16 " +
         g(c.gemm_bf16) + ", fp32 as a 1x1 conv " + g(c.gemm_conv_fp32) + "; conv " + c.conv_shape +
         " fp32 " + g(c.conv_fp32) + ", bf16 " + g(c.conv_bf16);
}

double Fp32Bound(const Ceiling& c) {
  return std::max({c.gemm_fp32, c.gemm_conv_fp32, c.conv_fp32});
}

}  // namespace d3p::model
