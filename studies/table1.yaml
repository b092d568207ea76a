# The paper's Table I: D3P against the Diffusion Policy baselines DP* (fused condition only)
# and DP- (visual condition only) on both built-in tasks, Fixed and Random initial arm poses.
#   d3p study run studies/table1.yaml -o studies-out/table1 --jobs 2      (or --slurm)
#   d3p study report studies-out/table1 --md
# Full presets at 128 px train for 100000 steps each (configs/paper.yaml): on a GPU cluster
# uncomment the device lines. For a CPU smoke run swap the presets for tiny / tiny_dp_star /
# tiny_dp_minus, image_size 64 and a few hundred steps (docs/study.md).
name: table1
systems:
  - {name: d3p, label: D3P, preset: paper}
  - {name: dp_star, label: "DP*", preset: dp_star}
  - {name: dp_minus, label: "DP-", preset: dp_minus}
tasks: [push_button, open_drawer]
train_seeds: [0, 1, 2]
demos: [80]
demo_seed: 0            # demo episode i uses seed 0 + i; eval seeds below are unseen scenes
image_size: 128
train:
  {}
  # device: cuda
eval:
  episodes: 40          # per cell and init mode: 3 seeds x 40 = 120 paired episodes per row
  seed: 1000            # episode i uses seed 1000 + i in every cell (paired comparisons)
  init: [fixed, random]
  sampling_steps: 0     # 0 = the trained K (30); 10 as the paper's real robot
  # device: cuda
