"""One writer per run folder: a second perspectivenet-train (a real process) on a busy folder is refused."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from perspectivenet_core.engine.runlock import FolderBusyError, hold_lock

HOLDER = """
import sys, time
from perspectivenet_core.engine.runlock import hold_lock
with hold_lock(sys.argv[1]):
    print("held", flush=True)
    time.sleep(60)
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[2]) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_a_second_trainer_on_a_busy_run_folder_is_refused_and_a_killed_holder_frees_it(tmp_path):
    run = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(run)], stdout=subprocess.PIPE, text=True, env=_env())
    try:
        assert holder.stdout.readline().strip() == "held"
        second = subprocess.run([sys.executable, "-m", "perspectivenet_core.engine.cli", "--config", "tiny",
                                 "--data", str(tmp_path / "missing.json"), "--out", str(run), "--device", "cpu"],
                                capture_output=True, text=True, env=_env(), timeout=120)
        assert second.returncode == 2
        assert f"run folder {run} is in use by process {holder.pid}" in second.stderr
        assert not (run / "config.json").exists() and not (run / "log.jsonl").exists()  # it wrote nothing
    finally:
        holder.kill()  # as kill -9: no cleanup code runs
        holder.wait()
    with hold_lock(run):  # the kernel released the dead process's lock: no stale lock
        with pytest.raises(FolderBusyError, match="in use by process"):
            with hold_lock(run):  # and within one process a second holder is refused too
                pass


def test_the_recipe_takes_its_cache_lock(tmp_path, capsys):
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
    from recipe import main

    with hold_lock(tmp_path / "cache", "recipe cache"):
        assert main(["--cache", str(tmp_path / "cache"), "--steps", "eval"]) == 2
    err = capsys.readouterr().err
    assert f"recipe cache {tmp_path / 'cache'} is in use by process {os.getpid()}" in err
