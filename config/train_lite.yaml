# The shipped default model's recipe (see README "Training the default model"):
# ImageNet-pretrained EfficientNet-Lite0-FPN (ModelConfig.lite: frozen BN, stem and stride-2/4
# stages frozen, camera head, symmetry-aware targets, data-initialised templates reaching beyond
# the extended box), trained at 320x240 with flips, box jitter and photometric randomisation.
preset: lite
short_side: 240            # train at 320x240: ~4x cheaper than 640x480 on a 2-core CPU
batch_size: 4
optimizer: adamw
lr: 0.001
weight_decay: 0.0001
max_iters: 5000
lr_steps: [4000, 4600]
warmup_iters: 100
consistency_from: 2000     # L_p and L_proj for the last 60 % of the run (7 % in an earlier recipe)
checkpoint_every: 50
eval_every: 0
photometric: 0.8
model:
  loss:
    pp: 10.0                     # MSE in extended-RoI units is ~1e-3 at a few px: weight it up (as the overfit test)
    proj: 10.0
