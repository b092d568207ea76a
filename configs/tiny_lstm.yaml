# The lstm system (DKO replaced by an LSTM over 8 frames 4 apart) at the tiny widths.
preset: lstm
image_size: 64
resnet_width: 16
keypoints: 8
feature_dim: 16
latent_hidden: 32
latent_dim: 16
lstm_hidden: 16
down_dims: [32, 64, 128]
time_embed_dim: 32
fused_dim: 16
warmup_steps: 10
steps: 200
log_every: 10
checkpoint_every: 100
val_every: 100
val_batches: 2
