# Learning curves per CPU-minute (issue #21): the ImageNet Lite0-FPN trained end to end (stem and
# stride-2/4 stages frozen, as train_lite.yaml) with separate rates: 1e-4 for the pretrained layers,
# 1e-3 for the new ones; photometric randomisation on the images.
preset: lite
short_side: 240            # train at 320x240: ~4x cheaper than 640x480 on a 2-core CPU
batch_size: 4
optimizer: adamw
weight_decay: 0.0001
max_iters: 5000
lr_steps: [4000, 4600]
warmup_iters: 100
consistency_from: 2000     # L_p and L_proj for the last 60 % of the run (issue #11: 7 % before)
photometric: 0.8
model:
  loss:
    pp: 10.0                     # MSE in extended-RoI units is ~1e-3 at a few px: weight it up (as the overfit test)
    proj: 10.0
lr: 0.001
pretrained_lr: 0.0001
checkpoint_every: 100
eval_every: 250
