"""Builds the vision_msgs interface (interfaces/vision_msgs) into this venv when ``import vision_msgs`` fails.

    .venv/bin/python tools/build_vision_msgs.py [--jobs N] [--force] [--keep-build] [--verbose]   # make venv runs it

ROS 2 Jazzy has vision_msgs as ros-jazzy-vision-msgs (rosdep key ``vision_msgs``); PyPI has no wheel of it, so
the venv route builds the message package itself, with the PyPI wheels of ament_cmake and the rosidl generators
(requirements-vision-msgs.txt) and the machine's CMake and C/C++ compiler: CMake configure, build and install
into ``VENV/vision_msgs/`` (an install prefix of its own, removed with the venv). Then

* ``VENV/lib/pythonX.Y/site-packages/vision_msgs.pth`` puts that prefix's ``lib/pythonX.Y/site-packages`` on
  ``sys.path``, so ``import vision_msgs.msg`` works from ``VENV/bin/python``;
* ``site-packages/ros_vision_msgs.libs`` is a link to the prefix's ``lib/``: the ROS wheels' bootstrap
  (ros_wheels_bootstrapper.pth) re-executes Python once with ``LD_LIBRARY_PATH`` set to ``VENV/lib`` and every
  ``site-packages/ros_*.libs`` folder, which is how rcutils' ``dlopen`` finds the generated typesupport
  libraries (the wheels' own libraries carry no RPATH either);
* the install's ``vision_msgs-*.egg-info`` is removed: importlib.metadata and pip would take it for an installed
  distribution ``vision-msgs`` that no requirements file names.

Nothing is built when ``import vision_msgs`` already works without this script's install (a ROS 2 install, a
venv with the system's packages), nor when the stamp ``VENV/vision_msgs/.build-stamp`` matches the inputs (the
interface files, this script, the CMake fix-ups, Python, NumPy and the ROS wheels it is compiled against) and the
installed package imports and serialises a message. A rebuild removes the old install first. Needs cmake >= 3.8
and a C/C++ compiler; the build runs ``--jobs`` (default: every CPU) compile jobs.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCE = REPO / "interfaces" / "vision_msgs"
FIXUPS = REPO / "tools" / "vision_msgs_wheel_fixups.cmake"
VERSION = "4.1.1"
#: Under the venv: the install prefix, its stamp, the .pth file and the library folder link the bootstrap reads.
PREFIX_NAME = "vision_msgs"
STAMP_NAME = ".build-stamp"
PTH_NAME = "vision_msgs.pth"
LIBS_LINK_NAME = "ros_vision_msgs.libs"
#: Besides the ros-rosidl-* wheels: the libraries and message packages the generated code links.
RUNTIME_WHEELS = {"ros-fastcdr", "ros-rcutils", "ros-rmw", "ros-builtin-interfaces", "ros-std-msgs",
                  "ros-geometry-msgs"}
#: Run by the venv's Python in a fresh process (fresh ROS bootstrap): the types import, and one serialises.
PROBE = """
import vision_msgs
from rclpy.serialization import deserialize_message, serialize_message
from vision_msgs.msg import Detection2DArray, Detection3D, Detection3DArray, LabelInfo
msg = Detection3DArray(detections=[Detection3D(id="probe")])
assert deserialize_message(serialize_message(msg), Detection3DArray) == msg
print(vision_msgs.__file__)
"""
#: Only imports: is vision_msgs there at all (before this script installs anything)?
IMPORT_CHECK = "import vision_msgs\nfrom vision_msgs.msg import Detection2DArray, Detection3DArray, LabelInfo\n" \
               "print(vision_msgs.__file__)\n"


def site_packages(base: Path) -> Path:
    """``lib/pythonX.Y/site-packages`` of a venv or an install prefix (where ament installs Python packages)."""
    return base / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"


def python_env() -> dict[str, str]:
    """This environment for a fresh Python: the ROS wheels' bootstrap runs again (and sees a new libs folder)."""
    env = dict(os.environ)
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    return env


