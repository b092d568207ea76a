// d3p::train, data-parallel launch (docs/train.md, "Data-parallel and clusters"): where this
// process sits in a job (Launch, read from torchrun, mpirun or Slurm variables by
// DetectLaunch), Slurm host lists, and how the ranks talk (ParallelOptions).
//
// Input: the launcher's environment. Output: Launch, ParallelOptions.
// Depends on: the standard library only; part of train/train.h.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace d3p::train {

// ---- data-parallel training (docs/train.md, "Data-parallel and clusters") ----

// Where this process sits in a data-parallel job, read from its launcher's environment.
struct Launch {
  std::string launcher = "none";  // none | torchrun | mpirun | slurm
  int rank = 0;                   // global rank, 0 .. world_size-1
  int world_size = 1;
  int local_rank = 0;       // rank on this node (device index with cuda)
  std::string master_addr;  // rendezvous host (rank 0 hosts the store there)
  int master_port = 0;      // rendezvous TCP port
};
// Reads the launcher variables through `get` (null = unset), first match wins:
//   torchrun: RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT (both required if > 1).
//   mpirun:   OMPI_COMM_WORLD_RANK/SIZE/LOCAL_RANK or PMI_RANK/PMI_SIZE; MASTER_ADDR defaults
//             to 127.0.0.1 (required when Open MPI reports ranks on other nodes), MASTER_PORT
//             to 29500.
//   slurm:    SLURM_PROCID, SLURM_STEP_NUM_TASKS (an srun step), SLURM_LOCALID; the master is
//             the first host of SLURM_STEP_NODELIST / SLURM_JOB_NODELIST (MASTER_ADDR
//             overrides), the port MASTER_PORT or 20000 + SLURM_JOB_ID % 10000.
// None of them: a single process (world_size 1). Throws std::invalid_argument naming the
// variable and its value when one is malformed or inconsistent.
Launch DetectLaunch(const std::function<const char*(const char*)>& get);
// DetectLaunch on this process's environment.
Launch DetectLaunch();
// Expands a Slurm host list ("node[1-3,07],gpu5" -> node1 node2 node3 node07 gpu5).
// Throws std::invalid_argument naming the list when it is malformed.
std::vector<std::string> ExpandHostList(const std::string& list);

// How a data-parallel run talks to its peers.
struct ParallelOptions {
  Launch launch;          // world_size 1 = a plain single-process run (no store, no env)
  double timeout_s = 90;  // a collective or rendezvous stuck this long fails naming the rank
  double bucket_mb = 25;  // gradient allreduce bucket size, MiB
};

}  // namespace d3p::train
