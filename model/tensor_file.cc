// The d3p tensor file (peers, export) and the named tensors of a module.
#include <nlohmann/json.hpp>

#include "base/base.h"
#include "model/checkpoint.h"

namespace d3p::model {

std::vector<std::pair<std::string, torch::Tensor>> NamedTensors(torch::nn::Module& m) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : m.named_parameters()) out.emplace_back(p.key(), p.value());
  for (const auto& b : m.named_buffers()) out.emplace_back(b.key(), b.value());
  return out;
}

void WriteTensorFile(const std::vector<std::pair<std::string, torch::Tensor>>& tensors,
                     const std::string& path) {
  nlohmann::json header = nlohmann::json::array();
  int64_t offset = 0;
  std::vector<torch::Tensor> data;
  for (const auto& [name, t] : tensors) {
    auto f = t.detach().to(torch::kCPU, torch::kFloat).contiguous();
    header.push_back({{"name", name}, {"shape", f.sizes().vec()}, {"offset", offset}});
    offset += f.numel() * 4;
    data.push_back(f);
  }
  const std::string h = header.dump();
  const uint64_t n = h.size();
  std::string bytes = "D3PT";
  bytes.append(reinterpret_cast<const char*>(&n), 8);
  bytes += h;
  for (const auto& f : data)
    bytes.append(reinterpret_cast<const char*>(f.data_ptr<float>()), size_t(f.numel()) * 4);
  base::WriteFileAtomic(path, bytes);
}

}  // namespace d3p::model
