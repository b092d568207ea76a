# The no_switch system at the tiny widths.
preset: no_switch
image_size: 64
resnet_width: 16
keypoints: 8
feature_dim: 16
latent_hidden: 32
latent_dim: 16
down_dims: [32, 64, 128]
time_embed_dim: 32
fused_dim: 16
warmup_steps: 10
steps: 200
log_every: 10
checkpoint_every: 100
val_every: 100
val_batches: 2
