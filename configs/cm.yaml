# D3P-CM (paper Table III/IV; reference §6.6): the consistency-model student, as an overlay
# that `d3p distill TEACHER_RUN` applies onto the teacher's own config (the networks stay the
# teacher's; only these keys change). A fresh ConditionalUnet1D 256/512/1024 (63,909,256
# parameters at paper size) predicting x0, trained against the frozen teacher's DDIM step on 10
# of its 30 steps; sampled in 3 steps (t = 20, 10, 0). `d3p train --preset cm` is refused: a
# student needs its teacher.
student_down_dims: [256, 512, 1024]
cm_solver_steps: 10
consistency_steps: 3
cm_consistency_weight: 0.4
cm_reconstruction_weight: 0.6
cm_ema_decay: 0.95
augment: false     # the authors feed the t element of each pair, unaugmented
lr: 5.0e-5
beta1: 0.95        # the authors' 0.05 (a typo) with `d3p distill --authors`
beta2: 0.999
weight_decay: 1.0e-6
warmup_steps: 500
batch_size: 8
steps: 100000
