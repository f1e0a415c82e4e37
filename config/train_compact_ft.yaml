# Stage 2 of the shipped default model ("compact_ft"): 10,000 more iterations of the compact
# network, started from stage 1's final weights (the file the first shipped model was trained with).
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
