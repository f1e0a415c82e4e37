"""Helpers shared by the engine tests (imported by name; pytest puts this folder on sys.path)."""
from perspectivenet_core.data.omni3d_json import write_dataset
from perspectivenet_core.data.synth import SynthConfig, generate_scene

#: The tiny model's native input size (short side 128, long side <= 171): no resize in the network.
TINY_SIZE = (171, 128)


def synth_set(out_dir, seeds, size=TINY_SIZE, **synth_options):
    """Real SynthRooms scenes (one per seed) written as an Omni3D JSON set; image ids 0..n-1."""
    records = [generate_scene(seed, SynthConfig(size=size, **synth_options)) for seed in seeds]
    for i, rec in enumerate(records):
        rec.image_id = i
    return write_dataset(out_dir, records)


def lite_trunk_file(path, backbone="efficientnet_lite0", seed=0):
    """A randomly initialised EfficientNet-Lite trunk's state dict (timm names) as a local weights file."""
    import timm
    import torch
    from safetensors.torch import save_file

    torch.manual_seed(seed)
    trunk = timm.create_model(f"tf_{backbone}", pretrained=False, features_only=True, out_indices=(2, 3, 4))
    save_file({k: v.contiguous() for k, v in trunk.state_dict().items()}, str(path))
    return str(path)


def frozen_lite_train_config(weights, **overrides):
    """TrainConfig.tiny's schedule with a small frozen EfficientNet-Lite-FPN at the tiny scenes' own size.

    Every anchor is kept as a proposal (no top-n cut, no NMS) and every proposal is a sampled RoI, so the
    losses do not depend on the order of near-equal scores: float16 maps then change them only by rounding.
    SGD, as AdamW's first steps move every weight by ~lr whatever the size of its gradient (rounding included).
    """
    from perspectivenet_core.engine.config import TrainConfig
    from perspectivenet_core.model.config import ModelConfig

    model = dict(backbone_weights=str(weights), frozen_trunk=True, fpn_channels=16, fc_dim=32, min_size=128,
                 max_size=171, rpn_pre_nms_top_n_train=100_000, rpn_post_nms_top_n_train=100_000,
                 rpn_nms_thresh=1.0, box_batch_size_per_image=100_000, box_positive_fraction=0.5,
                 template_init="random")
    model.update(overrides.pop("model", {}))
    base = dict(model=ModelConfig.lite(**model).to_dict(), max_iters=3, lr_steps=[2], batch_size=2, flip_prob=0.5,
                box_jitter=0.1, photometric=0.0, optimizer="sgd", lr=0.01, warmup_iters=0, seed=1,
                consistency_from=1)
    base.update(overrides)
    return TrainConfig.from_dict(base, base=TrainConfig.tiny())
