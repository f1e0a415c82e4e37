# Fine-tuning the shipped default model on your own data (README "Fine-tuning"):
#   perspectivenet-train --config config/train_default_finetune.yaml --data mine/train.json \
#       --out runs/mine --init-from perspectivenet_core/models/default.safetensors
# The network of train_default.yaml (the checkpoint's tensors must fit), a fresh AdamW at half
# the default's learning rate, a short warm-up, and the consistency losses from the start
# (the shipped model's perspective points are already trained).
preset: lite
short_side: 240
batch_size: 4
optimizer: adamw
lr: 0.0005
weight_decay: 0.0001
max_iters: 2000
lr_steps: [1600, 1850]
warmup_iters: 50
consistency_from: 0
checkpoint_every: 50
eval_every: 0
photometric: 0.8
model:
  loss:
    pp: 10.0
    proj: 10.0
