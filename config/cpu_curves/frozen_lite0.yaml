# Learning curves per CPU-minute (issue #21): the frozen Lite0 of config/train_frozen.yaml (its schedule shape;
# docs/results/cpu_curves ran it with --iters 2000), evaluated every 250 steps.
preset: lite
short_side: 240
batch_size: 4
optimizer: adamw
lr: 0.001
weight_decay: 0.0001
max_iters: 3000
lr_steps: [2400, 2800]
warmup_iters: 100
consistency_from: 1200     # L_p and L_proj for the last 60 %, as train_lite.yaml
checkpoint_every: 100
eval_every: 250
photometric: 0.0
box_jitter: 0.0
feature_cache: auto
model:
  frozen_trunk: true
  loss:
    pp: 10.0
    proj: 10.0
