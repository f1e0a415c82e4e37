# Old renders against new at equal length: the frozen Lite0 of config/train_frozen.yaml
# with its schedule shape at 4,000 steps, trained once on each renderer's images of the same seeds
# (0..1199) and evaluated on the sample photos and on both renderers' test seeds.
preset: lite
short_side: 240
batch_size: 4
optimizer: adamw
lr: 0.001
weight_decay: 0.0001
max_iters: 4000
lr_steps: [3200, 3700]
warmup_iters: 100
consistency_from: 1600     # L_p and L_proj for the last 60 %, as train_frozen.yaml
checkpoint_every: 100
eval_every: 1000
photometric: 0.0
box_jitter: 0.0
feature_cache: auto
model:
  frozen_trunk: true
  loss:
    pp: 10.0
    proj: 10.0
