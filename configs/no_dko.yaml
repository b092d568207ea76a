# D3P w/o DKO (ablation): both branches and the switch, no Koopman constraint; as the authors'
# DiffusionPolicy_switch, the visual branch is conditioned on z and the fusion is 128 wide.
preset: paper
dko: false
reg_lambda: 0.0
visual_condition: features
fused_dim: 128
