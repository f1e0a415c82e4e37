# Stage 3 of the shipped default model ("default", see README "Training the default model"):
# the camera head ("w/o cam": pitch and roll from the image, so the node's default
# gravity_source: model works without an IMU), symmetry-aware targets, the consistency losses
# over the whole stage and photometric randomisation, on top of the compact detector of stage 2
# (--init-from compact_ft; the camera head starts from its initialisation). A short stage at a
# tenth of stage 2's rate: 1e-4 and 3e-4 were run side by side and 1e-4 had the better
# validation mAP (README, Results).
preset: compact
short_side: 240
batch_size: 4
optimizer: adamw
lr: 0.0001
weight_decay: 0.0001
max_iters: 1500
lr_steps: [1200, 1400]
warmup_iters: 50
consistency_from: 0        # L_p and L_proj over the whole stage (they acted on 7 % in an earlier recipe)
checkpoint_every: 50
eval_every: 0
photometric: 0.8
model:
  min_size: 240
  max_size: 320
  anchor_sizes: [16, 32, 64, 128, 256]
  rpn_pre_nms_top_n_train: 600
  rpn_post_nms_top_n_train: 300
  box_batch_size_per_image: 64   # ~9 objects per scene: 16 positives + 48 negatives per image
  sampling_ratio: 1              # RoIAlign backward dominates a CPU step; 1 sample per bin is ~4x cheaper
  camera_head: true
  symmetry_aware: true
  loss:
    pp: 10.0                     # MSE in extended-RoI units is ~1e-3 at a few px: weight it up (as the overfit test)
    proj: 10.0
