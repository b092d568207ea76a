# The D3P authors' code exactly (reference §4-5, §8): K and V stay at their Xavier init
# (koopman_trainable false), no K/V regulariser, L = 0.3 L_kvp + 0.7 L_fea + 0.5 L_ddpm(t)
# + 0.5 L_ddpm(t+4), the switch drawn once per batch (per half), T_r drawn once per batch and not
# clamped, the two unused heads built (272,744,009 parameters), the 1e-8 range guard.
preset: paper
unused_heads: true
koopman_trainable: false
reg_lambda: 0.0
switch_per: batch
augment_share: per_batch
augment_clip: false
norm_guard: authors
