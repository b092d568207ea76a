# The paper's Table III, ablations of D3P: without the Deep Koopman module (no_dko), with an
# image-reconstruction loss instead of the DKO constraint (recon), without the switch (both
# branches trained on every sample: no_switch), and D3P with the 'rp. Aggr.' rule (the
# lower-loss chunk of each query instead of the authors' aggregation), which shares D3P's
# training run; and D3P-CM, the consistency-model student distilled from each D3P run (3 sampling
# steps instead of 30; `d3p distill`), and D3P with DKO replaced by an LSTM over 8 frames 4
# apart (lstm; docs/train.md "LSTM ablation").
#   d3p study run studies/table3.yaml -o studies-out/table3 --jobs 2      (or --slurm)
name: table3
systems:
  - {name: d3p, label: D3P, preset: paper}
  - {name: no_dko, label: "w/o DKO", preset: no_dko}
  - {name: recon, label: "recon. loss", preset: recon}
  - {name: no_switch, label: "w/o switch", preset: no_switch}
  - {name: rp_aggr, label: "rp. Aggr.", preset: paper, eval: {aggregation: lowest_loss}}
  - {name: d3p_cm, label: "D3P-CM", preset: cm, distill: d3p}
  - {name: lstm, label: "rp. DKO w/ LSTM", preset: lstm}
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
