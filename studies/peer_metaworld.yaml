# Peer benchmark: five Meta-World v3 tasks (sim/metaworld.cc, docs/peer_spec.md) with the
# published protocol of 3D Diffusion Policy's evaluation (arXiv 2403.03954): 10 scripted demos
# per task, the Meta-World cameras (corner2, gripperPOV: the dataset's own, which training takes
# by default), success on unseen scenes. D3P against the Diffusion Policy baselines DP* (fused
# condition) and DP- (visual condition), the tiny widths with tiny_sim's recipe at 64 px.
# Published figures to compare with are in docs/results.md ("Peer benchmarks"); they average
# the 5 best checkpoints, this reports the final one over 40 unseen scenes with Wilson intervals.
# 15 trainings of ~30 min (8000 steps) on 2 cores plus 15 x 40 episodes (~36 steps/s with two
# cameras): about 9 hours of both cores, resumable.
#   d3p study run studies/peer_metaworld.yaml -o studies-out/peer_metaworld --jobs 1
#   d3p study report studies-out/peer_metaworld --md
name: peer_metaworld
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
tasks: [metaworld/button-press-topdown, metaworld/drawer-open, metaworld/door-open,
        metaworld/push, metaworld/pick-place]
train_seeds: [0]
demos: [10]
demo_seed: 0            # demo i uses seed i; evaluation below uses unseen seeds 1000..
image_size: 64
train: {lr: 1.0e-3, steps: 8000, keypoints: 32, feature_dim: 32}
eval:
  episodes: 40
  seed: 1000
  init: [fixed]         # Meta-World resets the arm to its own start pose
  sampling_steps: 0
