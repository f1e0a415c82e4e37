"""Raw frames between two processes at sensor-data QoS: how many arrive, per Fast DDS set-up.

Prints one JSON object: for each set-up, frames received of ``--frames`` sent at ``--rate`` Hz by
a publisher process to a subscriber process (both ``qos_profile_sensor_data``, best effort),
640×480 rgb8 and, for the defaults and the shipped profile, 1920×1080. The set-ups are the
table of docs/ros.md ("Raw frames between processes"): the defaults, shared memory only and UDP only
(``FASTDDS_BUILTIN_TRANSPORTS``), a 16 MB shared-memory segment in one process only (the
subscriber's, then the publisher's), and the shipped ``fastdds_large_frames.xml`` in both.

    .venv/bin/python bench/bench_transport.py [--frames 20] [--rate 5]
"""
from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from perspectivenet_ros.dds import PROFILE_VARIABLE, PROFILE_VARIABLE_V3, profile_path

TOPIC = "bench_transport_frames"


def publish(frames: int, rate: float, width: int, height: int) -> None:
    import array

    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node("bench_transport_pub")
    pub = node.create_publisher(Image, TOPIC, qos_profile_sensor_data)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    data = array.array("B", bytes(width * height * 3))
    for k in range(frames):
        msg = Image(height=height, width=width, encoding="rgb8", step=3 * width, data=data)
        msg.header.stamp.sec = k
        pub.publish(msg)
        time.sleep(1.0 / rate)
    time.sleep(1.0)
    rclpy.try_shutdown()


def subscribe(seconds: float) -> None:
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    rclpy.init()
    node = rclpy.create_node("bench_transport_sub")
    got: set[int] = set()
    node.create_subscription(Image, TOPIC, lambda m: got.add(m.header.stamp.sec), qos_profile_sensor_data)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps(sorted(got)))
    rclpy.try_shutdown()


def _env(extra: dict[str, str]) -> dict[str, str]:
    ours = (PROFILE_VARIABLE, PROFILE_VARIABLE_V3, "FASTDDS_BUILTIN_TRANSPORTS")
    env = {k: v for k, v in os.environ.items() if k not in ours}
    if "LD_LIBRARY_PATH" not in env:
        env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)  # let the child bootstrap its own library path
    return {**env, **extra}


def trial(frames: int, rate: float, size: tuple[int, int], sub_env: dict, pub_env: dict) -> int:
    """Frames the subscriber received, both processes on a ROS_DOMAIN_ID of their own."""
    domain = {"ROS_DOMAIN_ID": str(random.randint(100, 200)), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    me = [sys.executable, str(Path(__file__).resolve())]
    sub = subprocess.Popen(me + ["--role", "sub", "--seconds", str(frames / rate + 10)],
                           env=_env({**domain, **sub_env}), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                           text=True)
    subprocess.run(me + ["--role", "pub", "--frames", str(frames), "--rate", str(rate), "--size", "%dx%d" % size],
                   env=_env({**domain, **pub_env}), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    out, _ = sub.communicate(timeout=frames / rate + 60)
    return len(json.loads(out.strip().splitlines()[-1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--rate", type=float, default=5.0)
    parser.add_argument("--role", choices=("bench", "pub", "sub"), default="bench", help=argparse.SUPPRESS)
    parser.add_argument("--seconds", type=float, default=0.0, help=argparse.SUPPRESS)
    parser.add_argument("--size", default="640x480", help=argparse.SUPPRESS)
    parser.add_argument("--smoke", action="store_true", help="two set-ups at 640x480 only (does it run?)")
    args = parser.parse_args()
    if args.role == "pub":
        return publish(args.frames, args.rate, *(int(v) for v in args.size.split("x")))
    if args.role == "sub":
        return subscribe(args.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        small = Path(tmp) / "shm_16mb.xml"  # the shipped profile with a 16 MB segment
        small.write_text(profile_path().read_text().replace("<segment_size>67108864<", "<segment_size>16777216<"))
        shipped, sixteen = {PROFILE_VARIABLE: str(profile_path())}, {PROFILE_VARIABLE: str(small)}
        vga, hd = (640, 480), (1920, 1080)
        shm, udp = {"FASTDDS_BUILTIN_TRANSPORTS": "SHM"}, {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
        setups = [("defaults", vga, {}, {}), ("defaults", hd, {}, {}),
                  ("shared memory only", vga, shm, shm), ("UDP only", vga, udp, udp),
                  ("16 MB segment, subscriber only", vga, sixteen, {}),
                  ("16 MB segment, publisher only", vga, {}, sixteen),
                  ("shipped profile in both", vga, shipped, shipped), ("shipped profile in both", hd, shipped, shipped)]
        if args.smoke:
            setups = [s for s in setups if s[1] == vga and s[0] in ("defaults", "shipped profile in both")]
        report = {"frames_sent": args.frames, "rate_hz": args.rate, "received": {}}
        for name, size, sub_env, pub_env in setups:
            report["received"][f"{name}, {size[0]}x{size[1]}"] = trial(args.frames, args.rate, size, sub_env, pub_env)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
