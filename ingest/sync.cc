// The synchronizer onto the control clock (contract in sync.h).
#include "ingest/sync.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace d3p::ingest::internal {
namespace {

struct Sorted {
  std::vector<int64_t> t;     // sorted stamps
  std::vector<int64_t> orig;  // original index of each
};

Sorted SortStream(const SyncStream& s) {
  Sorted out;
  std::vector<int64_t> order(s.stamps.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int64_t a, int64_t b) { return s.stamps[a] < s.stamps[b]; });
  out.orig = order;
  out.t.resize(order.size());
  for (size_t i = 0; i < order.size(); ++i) out.t[i] = s.stamps[order[i]];
  return out;
}

std::string Seconds(int64_t ns) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f s", ns * 1e-9);
  return b;
}

// What one stream serves on the control ticks.
struct Serving {
  std::vector<int64_t> idx;     // original message index per tick, -1 = none (sampled streams)
  std::vector<double> val;      // value per tick (interpolated streams)
  std::vector<double> skew;     // seconds between the tick and the nearest sample used
  std::vector<uint8_t> served;  // 1 where the tick is served within the tolerance
};

// Serves every tick from one stream; the cursor advances monotonically.
Serving ServeStream(const SyncStream& stream, const Sorted& st, const std::vector<int64_t>& ticks,
                    int64_t tolerance_ns) {
  const int64_t n = static_cast<int64_t>(ticks.size());
  Serving sv;
  sv.idx.assign(n, -1);
  sv.skew.assign(n, 0);
  sv.served.assign(n, 0);
  if (stream.interpolate) sv.val.assign(n, 0.0);
  size_t c = 0;  // last sample with t <= tick
  for (int64_t k = 0; k < n; ++k) {
    int64_t tk = ticks[k];
    while (c + 1 < st.t.size() && st.t[c + 1] <= tk) ++c;
    if (st.t[c] > tk) continue;
    if (!stream.interpolate) {
      if (tk - st.t[c] > tolerance_ns) continue;
      sv.idx[k] = st.orig[c];
      sv.skew[k] = (tk - st.t[c]) * 1e-9;
    } else {
      const std::vector<double>& v = stream.values;
      if (st.t[c] == tk) {
        sv.val[k] = v[st.orig[c]];
      } else {
        if (c + 1 >= st.t.size()) continue;
        int64_t a = st.t[c], b = st.t[c + 1];
        if (b - a > tolerance_ns) continue;
        double w = static_cast<double>(tk - a) / static_cast<double>(b - a);
        sv.val[k] = v[st.orig[c]] + w * (v[st.orig[c + 1]] - v[st.orig[c]]);
        sv.skew[k] = std::min(tk - a, b - tk) * 1e-9;
      }
    }
    sv.served[k] = 1;
  }
  return sv;
}

// Longest run of ticks every stream serves: {start, length}.
std::pair<int64_t, int64_t> LongestRun(const std::vector<uint8_t>& ok) {
  const int64_t n = static_cast<int64_t>(ok.size());
  int64_t best_start = 0, best_len = 0;
  for (int64_t k = 0; k < n;) {
    if (!ok[k]) {
      ++k;
      continue;
    }
    int64_t j = k;
    while (j < n && ok[j]) ++j;
    if (j - k > best_len) {
      best_len = j - k;
      best_start = k;
    }
    k = j;
  }
  return {best_start, best_len};
}

