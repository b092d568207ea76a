# Peer benchmark: ALOHA sim (sim/aloha.cc, docs/peer_spec.md) with ACT's protocol (arXiv
# 2304.13705, Table I): 50 scripted demos per task (joint replay of the scripted end-effector
# plan), 14-D absolute joint targets at 50 Hz, 400-step episodes, the top and two wrist cameras
# (the dataset's own, which training takes by default). D3P against DP* and DP-, the tiny widths
# with tiny_sim's recipe at 64 px. Published: ACT transfer-cube 86, insertion 32 (docs/results.md,
# "Peer benchmarks"). 6 trainings of ~45 min on 2 cores plus 6 x 40 episodes of 400 steps:
# about 7 hours of both cores, resumable.
#   d3p study run studies/peer_aloha.yaml -o studies-out/peer_aloha --jobs 1
#   d3p study report studies-out/peer_aloha --md
name: peer_aloha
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
tasks: [aloha/transfer-cube, aloha/insertion]
train_seeds: [0]
demos: [50]
demo_seed: 0
image_size: 64
train: {lr: 1.0e-3, steps: 8000, keypoints: 32, feature_dim: 32}
eval:
  episodes: 40
  seed: 1000
  init: [fixed]
  sampling_steps: 0
