// d3p::train: the D3P policy (paper §III, Alg. 1) and the Diffusion Policy baselines, trained
// with LibTorch on windows of a d3p dataset.
//
// Input: a TrainConfig (a preset YAML from configs/ plus overrides) and a dataset file read with
// dataset::Reader. Output: a run folder OUT/ with checkpoint.pt (model, EMA, optimizer, sampler
// and RNG state, config, dataset fingerprint), config.yaml, log.jsonl and curves.png.
// Depends on: dataset, augment, LibTorch and yaml-cpp, all PRIVATE; this header includes only the
// standard library, so tools/ and export/ users compile without torch. The torch model types
// live in train/model.h (namespace d3p::train::internal) for export/.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace d3p::train {

// Everything a run is, immutable once training starts. Each field is one YAML key of the same
// name; see configs/*.yaml and docs/train.md for what they mean.
struct TrainConfig {
  // --- data ---
  std::string data;                                   // dataset .h5
  std::vector<std::string> cameras = {"front", "wrist"};  // views, in this order
  int image_size = 128;                               // model input side, px (loader resizes)
  int qpos_dim = 0;                                   // expected Dq (0 = take the dataset's)
  int action_dim = 0;                                 // expected Da (0 = take the dataset's)
  std::string train_split = "train";                  // split names (missing = all episodes)
  std::string val_split = "val";                      // missing = no validation
  std::string norm_guard = "unit";  // p98-p02 < 1e-4: "unit" uses range 1, "authors" uses 1e-8
  bool augment = true;              // T_r on the DKO branch (false: L_fea on clean images)
  std::string augment_share = "per_sample";  // per_sample | per_batch (authors) | per_view
  bool augment_clip = true;                  // clamp T_r output to [0, 1] (authors: false)
  // --- model ---
  int resnet_width = 64;         // channels of ResNet-18 layer1 (64 = torchvision)
  int gn_group_channels = 16;    // GroupNorm groups = channels / this (>= 1)
  int keypoints = 32;            // spatial-softmax keypoints per view
  int feature_dim = 64;          // f_v per view (z = concat over views)
  int fused_dim = 64;            // f_f (fusion output)
  int latent_hidden = 128;       // residual MLP width of the latent policy L_psi
  int latent_blocks = 2;         // residual blocks of L_psi
  int latent_dim = 64;           // f_u
  bool unused_heads = false;     // build the authors' two unused heads (checkpoint parity)
  std::vector<int> down_dims = {512, 1024, 2048};  // ConditionalUnet1D
  int kernel_size = 5;
  int n_groups = 8;
  int time_embed_dim = 128;
  int diffusion_steps = 30;      // K, squaredcos_cap_v2, epsilon prediction, clipped x0
  // --- system (paper tables) ---
  // dual: the switch picks f_u (visual branch) or f_f (fused) -- D3P; fused: f_f only (DP*);
  // visual: the visual condition only (DP-). One UNet is shared by both branches.
  std::string branches = "dual";           // dual | fused | visual
  std::string fused_condition = "attention";  // attention (2-token gate) | concat ([z, q])
  std::string visual_condition = "latent";    // latent (f_u = L_psi(z)) | features (z)
  std::string switch_mode = "bernoulli";      // bernoulli | both (0.5/0.5 of both branches)
  std::string switch_per = "sample";          // sample | batch (the authors' code)
  double switch_prob = 0.6;                   // P(I_S = 1) = P(visual branch)
  bool dko = true;                            // the DKO constraint (Eq. 8)
  bool koopman_trainable = true;              // false = the authors' code (K, V frozen at init)
  double mu = 0.3;                            // Eq. 8
  double dko_weight = 1.0;                    // weight of L_dko in the total
  double reg_lambda = 1e-4;                   // lambda (||K||^2 + ||V||^2)
  double ddpm_weight_now = 0.5;               // L_ddpm(t)
  double ddpm_weight_ahead = 0.5;             // L_ddpm(t+h)
  double recon_weight = 0.0;                  // > 0: image-reconstruction loss (ablation)
  // --- optimization ---
  int64_t steps = 1000;
  int batch_size = 8;
  double lr = 1e-4;
  double beta1 = 0.95, beta2 = 0.999, adam_eps = 1e-8;
  double weight_decay = 1e-6;
  int64_t warmup_steps = 500;
  int64_t schedule_steps = 0;    // cosine length (0 = steps)
  double ema_power = 0.75, ema_max = 0.9999;
  uint64_t seed = 42;
  // --- run ---
  std::string out = "runs/d3p";
  std::string device = "cpu";    // cpu | cuda
  int threads = 0;               // torch intra-op threads (0 = hardware)
  int workers = 2;               // loader threads
  int prefetch = 4;              // batches prefetched
  int64_t log_every = 10;
  int64_t checkpoint_every = 500;
  int64_t val_every = 500;
  int val_batches = 8;           // 0 = the whole val split
};

// The preset names in configs/ ("tiny", "paper", "authors", "dp_star", ...).
std::vector<std::string> PresetNames();
// The folder with the preset YAML files (configs/ of the source tree, or $D3P_CONFIG_DIR).
std::string ConfigDir();
// Applies YAML text onto `config`. A key "preset: NAME" first loads that preset. Throws
// std::invalid_argument naming `origin`, the key and the value for an unknown key, a wrong type
// or an out-of-range value.
void ApplyYaml(const std::string& yaml_text, const std::string& origin, TrainConfig* config);
// Reads a YAML file onto `config` (throws std::runtime_error when it cannot be read).
void ApplyYamlFile(const std::string& path, TrainConfig* config);
// Loads configs/NAME.yaml onto a default config.
TrainConfig LoadPreset(const std::string& name);
// Checks cross-field consistency; throws std::invalid_argument naming the key.
void ValidateConfig(const TrainConfig& config);
// The config as YAML (every key), as written to OUT/config.yaml and into checkpoints.
std::string ConfigToYaml(const TrainConfig& config);

