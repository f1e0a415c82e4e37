"""Two-process data-parallel training (torchrun, gloo on CPU) equals one process on the same global batch.

Exactness argument: each process averages its per-sample losses and DDP averages the
gradients, so the step is the mean of per-sample gradients either way; per-sample losses
do not depend on the batch because ``images_per_forward=1`` forwards one image at a time
(no batch-level loss normalisation, no padding to a shared size) and each forward's RPN/RoI
sampling is seeded from its global sample number. Augmentation is drawn per (seed, epoch, index).
"""
import json
import os
import subprocess
import sys

import pytest
import torch

from perspectivenet_core.data.dataset import class_mean_sizes
from perspectivenet_core.data.omni3d_json import read_dataset
from perspectivenet_core.checkpoint import load_checkpoint
from perspectivenet_core.engine.cli import build_trainer
from perspectivenet_core.engine.config import load_train_config
from perspectivenet_core.model import build_model

from engine_helpers import synth_set

CONFIG = """preset: tiny
batch_size: 4            # 2 images per process
images_per_forward: 1
max_iters: 1
warmup_iters: 0
lr: 0.05
grad_clip_norm: null     # clipping would hide a wrong gradient scale (sum vs mean)
flip_prob: 0.5
box_jitter: 0.1
seed: 5
"""


@pytest.mark.slow
def test_two_processes_equal_one(tmp_path):
    data = synth_set(tmp_path / "data", seeds=(10, 11, 12, 13))
    cfg_file = tmp_path / "ddp.yaml"
    cfg_file.write_text(CONFIG)
    cfg = load_train_config(cfg_file)

    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           "-m", "perspectivenet_core.engine.cli", "--config", str(cfg_file), "--data", str(data),
           "--out", str(tmp_path / "ddp"), "--device", "cpu", "--no-progress", "--threads", "1"]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]

    one = build_trainer(cfg, data, tmp_path / "one", device=torch.device("cpu"), progress=False).train()

    ddp_log = [json.loads(line) for line in (tmp_path / "ddp" / "log.jsonl").read_text().splitlines()]
    assert len(ddp_log) == 1 and len(one.losses) == 1
    ref = one.losses[0]
    # Same global batch, in the same order, split between the ranks (4 distinct images, not 2 x 4).
    assert ddp_log[0]["image_ids"] == ref["image_ids"] and sorted(ref["image_ids"]) == [0, 1, 2, 3]
    for k in ref:
        if k.startswith("loss"):
            assert ddp_log[0][k] == pytest.approx(ref[k], rel=1e-5, abs=1e-6), k

    w_ddp, meta = load_checkpoint(tmp_path / "ddp" / "model.safetensors")
    w_one, _ = load_checkpoint(tmp_path / "one" / "model.safetensors")
    assert meta.provenance["world_size"] == 2
    torch.manual_seed(cfg.seed)
    init = build_model(cfg.model, torch.as_tensor(class_mean_sizes(read_dataset(data)), dtype=torch.float32))
    moved = max((w_one[k] - v).abs().max().item() for k, v in init.state_dict().items() if v.is_floating_point())
    assert moved > 1e-3, "the step did not change the parameters; the comparison would prove nothing"
    worst = max((w_ddp[k] - w_one[k]).abs().max().item() for k in w_one if w_one[k].is_floating_point())
    print(f"\none SGD step moved parameters by up to {moved:.3g}; 2 processes vs 1 differ by {worst:.3g}")
    assert worst < 1e-5, f"parameters differ by {worst}"
