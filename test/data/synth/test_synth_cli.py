"""perspectivenet-synth end to end: argument errors are one line, a small run writes JSON, bag and previews."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from perspectivenet_core.data.omni3d_json import read_dataset
from perspectivenet_core.data.synth import SynthConfig, generate_scene

CLI = [sys.executable, "-m", "perspectivenet_core.data.synth.cli"]


def _run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("args, needle", [
    (["--num", "2"], "--out and --num are required"),
    (["--out", "{tmp}/o", "--num", "0"], "--num"),
    (["--out", "{tmp}/o", "--num", "2", "--size", "64by48"], "WxH"),
    (["--out", "{tmp}/o", "--num", "2", "--size", "8x8"], ">= 16"),
    (["--out", "{tmp}/o", "--num", "2", "--format", "xml"], "--format"),
    (["--out", "{tmp}/o", "--num", "2", "--seed", "-3"], "--seed"),
    (["--out", "{tmp}/o", "--num", "2", "--workers", "0"], "--workers"),
    (["--out", "{tmp}/o", "--num", "2", "--preview", "5"], "--preview 5 exceeds --num 2"),
    (["--out", "{tmp}/full", "--num", "2"], "not empty"),
    (["--out", "{tmp}/afile/sub", "--num", "2"], "cannot write"),
    (["--stats", "{tmp}/missing"], "no such file"),
])
def test_bad_arguments_give_one_line_errors(tmp_path, args, needle):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x.txt").write_text("keep me")
    (tmp_path / "afile").write_text("a file, not a folder")
    proc = _run(*[a.format(tmp=tmp_path) for a in args])
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("perspectivenet-synth: error:") and needle in last, proc.stderr
    assert (tmp_path / "full" / "x.txt").read_text() == "keep me"


def test_small_run_writes_json_bag_previews_and_stats(tmp_path):
    out = tmp_path / "ds"
    proc = _run("--out", str(out), "--num", "3", "--seed", "20", "--size", "160x120", "--format", "both",
                "--workers", "2", "--preview", "2")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    records = read_dataset(out / "synthrooms.json")
    assert [r.image_id for r in records] == [20, 21, 22]
    for rec in records:
        again = generate_scene(rec.image_id, SynthConfig(size=(160, 120)))
        np.testing.assert_array_equal(rec.load_image(out), again.image)  # PNG is lossless
        assert [o.category for o in rec.objects] == [o.category for o in again.objects]
        np.testing.assert_allclose([o.box3d for o in rec.objects], [o.box3d for o in again.objects], atol=1e-9)
    assert sorted(p.name for p in (out / "preview").iterdir()) == ["000020.png", "000021.png"]
    assert (out / "bag" / "metadata.yaml").exists()
    stats = _run("--stats", str(out))
    assert stats.returncode == 0, stats.stderr
    summary = json.loads(stats.stdout[: stats.stdout.rindex("}") + 1])
    assert summary["images"] == 3 and summary["objects"] > 0
    assert (out / "stats.png").stat().st_size > 1000


def test_bag_only_run_streams_scenes_into_a_readable_bag(tmp_path):
    from perspectivenet_core.data.bag import read_bag
    from perspectivenet_core.data.synth.cli import main

    out = tmp_path / "bagrun"
    assert main(["--out", str(out), "--num", "2", "--seed", "5", "--size", "160x120", "--format", "bag",
                 "--workers", "1"]) == 0
    assert not (out / "synthrooms.json").exists()
    frames = list(read_bag(out / "bag"))
    assert len(frames) == 2
    for frame, seed in zip(frames, (5, 6)):
        want = generate_scene(seed, SynthConfig(size=(160, 120)))
        np.testing.assert_array_equal(frame.load_image(), want.image)
        np.testing.assert_allclose(frame.K, want.K)
        assert sorted(o.category for o in frame.objects) == sorted(o.category for o in want.objects)
