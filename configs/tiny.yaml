# The D3P architecture with small widths and 64x64 images, for tests and CPU runs.
preset: paper
image_size: 64
resnet_width: 16
keypoints: 8
feature_dim: 16
fused_dim: 16
latent_hidden: 32
latent_dim: 16
down_dims: [32, 64, 128]
time_embed_dim: 32
warmup_steps: 10
steps: 200
log_every: 10
checkpoint_every: 100
val_every: 100
val_batches: 2
