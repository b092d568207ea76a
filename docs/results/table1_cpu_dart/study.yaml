# Table I's two baselines on push_button with the recovery demos that took D3P from 45% to 100%
# there (docs/closed_loop.md section 8): does the same data fix DP- (which hovers over the cap
# on clean demos) and DP* (which ignores the scene)? Everything else is table1_cpu.yaml's:
# 100 demos at 64 px, 12000 steps, one seed, 40 eval episodes per init on seeds 1000..1039,
# the baselines evaluated as the authors evaluate DP (8 of 16 actions per query, newest chunk).
# Two trainings at one thread each side by side: DP- ~22 min, DP* ~50 min on 2 cores.
#   d3p study run studies/table1_cpu_dart.yaml -o studies-out/table1_cpu_dart --jobs 2 --threads 1
#   d3p study report studies-out/table1_cpu_dart --md
name: table1_cpu_dart
systems:
  - name: dp_star
    label: "DP*"
    preset: tiny_dp_star
    eval: {horizon: 8, aggregation: newest}
  - name: dp_minus
    label: "DP-"
    preset: tiny_dp_minus
    eval: {horizon: 8, aggregation: newest}
tasks: [push_button]
train_seeds: [0]
demos: [100]
demo_seed: 0
demo_noise: 0.02
image_size: 64
train: {lr: 1.0e-3, steps: 12000, keypoints: 32, feature_dim: 32}
eval:
  episodes: 40
  seed: 1000
  init: [fixed, random]
  sampling_steps: 0
