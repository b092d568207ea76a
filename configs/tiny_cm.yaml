# D3P-CM at the tiny widths (tests, `make demo`-size runs on a CPU): cm.yaml with a student as
# wide as the tiny teacher's UNet (32/64/128) and the tiny_sim learning rate.
preset: cm
student_down_dims: [32, 64, 128]
lr: 1.0e-3
warmup_steps: 50
steps: 2000
log_every: 50
checkpoint_every: 500
val_every: 500
val_batches: 2
