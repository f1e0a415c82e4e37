"""`colcon build` of this checkout installs the ROS 2 package layout that `ros2 run` and ament expect."""

import configparser
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = "perspectivenet_ros"
SCRIPT_DIR = f"$base/lib/{PACKAGE}"
BUILD_TIMEOUT_S = 240


def _source_files() -> list[Path]:
    """Tracked and not-ignored files of the checkout (never .venv, build or install)."""
    try:
        listing = subprocess.run(
            ["git", "-C", str(REPO), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            check=True, capture_output=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError) as error:
        pytest.skip(f"needs a git checkout to know the package's source files: {error}")
    names = [name for name in listing.decode().split("\0") if name]
    return [Path(name) for name in names if (REPO / name).is_file()]


def _build_log(workspace: Path) -> str:
    log = workspace / "log" / "latest_build" / PACKAGE / "stdout_stderr.log"
    return log.read_text(errors="replace") if log.exists() else f"(no {log})"


@pytest.fixture(scope="module")
def install_prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Copies the sources into `<ws>/src/<package>`, runs `colcon build`; returns the package's prefix."""
    workspace = tmp_path_factory.mktemp("colcon_ws")
    source = workspace / "src" / PACKAGE
    for name in _source_files():
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / name, source / name)

    command = [sys.executable, "-m", "colcon", "--log-base", "log", "build", "--base-paths", "src",
               "--build-base", "build", "--install-base", "install"]
    result = subprocess.run(command, cwd=workspace, capture_output=True, text=True,
                            timeout=BUILD_TIMEOUT_S)
    if result.returncode != 0:
        pytest.fail(
            f"`{' '.join(command)}` in {workspace} exited {result.returncode}\n"
            f"--- stdout\n{result.stdout}\n--- stderr\n{result.stderr}\n"
            f"--- package build log\n{_build_log(workspace)}"
        )
    return workspace / "install" / PACKAGE


def _site_packages(prefix: Path) -> Path:
    return prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"


@pytest.mark.slow
def test_ament_index_marker_and_manifest(install_prefix: Path) -> None:
    marker = install_prefix / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE
    assert marker.is_file(), f"missing ament index marker {marker}"
    manifest = install_prefix / "share" / PACKAGE / "package.xml"
    assert manifest.read_bytes() == (REPO / "package.xml").read_bytes()
    launch = install_prefix / "share" / PACKAGE / "launch" / "detector.launch.py"
    assert launch.read_bytes() == (REPO / "launch" / "detector.launch.py").read_bytes(), "launch file not installed"


@pytest.mark.slow
def test_both_python_packages_and_their_data_are_installed(install_prefix: Path) -> None:
    site = _site_packages(install_prefix)
    for package in ("perspectivenet_core", PACKAGE):
        assert (site / package / "__init__.py").is_file(), f"{package} not installed under {site}"
    assert not (site / "test").exists(), f"the test folder was installed as a package under {site}"
    shipped = [*REPO.glob("perspectivenet_core/models/*.safetensors"),
               *REPO.glob("perspectivenet_core/data/*.json")]
    for path in shipped:
        installed = site / path.relative_to(REPO)
        assert installed.is_file(), f"package data {path.relative_to(REPO)} not installed at {installed}"


@pytest.mark.slow
def test_installed_prefix_is_found_by_python_and_ament(install_prefix: Path) -> None:
    """The installed copy (not this checkout's editable install) is what a sourced workspace imports."""
    env = dict(os.environ,
               PYTHONPATH=str(_site_packages(install_prefix)),
               AMENT_PREFIX_PATH=str(install_prefix))
    probe = ("import perspectivenet_core, perspectivenet_ros\n"
             "from ament_index_python.packages import get_package_share_directory\n"
             "print(perspectivenet_core.__file__)\n"
             f"print(get_package_share_directory('{PACKAGE}'))\n")
    result = subprocess.run([sys.executable, "-c", probe], cwd=install_prefix, env=env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    core_file, share = result.stdout.split()
    assert Path(core_file).is_relative_to(install_prefix), core_file
    assert Path(share) == install_prefix / "share" / PACKAGE


@pytest.mark.slow
def test_console_scripts_go_to_lib_package(install_prefix: Path) -> None:
    """`ros2 run perspectivenet_ros <name>` looks in lib/perspectivenet_ros/, not bin/."""
    config = configparser.ConfigParser(interpolation=None)
    config.read(REPO / "setup.cfg")
    assert config.get("install", "install_scripts") == SCRIPT_DIR
    assert config.get("develop", "script_dir") == SCRIPT_DIR

    entry_points = configparser.ConfigParser(interpolation=None, delimiters=("=",))
    for path in _site_packages(install_prefix).glob(f"{PACKAGE}-*.egg-info/entry_points.txt"):
        entry_points.read(path)
    scripts = entry_points["console_scripts"] if entry_points.has_section("console_scripts") else {}
    assert "detector" in scripts, f"no 'detector' console script in {PACKAGE}-*.egg-info/entry_points.txt " \
                                  f"under {_site_packages(install_prefix)} (found {sorted(scripts)})"
    for name in scripts:
        script = install_prefix / "lib" / PACKAGE / name
        assert script.is_file() and os.access(script, os.X_OK), f"console script {name} not at {script}"
    assert not (install_prefix / "bin").exists(), "scripts were installed to bin/"


@pytest.mark.slow
def test_colcon_test_runs_the_pytest_suite_and_its_linters(install_prefix: Path) -> None:
    """`colcon test` runs test/ with pytest; here only the two linters, which must pass in the copied sources.

    Without pytest as a test extra of setup.py, colcon falls back to unittest, which finds nothing.
    """
    workspace = install_prefix.parents[1]
    base = [sys.executable, "-m", "colcon", "--log-base", "log"]
    paths = ["--base-paths", "src", "--build-base", "build", "--install-base", "install"]
    result = subprocess.run(base + ["test", *paths, "--pytest-args", "-k", "flake8 or pep257"], cwd=workspace,
                            capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = subprocess.run(base + ["test-result", "--test-result-base", "build"], cwd=workspace,
                             capture_output=True, text=True, timeout=60)
    assert "Summary: 2 tests, 0 errors, 0 failures, 0 skipped" in summary.stdout, summary.stdout + summary.stderr
