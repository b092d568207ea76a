# The tiny D3P widths with the closed-loop recipe of docs/closed_loop.md for the built-in MuJoCo
# tasks on a CPU: lr 1e-3, 12000 steps (about 20 minutes on 2 cores at 64 px) and 32
# spatial-softmax keypoints per camera (tiny has 8) with feature_dim 32. Measured with 100
# scripted demos, 40 unseen scenes each: open_drawer 40/40 Fixed; push_button 25/40 Fixed,
# 21/40 Random (8 keypoints: 40/40 and 20/40; docs/closed_loop.md section 7).
preset: tiny
lr: 1.0e-3
steps: 12000
keypoints: 32
feature_dim: 32
log_every: 50
checkpoint_every: 1000
val_every: 1000
