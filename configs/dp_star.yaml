# DP* (paper Table I): Diffusion Policy on vision + proprioception, fused branch only; the
# condition is the concatenation [z, q] as in the authors' baseline (reference §7), no DKO.
preset: paper
branches: fused
fused_condition: concat
dko: false
reg_lambda: 0.0
