# Fine-tuning the shipped default model on your own data (README "Fine-tuning"):
#   perspectivenet-train --config config/train_default_finetune.yaml --data mine/train.json \
#       --out runs/mine --init-from perspectivenet_core/models/default.safetensors
# The network of the shipped model (compact preset at 320x240 with the camera head;
# test/engine/test_recipe.py checks that the two fit), a fresh AdamW at the shipped model's
# last-stage rate, and a longer schedule for new data.
preset: compact
short_side: 240
batch_size: 4
optimizer: adamw
lr: 0.0001
weight_decay: 0.0001
max_iters: 5000
lr_steps: [4000, 4600]
warmup_iters: 50
consistency_from: 0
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
