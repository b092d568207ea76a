# The tiny D3P widths with the closed-loop recipe of docs/closed_loop.md for the built-in MuJoCo
# tasks on a CPU: lr 1e-3 and 12000 steps (about 20 minutes on 2 cores at 64 px). Measured with
# 100 scripted demos: open_drawer 40/40 Fixed and 40/40 Random (docs/closed_loop.md).
preset: tiny
lr: 1.0e-3
steps: 12000
log_every: 50
checkpoint_every: 1000
val_every: 1000