// Fills r->groups (one report per group, in first-seen order) and the dropped-tick issues.
void ReportGroups(const std::vector<SyncStream>& streams, const std::vector<Sorted>& sorted,
                  const std::vector<Serving>& serving, const std::vector<int64_t>& ticks,
                  int64_t best_start, int64_t best_len, int64_t tolerance_ns, SyncResult* r) {
  const int64_t n = static_cast<int64_t>(ticks.size());
  std::map<std::string, size_t> group_of;
  std::vector<double> skew_sum;
  std::vector<int64_t> skew_n;
  for (size_t s = 0; s < streams.size(); ++s) {
    auto it = group_of.find(streams[s].group);
    size_t g;
    if (it == group_of.end()) {
      g = r->groups.size();
      group_of[streams[s].group] = g;
      StreamReport rep;
      rep.stream = streams[s].group;
      rep.messages = streams[s].messages ? streams[s].messages
                                         : static_cast<int64_t>(streams[s].stamps.size());
      const Sorted& st = sorted[s];
      if (st.t.size() > 1 && st.t.back() > st.t.front())
        rep.rate_hz = (st.t.size() - 1) * 1e9 / static_cast<double>(st.t.back() - st.t.front());
      r->groups.push_back(rep);
      skew_sum.push_back(0);
      skew_n.push_back(0);
    } else {
      g = it->second;
    }
    StreamReport& rep = r->groups[g];
    const Serving& sv = serving[s];
    int64_t dropped = 0;
    for (int64_t k = 0; k < n; ++k) dropped += !sv.served[k];
    rep.dropped_ticks = std::max(rep.dropped_ticks, dropped);
    for (int64_t k = best_start; k < best_start + best_len; ++k) {
      skew_sum[g] += sv.skew[k];
      ++skew_n[g];
      rep.max_skew_s = std::max(rep.max_skew_s, sv.skew[k]);
    }
    if (dropped > 0) {
      int64_t first = -1;
      for (int64_t k = 0; k < n && first < 0; ++k)
        if (!sv.served[k]) first = k;
      r->issues.push_back(streams[s].group + ": " + std::to_string(dropped) + " of " +
                          std::to_string(n) + " ticks not served within " + Seconds(tolerance_ns) +
                          " (first at " + std::to_string(ticks[first]) + " ns)");
    }
  }
  for (size_t g = 0; g < r->groups.size(); ++g)
    r->groups[g].mean_skew_s = skew_n[g] ? skew_sum[g] / skew_n[g] : 0;
}

}  // namespace

SyncResult Synchronize(const std::vector<SyncStream>& streams, double rate_hz,
                       int64_t tolerance_ns) {
  if (streams.empty()) throw std::runtime_error("nothing to synchronize (no streams mapped)");
  if (!(rate_hz > 0)) throw std::invalid_argument("rate must be > 0");
  std::vector<Sorted> sorted;
  int64_t t0 = INT64_MIN, t1 = INT64_MAX;
  for (const SyncStream& s : streams) {
    if (s.stamps.empty()) throw std::runtime_error(s.group + ": no messages");
    if (s.interpolate && s.values.size() != s.stamps.size())
      throw std::logic_error("Synchronize: values and stamps differ in size");
    sorted.push_back(SortStream(s));
    t0 = std::max(t0, sorted.back().t.front());
    t1 = std::min(t1, sorted.back().t.back());
  }
  if (t1 < t0)
    throw std::runtime_error("the streams do not overlap in time (latest start " +
                             std::to_string(t0) + " ns is after the earliest end " +
                             std::to_string(t1) + " ns)");
  const double period = 1e9 / rate_hz;
  const int64_t n = static_cast<int64_t>(std::floor((t1 - t0) / period)) + 1;
  const size_t ns = streams.size();
  std::vector<int64_t> ticks(n);
  for (int64_t k = 0; k < n; ++k) ticks[k] = t0 + std::llround(k * period);

  std::vector<Serving> serving;
  std::vector<uint8_t> ok(n, 1);
  for (size_t s = 0; s < ns; ++s) {
    serving.push_back(ServeStream(streams[s], sorted[s], ticks, tolerance_ns));
    for (int64_t k = 0; k < n; ++k) ok[k] &= serving[s].served[k];
  }
  const auto [best_start, best_len] = LongestRun(ok);

  SyncResult r;
  r.ticks_in_range = n;
  r.ticks.assign(ticks.begin() + best_start, ticks.begin() + best_start + best_len);
  r.index.resize(ns);
  r.value.resize(ns);
  for (size_t s = 0; s < ns; ++s) {
    const Serving& sv = serving[s];
    if (streams[s].interpolate)
      r.value[s].assign(sv.val.begin() + best_start, sv.val.begin() + best_start + best_len);
    else
      r.index[s].assign(sv.idx.begin() + best_start, sv.idx.begin() + best_start + best_len);
  }

  ReportGroups(streams, sorted, serving, ticks, best_start, best_len, tolerance_ns, &r);
  if (best_len == 0)
    throw std::runtime_error("no tick of the " + std::to_string(n) +
                             " between the streams' common start and end is served by every "
                             "stream within the tolerance" +
                             (r.issues.empty() ? "" : ": " + r.issues.front()));
  if (best_len < n)
    r.issues.push_back(
        "episode keeps the longest run of served ticks: " + std::to_string(best_len) + " of " +
        std::to_string(n) + " (from " + std::to_string(r.ticks.front()) + " ns); " +
        std::to_string(n - best_len) + " ticks dropped");
  return r;
}

}  // namespace d3p::ingest::internal