// The diffusion noise schedule (diffusers DDPMScheduler, squaredcos_cap_v2), closed form.
struct NoiseSchedule {
  std::vector<double> betas;           // [K]
  std::vector<double> alphas_cumprod;  // [K]
};
NoiseSchedule MakeNoiseSchedule(int steps);

// Parameter counts of the model a config builds, by part (no data needed).
struct ParameterCount {
  int64_t total = 0;
  int64_t trainable = 0;   // excluding frozen K/V and the unused heads
  std::vector<std::pair<std::string, int64_t>> parts;  // encoder, fuse, dko.K, ..., unet
};
// Builds the model on CPU (dims from the config; qpos/action dims default to 8 when 0).
ParameterCount CountParameters(const TrainConfig& config);

// One line of OUT/log.jsonl.
struct LogRow {
  int64_t step = 0;                        // optimizer steps done
  std::map<std::string, double> values;    // loss, loss terms, lr, step_s, data_wait_s, ...
};

struct TrainCallbacks {
  std::function<void(int64_t step, int64_t total)> progress;
  std::function<void(const std::string& line)> message;  // one-line notices (checkpoint, val)
};

struct TrainResult {
  int64_t steps_done = 0;
  bool interrupted = false;        // stopped by SIGINT/SIGTERM after saving a checkpoint
  double final_loss = 0;           // training loss of the last step
  double first_loss = 0;           // of the first step of this invocation
  double val_loss = -1;            // last EMA validation loss (-1 = none)
  double steps_per_s = 0;
  double data_wait_share = 0;      // share of step wall time spent waiting for batches
  std::string checkpoint;          // OUT/checkpoint.pt
};

// Trains per `config`. With `resume`, continues from OUT/checkpoint.pt exactly (the config in
// the checkpoint must match except steps/out/device/workers/threads/log/checkpoint cadence, and
// the dataset fingerprint must match). Checks config and dataset (cameras, dims, image sizes)
// before any training: std::invalid_argument naming the key or stream. A non-finite loss saves a
// checkpoint and throws std::runtime_error naming the step and the loss term.
TrainResult Train(const TrainConfig& config, bool resume, const TrainCallbacks& callbacks = {});

// ---- data-parallel training (docs/train.md, "Data-parallel and clusters") ----

// Where this process sits in a data-parallel job, read from its launcher's environment.
struct Launch {
  std::string launcher = "none";  // none | torchrun | mpirun | slurm
  int rank = 0;                   // global rank, 0 .. world_size-1
  int world_size = 1;
  int local_rank = 0;             // rank on this node (device index with cuda)
  std::string master_addr;        // rendezvous host (rank 0 hosts the store there)
  int master_port = 0;            // rendezvous TCP port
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
  Launch launch;            // world_size 1 = a plain single-process run (no store, no env)
  double timeout_s = 90;    // a collective or rendezvous stuck this long fails naming the rank
  double bucket_mb = 25;    // gradient allreduce bucket size, MiB
};

// Train() as one rank of a data-parallel job: config.batch_size is the per-rank batch (global
// batch = batch_size x world_size); every rank reads the same dataset and OUT/checkpoint.pt,
// rank 0 alone writes OUT/. A lost rank makes the others throw std::runtime_error
// "rank N lost ..." within about timeout_s.
TrainResult Train(const TrainConfig& config, bool resume, const TrainCallbacks& callbacks,
                  const ParallelOptions& parallel);

// One timed step of BenchStepsParallel.
struct ParallelStepTime {
  double step_s = 0;       // whole optimizer step (forward, backward, allreduce, AdamW, EMA)
  double allreduce_s = 0;  // of which the gradient allreduce
};
// BenchSteps as one rank of `parallel` (random batches of batch_size per rank, gradients
// averaged by the bucketed allreduce of Train).
std::vector<ParallelStepTime> BenchStepsParallel(const TrainConfig& config, int qpos_dim,
                                                 int action_dim, int warmup, int steps,
                                                 const ParallelOptions& parallel);

// Measures optimizer steps/s of the config's model on random batches of its shapes (no disk):
// `warmup` untimed steps then `steps` timed ones; returns the per-step seconds.
std::vector<double> BenchSteps(const TrainConfig& config, int qpos_dim, int action_dim,
                               int warmup, int steps);

// Writes every parameter and buffer of a freshly built (seeded) model, or of the EMA model of a
// run checkpoint, as a simple tensor file (see docs/train.md: JSON header + raw float32) for
// peers and export. Returns the tensor names in order.
std::vector<std::string> DumpInitialWeights(const TrainConfig& config, int qpos_dim,
                                            int action_dim, const std::string& path);

// Draws a PNG of the curves in `rows` (log-scale y, one colour per key) at `path` (atomically).
void PlotCurves(const std::vector<LogRow>& rows, const std::vector<std::string>& keys,
                const std::string& path);
// Parses OUT/log.jsonl.
std::vector<LogRow> ReadLog(const std::string& path);

}  // namespace d3p::train
