# D3P with an image-reconstruction loss instead of the DKO constraint (ablation): one decoder
# per view rebuilds the clean image from its f_v; MSE averaged over views, weight 1.
preset: paper
dko: false
reg_lambda: 0.0
recon_weight: 1.0
