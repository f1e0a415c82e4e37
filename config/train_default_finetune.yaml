# Fine-tuning the shipped default model on your own data (README "Fine-tuning"):
#   perspectivenet-train --config config/train_default_finetune.yaml --data mine/train.json \
#       --out runs/mine --init-from perspectivenet_core/models/default.safetensors
# The network of the shipped model (config/train_frozen.yaml's: the EfficientNet-Lite0 trunk frozen
# at its ImageNet weights, the camera head, symmetry-aware targets; test/engine/test_recipe.py checks
# that the two fit), trained from the images rather than a feature cache (so any image sizes and
# photometric randomisation work), a fresh AdamW at a tenth of the shipped run's rate, and a
# schedule for a new data set.
preset: lite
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
  frozen_trunk: true
  loss:
    pp: 10.0                     # MSE in extended-RoI units is ~1e-3 at a few px: weight it up (as the overfit test)
    proj: 10.0
