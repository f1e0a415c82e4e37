"""Every benchmark in bench/ has a smoke size: ``make bench-smoke`` (``bench/run_all.py --smoke``, run by CI's
``.ci/run`` after the suite) runs each at it and fails when one no longer runs to its end.

Not a timing test (the figures of a smoke run mean nothing); it stays out of ``make test`` to keep the suite
short (about 2.5 minutes on 2 cores).
"""
from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

from run_all import BENCHMARKS, SMOKE  # noqa: E402


def test_every_benchmark_has_a_smoke_size():
    assert set(SMOKE) == set(BENCHMARKS) == {p.stem for p in (REPO / "bench").glob("bench_*.py")}
