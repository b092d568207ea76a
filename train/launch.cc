// Launcher detection for data-parallel runs: torchrun, mpirun and Slurm environment variables,
// and Slurm host-list expansion. No torch here.
#include "train/launch.h"

#include <cctype>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

namespace d3p::train {
namespace {

using Get = std::function<const char*(const char*)>;

bool Has(const Get& get, const char* name) {
  const char* v = get(name);
  return v != nullptr && *v != '\0';
}

std::string Str(const Get& get, const char* name) {
  const char* v = get(name);
  return v ? std::string(v) : std::string();
}

long long Int(const Get& get, const char* name, long long lo, long long hi) {
  const std::string v = Str(get, name);
  size_t used = 0;
  long long x = 0;
  try {
    x = std::stoll(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (v.empty() || used != v.size() || x < lo || x > hi)
    throw std::invalid_argument("environment variable " + std::string(name) + "='" + v +
                                "': expected an integer in [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "]");
  return x;
}

void CheckRank(Launch& l, const char* rank_var, const char* size_var) {
  if (l.rank >= l.world_size)
    throw std::invalid_argument("environment variable " + std::string(rank_var) + "=" +
                                std::to_string(l.rank) + " is not below " + size_var + "=" +
                                std::to_string(l.world_size));
}

}  // namespace

std::vector<std::string> ExpandHostList(const std::string& list) {
  std::vector<std::string> out;
  auto bad = [&](const std::string& why) {
    return std::invalid_argument("Slurm host list '" + list + "': " + why);
  };
  size_t i = 0;
  while (i < list.size()) {
    // One item: PREFIX[RANGES]SUFFIX? (Slurm allows one bracket group per item here.)
    std::string prefix;
    while (i < list.size() && list[i] != ',' && list[i] != '[') prefix += list[i++];
    if (i < list.size() && list[i] == '[') {
      const size_t close = list.find(']', i);
      if (close == std::string::npos) throw bad("unclosed '['");
      const std::string ranges = list.substr(i + 1, close - i - 1);
      i = close + 1;
      std::string suffix;
      while (i < list.size() && list[i] != ',') {
        if (list[i] == '[') throw bad("more than one bracket group in one host name");
        suffix += list[i++];
      }
      if (ranges.empty()) throw bad("empty '[]'");
      size_t r = 0;
      while (r <= ranges.size()) {
        size_t comma = ranges.find(',', r);
        if (comma == std::string::npos) comma = ranges.size();
        const std::string item = ranges.substr(r, comma - r);
        const size_t dash = item.find('-');
        const std::string a = item.substr(0, dash);
        const std::string b = dash == std::string::npos ? a : item.substr(dash + 1);
        auto digits = [](const std::string& s) {
          if (s.empty() || s.size() > 9) return false;
          for (char ch : s)
            if (!std::isdigit(static_cast<unsigned char>(ch))) return false;
          return true;
        };
        if (!digits(a) || !digits(b)) throw bad("range '" + item + "' is not N or N-M");
        const long lo = std::stol(a), hi = std::stol(b);
        if (hi < lo) throw bad("range '" + item + "' runs backwards");
        if (hi - lo > 100000) throw bad("range '" + item + "' is too long");
        const size_t width = a.size();  // zero padding of the first number ("07-10")
        for (long n = lo; n <= hi; ++n) {
          std::string num = std::to_string(n);
          if (num.size() < width) num = std::string(width - num.size(), '0') + num;
          out.push_back(prefix + num + suffix);
        }
        r = comma + 1;
      }
    } else if (!prefix.empty()) {
      out.push_back(prefix);
    }
    if (i < list.size() && list[i] == ',') ++i;
  }
  if (out.empty()) throw bad("no hosts");
  return out;
}

Launch DetectLaunch(const Get& get) {
  Launch l;
  if (Has(get, "RANK") || Has(get, "WORLD_SIZE")) {
    l.launcher = "torchrun";
    if (!Has(get, "RANK") || !Has(get, "WORLD_SIZE"))
      throw std::invalid_argument(std::string("environment variable ") +
                                  (Has(get, "RANK") ? "WORLD_SIZE" : "RANK") + " is unset but " +
                                  (Has(get, "RANK") ? "RANK" : "WORLD_SIZE") +
                                  " is set (torchrun-style launch needs both)");
    l.world_size = int(Int(get, "WORLD_SIZE", 1, 1 << 20));
    l.rank = int(Int(get, "RANK", 0, 1 << 20));
    CheckRank(l, "RANK", "WORLD_SIZE");
    l.local_rank = Has(get, "LOCAL_RANK") ? int(Int(get, "LOCAL_RANK", 0, 1 << 20)) : 0;
    if (l.world_size > 1) {
      for (const char* v : {"MASTER_ADDR", "MASTER_PORT"})
        if (!Has(get, v))
          throw std::invalid_argument("environment variable " + std::string(v) +
                                      " is unset (a torchrun-style launch with WORLD_SIZE=" +
                                      std::to_string(l.world_size) + " needs it)");
      l.master_addr = Str(get, "MASTER_ADDR");
      l.master_port = int(Int(get, "MASTER_PORT", 1, 65535));
    }
    return l;
  }
  const bool ompi = Has(get, "OMPI_COMM_WORLD_RANK") || Has(get, "OMPI_COMM_WORLD_SIZE");
  // srun --mpi=pmi2 also sets PMI_*; the Slurm branch below gives the same ranks and its
  // master (the first node) is right across nodes, so it wins when SLURM_PROCID is set.
  const bool pmi = (Has(get, "PMI_RANK") || Has(get, "PMI_SIZE")) && !Has(get, "SLURM_PROCID");
  if (ompi || pmi) {
    l.launcher = "mpirun";
    const char* rv = ompi ? "OMPI_COMM_WORLD_RANK" : "PMI_RANK";
    const char* sv = ompi ? "OMPI_COMM_WORLD_SIZE" : "PMI_SIZE";
    l.world_size = int(Int(get, sv, 1, 1 << 20));
    l.rank = int(Int(get, rv, 0, 1 << 20));
    CheckRank(l, rv, sv);
    if (ompi && Has(get, "OMPI_COMM_WORLD_LOCAL_RANK"))
      l.local_rank = int(Int(get, "OMPI_COMM_WORLD_LOCAL_RANK", 0, 1 << 20));
    if (l.world_size > 1) {
      const bool all_local = !ompi || !Has(get, "OMPI_COMM_WORLD_LOCAL_SIZE") ||
                             Int(get, "OMPI_COMM_WORLD_LOCAL_SIZE", 1, 1 << 20) == l.world_size;
      if (!Has(get, "MASTER_ADDR") && !all_local)
        throw std::invalid_argument(
            "environment variable MASTER_ADDR is unset: mpirun placed ranks on several nodes "
            "(OMPI_COMM_WORLD_LOCAL_SIZE=" +
            Str(get, "OMPI_COMM_WORLD_LOCAL_SIZE") + " < " + sv + "=" +
            std::to_string(l.world_size) +
            "); export MASTER_ADDR=<host of rank 0> (mpirun -x MASTER_ADDR)");
      l.master_addr = Has(get, "MASTER_ADDR") ? Str(get, "MASTER_ADDR") : "127.0.0.1";
      l.master_port = Has(get, "MASTER_PORT") ? int(Int(get, "MASTER_PORT", 1, 65535)) : 29500;
    }
    return l;
  }
  if (Has(get, "SLURM_PROCID")) {
    l.launcher = "slurm";
    if (!Has(get, "SLURM_STEP_NUM_TASKS")) {
      // The batch script of sbatch itself (no srun step): one process unless the job asked
      // for more tasks, which only srun starts.
      if (Has(get, "SLURM_NTASKS") && Int(get, "SLURM_NTASKS", 1, 1 << 20) > 1)
        throw std::invalid_argument(
            "environment variable SLURM_NTASKS=" + Str(get, "SLURM_NTASKS") +
            " but SLURM_STEP_NUM_TASKS is unset: this is the batch script, not an srun step; "
            "start training with 'srun d3p train ...' so that Slurm starts every task");
      l.launcher = "none";
      return l;
    }
    l.world_size = int(Int(get, "SLURM_STEP_NUM_TASKS", 1, 1 << 20));
    l.rank = int(Int(get, "SLURM_PROCID", 0, 1 << 20));
    CheckRank(l, "SLURM_PROCID", "SLURM_STEP_NUM_TASKS");
    l.local_rank = Has(get, "SLURM_LOCALID") ? int(Int(get, "SLURM_LOCALID", 0, 1 << 20)) : 0;
    if (l.world_size > 1) {
      if (Has(get, "MASTER_ADDR")) {
        l.master_addr = Str(get, "MASTER_ADDR");
      } else {
        const char* nv = Has(get, "SLURM_STEP_NODELIST")  ? "SLURM_STEP_NODELIST"
                         : Has(get, "SLURM_JOB_NODELIST") ? "SLURM_JOB_NODELIST"
                                                          : "SLURM_NODELIST";
        if (!Has(get, nv))
          throw std::invalid_argument(
              "environment variables SLURM_STEP_NODELIST, SLURM_JOB_NODELIST and "
              "SLURM_NODELIST are unset: cannot find the first node (set MASTER_ADDR)");
        l.master_addr = ExpandHostList(Str(get, nv)).front();
      }
      if (Has(get, "MASTER_PORT")) {
        l.master_port = int(Int(get, "MASTER_PORT", 1, 65535));
      } else if (Has(get, "SLURM_JOB_ID")) {
        l.master_port = int(20000 + Int(get, "SLURM_JOB_ID", 0, 1LL << 62) % 10000);
      } else {
        l.master_port = 29500;
      }
    }
    return l;
  }
  return l;
}

Launch DetectLaunch() {
  return DetectLaunch([](const char* name) -> const char* { return std::getenv(name); });
}

}  // namespace d3p::train
