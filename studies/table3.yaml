# The paper's Table III, ablations of D3P: without the Deep Koopman module (no_dko), with an
# image-reconstruction loss instead of the DKO constraint (recon), without the switch (both
# branches trained on every sample: no_switch), and D3P with the 'rp. Aggr.' rule (the
# lower-loss chunk of each query instead of the authors' aggregation), which shares D3P's
# training run. The paper's LSTM and consistency-model rows are left out: d3p has no such
# systems yet (no preset to train them).
#   d3p study run studies/table3.yaml -o studies-out/table3 --jobs 2      (or --slurm)
name: table3
systems:
  - {name: d3p, label: D3P, preset: paper}
  - {name: no_dko, label: "w/o DKO", preset: no_dko}
  - {name: recon, label: "recon. loss", preset: recon}
  - {name: no_switch, label: "w/o switch", preset: no_switch}
  - {name: rp_aggr, label: "rp. Aggr.", preset: paper, eval: {aggregation: lowest_loss}}
  # The paper's two other Table III rows, "DKO replaced by LSTM" and the consistency-model
  # student D3P-CM, are systems d3p does not have yet (issue 16); add their rows here with the
  # presets that issue brings.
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
