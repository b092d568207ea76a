// Names of the Policy option enums, as on the command line (no torch).
#include <string>

#include "base/base.h"
#include "export/policy.h"

namespace d3p::export_ {
namespace {

const base::EnumName<BranchChoice> kBranchChoices[] = {{BranchChoice::kAuto, "auto"},
                                                       {BranchChoice::kDual, "dual"},
                                                       {BranchChoice::kVisual, "visual"},
                                                       {BranchChoice::kFused, "fused"}};
const base::EnumName<Aggregation> kAggregations[] = {{Aggregation::kAuthors, "authors"},
                                                     {Aggregation::kLowestLoss, "lowest_loss"},
                                                     {Aggregation::kNewest, "newest"}};
const base::EnumName<Precision> kPrecisions[] = {{Precision::kFp32, "fp32"},
                                                 {Precision::kBf16, "bf16"}};

}  // namespace

const char* Name(BranchChoice v) { return base::NameOf(v, kBranchChoices); }
const char* Name(Aggregation v) { return base::NameOf(v, kAggregations); }
const char* Name(Precision v) { return base::NameOf(v, kPrecisions); }
BranchChoice ParseBranchChoice(const std::string& n) {
  return base::ParseName(n, "branches", kBranchChoices);
}
Aggregation ParseAggregation(const std::string& n) {
  return base::ParseName(n, "aggregation", kAggregations);
}

Precision ParsePrecision(const std::string& n) {
  return base::ParseName(n, "precision", kPrecisions);
}

}  // namespace d3p::export_
