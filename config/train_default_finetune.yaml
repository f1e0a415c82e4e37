# Fine-tuning the shipped default model on your own data (README "Fine-tuning"):
#   perspectivenet-train --config config/train_default_finetune.yaml --data mine/train.json \
#       --out runs/mine --init-from perspectivenet_core/models/default.safetensors
# The network of the shipped model (the compact preset at 320x240, trained by the previous
# two-stage recipe; test/engine/test_recipe.py checks that the two fit), a fresh AdamW and the
# shipped model's second-stage schedule. When a model of config/train_default.yaml ships, this
# file follows it.
preset: compact
short_side: 240
batch_size: 4
optimizer: adamw
lr: 0.001
weight_decay: 0.0001
max_iters: 10000
lr_steps: [8000, 9400]
warmup_iters: 100
checkpoint_every: 50
eval_every: 0
model:
  min_size: 240
  max_size: 320
  anchor_sizes: [16, 32, 64, 128, 256]
  rpn_pre_nms_top_n_train: 600
  rpn_post_nms_top_n_train: 300
  box_batch_size_per_image: 64
  sampling_ratio: 1
  loss:
    pp: 10.0
    proj: 10.0
