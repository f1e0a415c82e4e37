# Short-run comparison C (README "Choosing the default model"): B with symmetry-aware targets.
preset: lite
short_side: 240
max_iters: 5000
lr_steps: [4000, 4600]
warmup_iters: 100
checkpoint_every: 50
photometric: 0.0
model:
  symmetry_aware: true
  template_range: [0.0, 1.0]
  template_init: random
  loss: {pp: 10.0, proj: 10.0}
