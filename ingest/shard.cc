// Merging the shards of `d3p ingest --shard I/N` back into the unsharded conversion (the rule is
// in ingest/shard.h): checks that the set is complete and from one conversion, rebuilds the
// unsharded provenance and source splits, and concatenates through dataset::Merge, which writes
// through the same writer core as the unsharded run.
#include "ingest/shard.h"

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "base/base.h"
#include "dataset/validate.h"
#include "ingest/ingest.h"
#include "ingest/run_lock.h"
#include "ingest/source.h"

namespace d3p::ingest {
namespace internal {

std::pair<size_t, size_t> ShardRange(size_t listed, int index, int count) {
  if (count <= 1) return {0, listed};
  return {listed * static_cast<size_t>(index) / static_cast<size_t>(count),
          listed * static_cast<size_t>(index + 1) / static_cast<size_t>(count)};
}

int InputOwner(size_t first, size_t episodes, size_t id, size_t listed, int count) {
  if (count <= 1) return 0;
  if (episodes == 0) return static_cast<int>(id % static_cast<size_t>(count));
  for (int s = 0; s < count; ++s) {
    auto [a, b] = ShardRange(listed, s, count);
    if (first >= a && first < b) return s;
  }
  return 0;
}

}  // namespace internal

namespace {

using nlohmann::json;

struct Shard {
  std::string path;
  json prov;   // the file's provenance
  json shard;  // prov["shard"]
  dataset::DatasetInfo info;
};

// The provenance of `path` if it is an ingest shard, else null.
json ShardProvenance(const dataset::DatasetInfo& info) {
  json prov = json::parse(info.provenance_json, nullptr, /*allow_exceptions=*/false);
  if (!prov.is_object() || prov.value("tool", "") != "d3p ingest" || !prov.contains("shard") ||
      !prov["shard"].is_object() || prov["shard"].value("count", 0) < 2)
    return json();
  return prov;
}

std::string Name(const Shard& s) {
  return s.path + " (shard " + std::to_string(s.shard["index"].get<int>()) + "/" +
         std::to_string(s.shard["count"].get<int>()) + ")";
}

// Options without the shard field: what must agree across the set.
json CommonOptions(const json& prov) {
  json o = prov.at("options");
  o.erase("shard");
  return o;
}

}  // namespace

bool IsShard(const std::string& path) {
  return !ShardProvenance(dataset::ReadInfo(path)).is_null();
}

namespace {

// A complete shard set, checked, in shard order, with the unsharded conversion's provenance
// and splits. `sharded_update`: shards of a --since conversion, whose empty blocks wrote no file
// (missing indices are accepted when their block is empty).
struct ShardSet {
  std::vector<std::string> ordered;
  json prov;
  std::vector<std::pair<std::string, std::vector<int64_t>>> splits;
};

std::vector<Shard> ReadShards(const std::vector<std::string>& paths) {
  std::vector<Shard> shards;
  for (const std::string& p : paths) {
    Shard s;
    s.path = p;
    s.info = dataset::ReadInfo(p);
    s.prov = ShardProvenance(s.info);
    if (s.prov.is_null())
      throw std::invalid_argument(p + ": not a shard written by `d3p ingest --shard I/N`, but " +
                                  "other inputs are; give only the N shards of one conversion, " +
                                  "or concatenate everything with `d3p merge --concat`");
    s.shard = s.prov["shard"];
    shards.push_back(std::move(s));
  }
  return shards;
}

// The shards by index, checked to be one N, each index once, none missing (but the empty
// blocks of a sharded update).
std::map<int, const Shard*> IndexShards(const std::vector<Shard>& shards, bool sharded_update) {
  const int count = shards.front().shard.at("count").get<int>();
  std::map<int, const Shard*> by_index;
  for (const Shard& s : shards) {
    if (s.shard.at("count").get<int>() != count)
      throw std::invalid_argument(Name(s) + " and " + Name(shards.front()) +
                                  " are not shards of one conversion (different N)");
    int index = s.shard.at("index").get<int>();
    auto [it, fresh] = by_index.emplace(index, &s);
    if (!fresh)
      throw std::invalid_argument("shard " + std::to_string(index) + "/" + std::to_string(count) +
                                  " given twice: " + it->second->path + " and " + s.path);
  }
  std::string missing;
  const size_t listed_all = shards.front().shard.at("listed").get<size_t>();
  for (int i = 0; i < count; ++i) {
    if (by_index.count(i)) continue;
    auto [a, b] = internal::ShardRange(listed_all, i, count);
    if (sharded_update && a == b) continue;  // an empty block: no file was written
    missing += (missing.empty() ? "" : ", ") + std::to_string(i);
  }
  if (!missing.empty())
    throw std::invalid_argument("incomplete shard set: " + std::to_string(shards.size()) + " of " +
                                std::to_string(count) + " shards given, missing " + missing +
                                " (of 0.." + std::to_string(count - 1) + ")");
  return by_index;
}

// What every shard must share with the first one (s0, the lowest index).
struct Reference {
  const Shard* s0;
  size_t listed;
  json opened;
  size_t common;  // unreadable inputs every shard lists (those before the blocks)
  json skipped0;
};

Reference ReadReference(const Shard& s0) {
  Reference r{&s0, s0.shard.at("listed").get<size_t>(), s0.shard.at("opened"),
              s0.shard.at("common_skipped").get<size_t>(), s0.prov.at("skipped")};
  if (r.skipped0.size() < r.common)
    throw std::invalid_argument(Name(s0) + ": damaged shard record");
  return r;
}

// Checks that shard `index` of `count` comes from the conversion of ref.s0 and holds its block.
void CheckSameConversion(const Shard& s, const Reference& ref, int index, int count) {
  const Shard& s0 = *ref.s0;
  const size_t listed = ref.listed, common = ref.common;
  const json &opened = ref.opened, &skipped0 = ref.skipped0;
  auto differs = [&](const std::string& what) {
    return std::invalid_argument(Name(s) + " and " + Name(s0) +
                                 " come from different conversions: " + what + " differ");
  };
  if (s.prov.at("version") != s0.prov.at("version")) throw differs("d3p versions");
  if (s.prov.value("since", json()) != s0.prov.value("since", json()))
    throw differs("--since bases");
  if (CommonOptions(s.prov) != CommonOptions(s0.prov)) throw differs("ingest options");
  if (s.shard.at("opened") != opened || s.shard.at("listed").get<size_t>() != listed)
    throw differs("input lists");
  const json& sk = s.prov.at("skipped");
  if (s.shard.at("common_skipped").get<size_t>() != common || sk.size() < common ||
      !std::equal(sk.begin(), sk.begin() + static_cast<long>(common), skipped0.begin()))
    throw differs("unreadable inputs");
  auto [first, end] = internal::ShardRange(listed, index, count);
  if (s.shard.at("first").get<size_t>() != first || s.shard.at("end").get<size_t>() != end)
    throw std::invalid_argument(Name(s) + ": damaged shard record (block " +
                                s.shard.at("first").dump() + ".." + s.shard.at("end").dump() +
                                ", expected " + std::to_string(first) + ".." + std::to_string(end) +
                                ")");
}

// The unsharded conversion's records, gathered shard by shard in index order.
struct Gathered {
  std::vector<json> inputs;  // fingerprint per opened input id
  json episodes = json::array();
  json skipped;
  std::vector<std::pair<std::string, std::vector<int64_t>>> splits;
  std::vector<std::string> ordered;
  int64_t offset = 0;  // episodes before this shard
};

// Appends one shard's inputs, episodes, unreadable inputs (past the `common` ones every shard
// lists) and splits (episode ids shifted by the episodes before it).
void Gather(const Shard& s, size_t common, Gathered* g) {
  const json& sk = s.prov.at("skipped");
  const json& ids = s.shard.at("input_ids");
  const json& fps = s.prov.at("inputs");
  if (ids.size() != fps.size()) throw std::invalid_argument(Name(s) + ": damaged shard record");
  for (size_t k = 0; k < ids.size(); ++k) {
    size_t id = ids[k].get<size_t>();
    if (id >= g->inputs.size() || !g->inputs[id].is_null())
      throw std::invalid_argument(Name(s) + ": damaged shard record (input id " +
                                  std::to_string(id) + ")");
    g->inputs[id] = fps[k];
  }
  const json& eps = s.prov.at("episodes");
  if (eps.size() != s.info.episodes.size())
    throw std::invalid_argument(Name(s) + ": provenance lists " + std::to_string(eps.size()) +
                                " episodes, the file holds " +
                                std::to_string(s.info.episodes.size()));
  for (const json& e : eps) g->episodes.push_back(e);
  for (auto it = sk.begin() + static_cast<long>(common); it != sk.end(); ++it)
    g->skipped.push_back(*it);
  for (const json& name : s.shard.at("split_order")) {
    const std::string n = name.get<std::string>();
    auto src = std::find_if(s.info.splits.begin(), s.info.splits.end(),
                            [&](const auto& x) { return x.first == n; });
    if (src == s.info.splits.end())
      throw std::invalid_argument(Name(s) + ": split '" + n + "' missing from /splits");
    auto dst = std::find_if(g->splits.begin(), g->splits.end(),
                            [&](const auto& x) { return x.first == n; });
    if (dst == g->splits.end()) dst = g->splits.insert(g->splits.end(), {n, {}});
    for (int64_t id : src->second) dst->second.push_back(id + g->offset);
  }
  g->offset += static_cast<int64_t>(s.info.episodes.size());
  g->ordered.push_back(s.path);
}

ShardSet BuildSet(const std::vector<std::string>& paths, bool sharded_update) {
  if (paths.empty()) throw std::invalid_argument("merge: no shards given");
  std::vector<Shard> shards = ReadShards(paths);
  try {
    const int count = shards.front().shard.at("count").get<int>();
    const std::map<int, const Shard*> by_index = IndexShards(shards, sharded_update);

    const Reference ref = ReadReference(*by_index.begin()->second);
    Gathered g;
    g.inputs.resize(ref.opened.size());
    g.skipped = json(ref.skipped0.begin(), ref.skipped0.begin() + static_cast<long>(ref.common));
    for (const auto& [index, sp] : by_index) {
      CheckSameConversion(*sp, ref, index, count);
      Gather(*sp, ref.common, &g);
    }

    // Every opened input is fingerprinted by the one shard that owns it.
    json kept = json::array();
    for (size_t id = 0; id < g.inputs.size(); ++id) {
      if (!g.inputs[id].is_null()) {
        kept.push_back(g.inputs[id]);
        continue;
      }
      throw std::invalid_argument(
          "no shard fingerprinted input " + ref.opened[id].dump() +
          (sharded_update ? " (is a shard missing?)" : " (damaged shard records)"));
    }
    ShardSet set;
    set.prov = ref.s0->prov;
    set.prov.erase("shard");
    set.prov["options"]["shard"] = {0, 1};
    set.prov["inputs"] = kept;
    set.prov["episodes"] = g.episodes;
    set.prov["skipped"] = g.skipped;
    set.ordered = g.ordered;
    set.splits = g.splits;
    return set;
  } catch (const json::exception& e) {
    throw std::invalid_argument("merge: damaged shard record among the inputs: " +
                                std::string(e.what()));
  }
}

}  // namespace

void MergeShards(const std::vector<std::string>& paths, const std::string& output,
                 const dataset::MergeOptions& options) {
  ShardSet set = BuildSet(paths, /*sharded_update=*/false);
  dataset::MergeOptions mo = options;
  mo.provenance_json = set.prov.dump();
  mo.splits = set.splits;
  dataset::Merge(set.ordered, output, mo);
}

void MergeInto(const std::vector<std::string>& paths, const std::string& base,
               const dataset::MergeOptions& options) {
  if (paths.empty()) throw std::invalid_argument("merge --into: nothing to append");
  // The run lock first, then every check of base: a second merge (or an --update) of base
  // racing this one would pass the provenance check before this one commits, and append the
  // same conversion twice.
  internal::RunLock run_lock(base);
  // The new conversion: one --since file, or a --since shard set.
  json prov;
  std::vector<std::string> ordered;
  bool shards = false;
  for (const std::string& p : paths) shards = shards || IsShard(p);
  if (shards) {
    ShardSet set = BuildSet(paths, /*sharded_update=*/true);
    prov = set.prov;
    ordered = set.ordered;
  } else {
    if (paths.size() != 1)
      throw std::invalid_argument(
          "merge --into: give one file written by d3p ingest --since, "
          "or the shards of one such conversion");
    dataset::DatasetInfo info = dataset::ReadInfo(paths[0]);
    prov = json::parse(info.provenance_json, nullptr, false);
    ordered = paths;
  }
  if (!prov.is_object() || !prov.contains("since") || !prov["since"].is_object())
    throw std::invalid_argument(paths[0] + ": not written by d3p ingest --since " + base +
                                "; merge --into appends a conversion of the inputs new to " + base +
                                " (for other files: d3p merge " + base + " ... -o NEW)");
  const dataset::DatasetInfo info = dataset::ReadInfo(base);
  const std::string sha =
      internal::Sha256Hex(info.provenance_json.data(), info.provenance_json.size());
  if (prov["since"].value("provenance_sha256", "") != sha)
    throw std::invalid_argument(
        base + ": has changed since " + paths[0] + " was converted --since it (it then held " +
        prov["since"].value("episodes", json(0)).dump() + " episodes of its provenance, now " +
        std::to_string(info.episodes.size()) + "); convert the new inputs again with --since " +
        base);
  json result = json::parse(info.provenance_json);
  for (const char* key : {"inputs", "episodes", "skipped"}) {
    if (!result.contains(key)) result[key] = json::array();
    for (const json& x : prov.value(key, json::array())) result[key].push_back(x);
  }
  result["version"] = base::Version();
  dataset::MergeOptions mo = options;
  mo.provenance_json = result.dump();
  mo.splits = {};
  dataset::MergeInto(base, ordered, mo);
}

}  // namespace d3p::ingest
