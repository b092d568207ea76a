# D3P as the paper describes it (paper §III, Alg. 1), with the authors' shapes
# (reference §3): 2 views x ResNet-18/GroupNorm + 32-keypoint spatial softmax, f_v 64 per view,
# fusion to 64, DKO with K (128x128), V (64 -> 128), residual-MLP latent policy -> f_u (64),
# ConditionalUnet1D 512/1024/2048, DDPM 30 steps.
# Paper intent: K and V are trained, lambda (||K||^2 + ||V||^2) regularises them, the switch
# I_S ~ Bernoulli(0.6) is drawn per sample.
# cameras: not named, so a run trains on its dataset's cameras in the dataset's order (it writes them
# into its config.yaml); name them (cameras: [a, b]) to pick or reorder views.
image_size: 128
resnet_width: 64
gn_group_channels: 16
keypoints: 32
feature_dim: 64
fused_dim: 64
latent_hidden: 128
latent_blocks: 2
latent_dim: 64
unused_heads: false
down_dims: [512, 1024, 2048]
kernel_size: 5
n_groups: 8
time_embed_dim: 128
diffusion_steps: 30
branches: dual
fused_condition: attention
visual_condition: latent
switch_mode: bernoulli
switch_per: sample
switch_prob: 0.6
dko: true
koopman_trainable: true
mu: 0.3
dko_weight: 1.0
reg_lambda: 1.0e-4
ddpm_weight_now: 0.5
ddpm_weight_ahead: 0.5
recon_weight: 0.0
augment: true
augment_share: per_sample
augment_clip: true
norm_guard: unit
batch_size: 8
lr: 1.0e-4
beta1: 0.95
beta2: 0.999
adam_eps: 1.0e-8
weight_decay: 1.0e-6
warmup_steps: 500
ema_power: 0.75
ema_max: 0.9999
seed: 42
steps: 100000
log_every: 50
checkpoint_every: 500
val_every: 500
val_batches: 0
