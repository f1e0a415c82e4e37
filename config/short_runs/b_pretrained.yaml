# Short-run comparison B (README "Choosing the default model"): the ImageNet-pretrained
# EfficientNet-Lite0-FPN with the camera head, otherwise the paper's targets and schedule:
# fixed corner order, templates in (0, 1) from random weights, consistency after the 2nd decay.
preset: lite
short_side: 240
max_iters: 5000
lr_steps: [4000, 4600]
warmup_iters: 100
checkpoint_every: 50
photometric: 0.0
model:
  symmetry_aware: false
  template_range: [0.0, 1.0]
  template_init: random
  loss: {pp: 10.0, proj: 10.0}
