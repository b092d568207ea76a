# DP- (paper Table I): Diffusion Policy on vision only; the condition is z, no DKO.
preset: paper
branches: visual
visual_condition: features
dko: false
reg_lambda: 0.0
