# D3P w/o switch (ablation): every sample trains both branches, 0.5 / 0.5.
preset: paper
switch_mode: both
