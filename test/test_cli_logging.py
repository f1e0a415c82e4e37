"""The core logs through module loggers and configures nothing; its command-line programs show INFO on stderr."""
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

PROGRAM = """
import logging, sys
from perspectivenet_core import configure_cli_logging
if sys.argv[1] == "cli":
    configure_cli_logging()
elif sys.argv[1] == "embedded":  # a program with its own logging, silencing the core
    logging.basicConfig(format="app: %(message)s")
    logging.getLogger("perspectivenet_core").setLevel(logging.ERROR)
logging.getLogger("perspectivenet_core.engine.trainer").info("init-from x (partial): 1 tensors dropped")
logging.getLogger("perspectivenet_core.engine.trainer").warning("a warning")
logging.getLogger("timm").info("a dependency's info")
"""


def _stderr(mode: str) -> str:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", PROGRAM, mode], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return proc.stderr


def test_cli_logging_shows_the_cores_info_lines_as_plain_text():
    assert _stderr("cli") == "init-from x (partial): 1 tensors dropped\na warning\n"


def test_the_core_alone_configures_no_logging_and_an_embedding_program_silences_it():
    assert _stderr("library") == "a warning\n"  # Python's last-resort handler: warnings only
    assert _stderr("embedded") == ""
