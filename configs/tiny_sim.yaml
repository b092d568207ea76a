# The tiny D3P widths with the closed-loop recipe of docs/closed_loop.md for the built-in MuJoCo
# tasks on a CPU: lr 1e-3, 8000 steps (about 27 minutes on 2 cores at 64 px) and 32
# spatial-softmax keypoints per camera (tiny has 8) with feature_dim 32. Measured with 100
# scripted demos (`d3p sim demos` defaults: push_button's with --noise 0.02, the recovery demos),
# 40 unseen scenes per init: push_button 40/40 Fixed, 40/40 Random; open_drawer 38/40 Fixed
# (docs/closed_loop.md section 8). With clean push_button demos the recipe gave 45-62%.
preset: tiny
lr: 1.0e-3
steps: 8000
keypoints: 32
feature_dim: 32
log_every: 50
checkpoint_every: 1000
val_every: 1000
