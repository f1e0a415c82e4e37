# Frozen ImageNet trunk trained from its stored outputs: the EfficientNet-Lite0 trunk
# stays at the wheel's ImageNet weights (no gradient, eval-mode norms) and its stride-8/16/32 maps
# of every training image and its mirror are computed once into the feature cache
# ($PN_CACHE/features/); only the FPN, RPN, RoI branches and camera head train. Photometric
# randomisation cannot act on stored features, so the variation comes from the renders.
preset: lite
short_side: 240
batch_size: 4
optimizer: adamw
lr: 0.001
weight_decay: 0.0001
max_iters: 10000
lr_steps: [8000, 9300]
warmup_iters: 100
consistency_from: 4000     # L_p and L_proj for the last 60 %, as train_lite.yaml
checkpoint_every: 100
eval_every: 0
photometric: 0.0
box_jitter: 0.0
feature_cache: auto
model:
  frozen_trunk: true
  fpn_norm: gn             # (the lite preset's): GroupNorm keeps the trained layers' scale after the frozen trunk
  loss:
    pp: 10.0
    proj: 10.0
