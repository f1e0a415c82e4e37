# The candidate for the next default model: config/train_frozen.yaml with GroupNorm in the FPN. Without a
# norm, the FPN layers trained on the frozen trunk grew until the RoI heads saturated and gave their class
# prior (docs/model-selection.md#head-health). Run through the recipe: tools/recipe.py --config this file.
preset: lite
short_side: 240
batch_size: 4
optimizer: adamw
lr: 0.001
weight_decay: 0.0001
max_iters: 10000
lr_steps: [8000, 9300]
warmup_iters: 100
consistency_from: 4000     # L_p and L_proj for the last 60 %, as train_frozen.yaml
checkpoint_every: 100
eval_every: 0
photometric: 0.0
box_jitter: 0.0
feature_cache: auto
model:
  frozen_trunk: true
  fpn_norm: gn
  loss:
    pp: 10.0
    proj: 10.0
