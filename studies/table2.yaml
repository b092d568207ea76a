# The paper's Table II: the execution horizon h = 16 / 8 / 4 crossed with the branches used at
# inference: dual (D3P), visual-only, fused-only. Each h trains one D3P model per task and
# seed on demos windowed with that h (the DKO offset and the bundle's h); the visual-only and
# fused-only rows evaluate that same model with one branch, so they share its training run
# (DIR/runs/, keyed by the train config): 3 trainings per task and seed, not 9.
#   d3p study run studies/table2.yaml -o studies-out/table2 --jobs 2      (or --slurm)
name: table2
systems:
  - {name: h16_dual, label: "h=16 dual", preset: paper, horizon: 16}
  - {name: h16_visual, label: "h=16 visual", preset: paper, horizon: 16, eval: {branches: visual}}
  - {name: h16_fused, label: "h=16 fused", preset: paper, horizon: 16, eval: {branches: fused}}
  - {name: h8_dual, label: "h=8 dual", preset: paper, horizon: 8}
  - {name: h8_visual, label: "h=8 visual", preset: paper, horizon: 8, eval: {branches: visual}}
  - {name: h8_fused, label: "h=8 fused", preset: paper, horizon: 8, eval: {branches: fused}}
  - {name: h4_dual, label: "h=4 dual", preset: paper, horizon: 4}
  - {name: h4_visual, label: "h=4 visual", preset: paper, horizon: 4, eval: {branches: visual}}
  - {name: h4_fused, label: "h=4 fused", preset: paper, horizon: 4, eval: {branches: fused}}
tasks: [push_button, open_drawer]
train_seeds: [0, 1, 2]
demos: [80]
image_size: 128
train:
  {}
  # device: cuda
eval:
  episodes: 40
  seed: 1000
  init: [fixed, random]
  # device: cuda
