"""Session-wide test environment: an isolated ROS graph per run and a small torch thread pool.

Runs at import, before any test module imports rclpy, so every node a test (or a child
process it starts) creates stays on this machine and on this run's domain.
"""

import os

# Keep DDS discovery on loopback: tests never talk to other hosts.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

# Parallel runs (two checkouts, CI beside a developer) must not see each other's nodes.
_DOMAIN_IDS = 100  # domains 1..100; 0 is the default every untouched ROS install uses
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % _DOMAIN_IDS))

try:
    import torch
except ImportError:  # the pure-geometry tests run without torch installed
    torch = None

if torch is not None:
    # The test machines have 2 cores; more threads only contend.
    torch.set_num_threads(2)


def kernels_line() -> str:
    """Which floating-point kernels this run uses: `make test-kernels` reruns the `numerics` tests under others."""
    parts = []
    if torch is not None:
        parts.append(f"torch CPU capability {torch.backends.cpu.get_cpu_capability()}")
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # NumPy < 2
        pass
    else:
        dispatched = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
        parts.append(f"numpy dispatch {' '.join(dispatched) or 'none (baseline only)'}")
    return "kernels: " + ", ".join(parts)


def pytest_report_header(config):
    return kernels_line()


def pytest_terminal_summary(terminalreporter):
    """The kernels again beside the counts (``-q`` hides the header)."""
    terminalreporter.write_line(kernels_line())
