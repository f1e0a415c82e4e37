# Diagnostic (README "Results"): 600 iterations at lr 1e-4 started (--init-from) from the long run's
# checkpoint at iteration 1,900 (before the consistency losses joined), consistency losses on.
preset: lite
short_side: 240
lr: 0.0001
max_iters: 600
lr_steps: [100000]
warmup_iters: 0
consistency_from: 0
checkpoint_every: 50
photometric: 0.8
model:
  loss: {pp: 10.0, proj: 10.0}
