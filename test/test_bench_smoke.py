"""Every benchmark in bench/ still runs: ``bench/run_all.py --smoke``, each at its smallest size.

Not a timing test (the figures of a smoke run mean nothing): it fails when a benchmark no longer
runs to its end and prints its JSON, e.g. when a change it measures broke it.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

from run_all import BENCHMARKS, SMOKE  # noqa: E402


def test_every_benchmark_has_a_smoke_size():
    assert set(SMOKE) == set(BENCHMARKS) == {p.stem for p in (REPO / "bench").glob("bench_*.py")}


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_every_benchmark_runs_at_its_smoke_size(tmp_path):
    env = dict(os.environ)
    if "LD_LIBRARY_PATH" not in env:
        env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)  # the benchmarks start ROS processes of their own
    out = tmp_path / "smoke.json"
    proc = subprocess.run([sys.executable, str(REPO / "bench" / "run_all.py"), "--smoke", "--out", str(out)],
                          capture_output=True, text=True, cwd=REPO, env=env, timeout=880)
    results = json.loads(out.read_text()) if out.is_file() else {}
    failed = {name: entry.get("error") for name, entry in results.items() if name != "meta" and "figures" not in entry}
    assert proc.returncode == 0 and not failed and set(results) - {"meta"} == set(SMOKE), (failed, proc.stderr[-3000:])
    node = results["bench_node"]["figures"]["node"]  # the shipped model through the live node
    assert node["0_detections"]["detections_per_frame"] == 0 and node["20_detections"]["detections_per_frame"] > 0
