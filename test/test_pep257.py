"""The ament_pep257 docstring check a ROS 2 Python package ships.

Google-style sections (Args, Returns, Raises) as the code is written; like ament's own
convention it does not require a docstring on every module, class and function (D100-D107),
and a summary may run over two lines (D205, D415).
"""
from pathlib import Path

from ament_pep257.main import main
import pytest

REPO = Path(__file__).resolve().parents[1]
PATHS = ("perspectivenet_core", "perspectivenet_ros", "test", "tools", "bench", "launch", "setup.py")
IGNORE = ("D100", "D101", "D102", "D103", "D104", "D105", "D106", "D107", "D205", "D415")


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=["--convention", "google", "--add-ignore", *IGNORE, "--", *(str(REPO / p) for p in PATHS)])
    assert rc == 0, "Found code style errors / warnings"