def run_python(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh process of this Python, outside the checkout (no stray ``vision_msgs`` on sys.path)."""
    with tempfile.TemporaryDirectory() as cwd:
        return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=python_env(), capture_output=True,
                              text=True, timeout=120)


def _compiled_against(distribution: str) -> bool:
    """Tell whether the generated package is made from this ROS wheel's code or headers (not linters, rclpy)."""
    return distribution.startswith("ros-rosidl-") or distribution in RUNTIME_WHEELS


def inputs_digest() -> dict[str, str]:
    """Describe what the build depends on: the sources' digest, the versions of Python, NumPy and the ROS wheels."""
    sha = hashlib.sha256()
    files = sorted(p for p in SOURCE.rglob("*") if p.is_file()) + [FIXUPS, Path(__file__).resolve()]
    for path in files:
        sha.update(str(path.relative_to(REPO)).encode() + b"\0" + path.read_bytes() + b"\0")
    wheels = sorted(f"{d.metadata['Name']}=={d.version}" for d in metadata.distributions()
                    if _compiled_against((d.metadata["Name"] or "").lower().replace("_", "-")))
    try:
        numpy_version = metadata.version("numpy")
    except metadata.PackageNotFoundError:
        numpy_version = "none"
    return {"version": VERSION, "sources": sha.hexdigest(), "python": sys.version.split()[0],
            "numpy": numpy_version, "ros_wheels": hashlib.sha256("\n".join(wheels).encode()).hexdigest()}


def remove_install(venv: Path) -> None:
    site = site_packages(venv)
    for link in (site / PTH_NAME, site / LIBS_LINK_NAME):
        if link.is_symlink() or link.is_file():
            link.unlink()
    shutil.rmtree(venv / PREFIX_NAME, ignore_errors=True)


def installed_and_working(venv: Path) -> bool:
    """Our install exists, its stamp matches the inputs, and a fresh Python imports it and serialises a message."""
    stamp = venv / PREFIX_NAME / STAMP_NAME
    if not stamp.is_file() or json.loads(stamp.read_text()) != inputs_digest():
        return False
    result = run_python(PROBE)
    return result.returncode == 0 and Path(result.stdout.strip()).is_relative_to(venv / PREFIX_NAME)


def run_logged(command: list[str], log, env: dict[str, str], verbose: bool) -> None:
    log.write(f"$ {' '.join(command)}\n")
    log.flush()
    if verbose:
        print(f"$ {' '.join(command)}", flush=True)
        subprocess.run(command, env=env, check=True)
    else:
        subprocess.run(command, env=env, check=True, stdout=log, stderr=subprocess.STDOUT)


def build(venv: Path, build_dir: Path, jobs: int, verbose: bool) -> None:
    """Configure, build and install SOURCE with CMake into ``VENV/vision_msgs``, with the venv's wheels only."""
    cmake = shutil.which("cmake")
    if cmake is None:
        raise SystemExit("build_vision_msgs: cmake not found (needs cmake >= 3.8 and a C/C++ compiler)")
    prefix = venv / PREFIX_NAME
    # The venv is the only prefix: a sourced ROS install elsewhere must not leak into this build.
    env = python_env()
    env.pop("CMAKE_PREFIX_PATH", None)
    env["AMENT_PREFIX_PATH"] = str(venv)  # ament_index_get_resources() reads it: the typesupports, generators
    build_dir.mkdir(parents=True, exist_ok=True)
    log_path = build_dir / "build.log"
    steps = [
        ("configure", [cmake, "-S", str(SOURCE), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
                       "-DBUILD_TESTING=OFF", f"-DCMAKE_INSTALL_PREFIX={prefix}", f"-DCMAKE_PREFIX_PATH={venv}",
                       f"-DPython3_EXECUTABLE={sys.executable}", f"-DCMAKE_PROJECT_INCLUDE={FIXUPS}"]),
        ("build", [cmake, "--build", str(build_dir), "--parallel", str(jobs)]),
        ("install", [cmake, "--install", str(build_dir)]),
    ]
    with open(log_path, "w") as log:
        for name, command in steps:
            start = time.monotonic()
            try:
                run_logged(command, log, env, verbose)
            except subprocess.CalledProcessError as error:
                log.flush()
                if not verbose:
                    tail = log_path.read_text(errors="replace").splitlines()[-80:]
                    print("\n".join(tail), file=sys.stderr)
                raise SystemExit(f"build_vision_msgs: {name} failed (exit {error.returncode}); log: {log_path}")
            print(f"build_vision_msgs: {name} {time.monotonic() - start:.1f} s", flush=True)


def link_into_venv(venv: Path) -> None:
    """Write the .pth file and the ros_*.libs link (see the module docstring); remove the egg-info."""
    prefix = venv / PREFIX_NAME
    site = site_packages(venv)
    prefix_site = site_packages(prefix)
    if not (prefix_site / "vision_msgs" / "__init__.py").is_file():
        raise SystemExit(f"build_vision_msgs: the install has no Python package at {prefix_site}")
    for egg_info in prefix_site.glob("vision_msgs-*.egg-info"):
        shutil.rmtree(egg_info)
    (site / PTH_NAME).write_text(os.path.relpath(prefix_site, site) + "\n")  # site.py resolves it from site/
    (site / LIBS_LINK_NAME).symlink_to(os.path.relpath(prefix / "lib", site), target_is_directory=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel compile jobs")
    parser.add_argument("--force", action="store_true", help="rebuild even if up to date or importable")
    parser.add_argument("--keep-build", action="store_true", help="keep the CMake build folder")
    parser.add_argument("--verbose", action="store_true", help="show CMake's output (else: in build.log)")
    args = parser.parse_args(argv)

    venv = Path(sys.prefix)
    if sys.prefix == sys.base_prefix:
        raise SystemExit("build_vision_msgs: run it with the venv's Python (.venv/bin/python)")
    prefix = venv / PREFIX_NAME
    if not args.force and installed_and_working(venv):
        print(f"build_vision_msgs: vision_msgs {VERSION} in {prefix} is up to date")
        return 0
    remove_install(venv)
    found = run_python(IMPORT_CHECK)
    if not args.force and found.returncode == 0:
        print(f"build_vision_msgs: vision_msgs imports from {found.stdout.strip()}: nothing to build")
        return 0

    start = time.monotonic()
    build_dir = venv / f"{PREFIX_NAME}.build"
    shutil.rmtree(build_dir, ignore_errors=True)
    print(f"build_vision_msgs: building vision_msgs {VERSION} from {SOURCE.relative_to(REPO)} into {prefix} "
          f"({args.jobs} jobs; log in {build_dir / 'build.log'})", flush=True)
    build(venv, build_dir, args.jobs, args.verbose)
    link_into_venv(venv)
    probe = run_python(PROBE)
    if probe.returncode != 0:
        raise SystemExit(f"build_vision_msgs: the installed vision_msgs does not work:\n{probe.stderr}")
    (prefix / STAMP_NAME).write_text(json.dumps(inputs_digest(), indent=1) + "\n")
    if not args.keep_build:
        shutil.rmtree(build_dir)
    print(f"build_vision_msgs: vision_msgs {VERSION} installed in {prefix} ({time.monotonic() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
