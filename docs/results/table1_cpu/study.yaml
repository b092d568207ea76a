# Table I at the size a 2-core CPU finishes: the tiny widths with the closed-loop recipe of
# docs/closed_loop.md (lr 1e-3, 12000 steps, 32 keypoints, 100 demos at 64 px), one training seed.
# 6 trainings of ~40 min each (12000 steps) plus 12 x 40 evaluation episodes: about 5 hours
# of both cores (or over several sessions: it resumes). The demos are the clean expert's, as
# the paper's comparisons are (no demo_noise).
#   d3p study run studies/table1_cpu.yaml -o studies-out/table1_cpu --jobs 1
#   d3p study report studies-out/table1_cpu --md
# The baselines are evaluated as the authors evaluate DP: 8 of 16 actions per query, no
# aggregation (reference §7).
name: table1_cpu
systems:
  - {name: d3p, label: D3P, preset: tiny_sim}
  - name: dp_star
    label: "DP*"
    preset: tiny_dp_star
    eval: {horizon: 8, aggregation: newest}
  - name: dp_minus
    label: "DP-"
    preset: tiny_dp_minus
    eval: {horizon: 8, aggregation: newest}
tasks: [push_button, open_drawer]
train_seeds: [0]
demos: [100]
demo_seed: 0
image_size: 64
# The same training recipe for every system: tiny_sim's lr, steps and keypoints.
train: {lr: 1.0e-3, steps: 12000, keypoints: 32, feature_dim: 32}
eval:
  episodes: 40
  seed: 1000
  init: [fixed, random]
  sampling_steps: 0
