# Learning curves per CPU-minute (issue #21, docs/results/cpu_curves.png): today's first stage,
# the compact network from random weights, with a validation evaluation every 250 steps.
preset: compact
short_side: 240            # train at 320x240: ~4x cheaper than 640x480 on a 2-core CPU
batch_size: 4
optimizer: adamw
lr: 0.001
weight_decay: 0.0001
max_iters: 3000
lr_steps: [2250, 2700]
warmup_iters: 100
model:
  min_size: 240
  max_size: 320
  anchor_sizes: [16, 32, 64, 128, 256]
  rpn_pre_nms_top_n_train: 600
  rpn_post_nms_top_n_train: 300
  box_batch_size_per_image: 64   # ~9 objects per scene: 16 positives + 48 negatives per image
  sampling_ratio: 1              # RoIAlign backward dominates a CPU step; 1 sample per bin is ~4x cheaper
  loss:
    pp: 10.0                     # MSE in extended-RoI units is ~1e-3 at a few px: weight it up (as the overfit test)
    proj: 10.0
checkpoint_every: 100
eval_every: 250
