// Internal: how `d3p ingest --shard I/N` splits a conversion, so that ingest.cc (which writes
// one shard) and shard.cc (which merges a complete set back) agree on the rule.
//
// The rule: every shard opens and lists every input, so all shards see the same E episodes in
// input order. Shard I converts the contiguous block [I*E/N, (I+1)*E/N) (integer division), so
// concatenating shards 0..N-1 gives the unsharded episode order. Input j is fingerprinted
// (sha256) by the shard that holds its first episode (by j mod N if it lists none), so each
// file is hashed once across the array, by the task that reads it anyway. A shard's provenance
// is the unsharded one restricted to its block, plus a "shard" object:
//   index, count, listed (E), first, end (its block), opened (paths of every input that opened),
//   input_ids (which of them its "inputs" fingerprint), common_skipped (how many leading
//   "skipped" entries are inputs that failed to open: the same in every shard), split_order.
#pragma once

#include <cstddef>
#include <utility>

namespace d3p::ingest::internal {

// [first, end) of the `listed` episodes that shard `index` of `count` converts.
std::pair<size_t, size_t> ShardRange(size_t listed, int index, int count);

// The shard that fingerprints input `id`, whose episodes are [first, first + episodes).
int InputOwner(size_t first, size_t episodes, size_t id, size_t listed, int count);

}  // namespace d3p::ingest::internal
