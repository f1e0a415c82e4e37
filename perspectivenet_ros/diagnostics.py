"""The detector's health figures and their ``diagnostic_msgs/DiagnosticArray``.

:class:`DetectorStats` is plain Python (thread-safe counters, rolling timings and rates),
filled by the node's callbacks and worker; :func:`diagnostic_array` turns a snapshot
into the message published on ``/diagnostics``.
"""
from __future__ import annotations

import threading
import time
from collections import Counter, deque

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

#: Timings and arrival times kept for medians and rates.
WINDOW = 64
#: Dropped frames per processed frame above which the status is WARN.
DROP_WARN_RATIO = 10.0


def _rate(times: deque) -> float:
    if len(times) < 2 or times[-1] <= times[0]:
        return 0.0
    return (len(times) - 1) / (times[-1] - times[0])


def _median(values: deque) -> float:
    if not values:
        return 0.0
    ordered = sorted(values)
    return float(ordered[len(ordered) // 2])


class DetectorStats:
    """Counters and rolling windows; every method may be called from any thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.received = 0
        self.processed = 0
        self.dropped = 0
        self.detections = 0
        self.overlays = 0
        self.damaged = 0  # compressed frames the codec reported damaged (skipped or used)
        self.non_finite = 0  # detections dropped for a non-finite number
        self.reports_failed = 0  # failures while reporting a failed frame (the log call itself raised)
        self.skipped: Counter[str] = Counter()
        self._in_times: deque[float] = deque(maxlen=WINDOW)
        self._out_times: deque[float] = deque(maxlen=WINDOW)
        self._inference_ms: deque[float] = deque(maxlen=WINDOW)
        self._latency_ms: deque[float] = deque(maxlen=WINDOW)
        self._processing_ms: deque[float] = deque(maxlen=WINDOW)
        #: (image stamp ns, Predictor s, receipt→publish s, worker CPU s outside the Predictor) of
        #: the last frames, for benchmarks.
        self.recent: deque[tuple[int | None, float, float, float]] = deque(maxlen=WINDOW)

    def frame_received(self, replaced_unprocessed: bool) -> None:
        """An image arrived; ``replaced_unprocessed``: it overwrote one never processed (a drop)."""
        with self._lock:
            self.received += 1
            self.dropped += int(replaced_unprocessed)
            self._in_times.append(time.monotonic())

    def frame_skipped(self, kind: str) -> None:
        """A frame was not processed because of bad input of ``kind`` (e.g. ``bad_encoding``)."""
        with self._lock:
            self.skipped[kind] += 1

    def frame_damaged(self) -> None:
        """The codec reported a compressed frame damaged (whether it was then skipped or used)."""
        with self._lock:
            self.damaged += 1

    def detections_dropped_non_finite(self, n: int) -> None:
        """``n`` detections of a frame had a non-finite number and were not published."""
        with self._lock:
            self.non_finite += int(n)

    def report_failed(self) -> None:
        """Reporting a failed frame failed too (e.g. the log call raised); counted, never raised."""
        with self._lock:
            self.reports_failed += 1

    def frame_done(self, inference_s: float, processing_s: float, latency_s: float, detections: int,
                   overlay: bool = False, stamp_ns: int | None = None, glue_cpu_s: float = 0.0) -> None:
        """A frame was published: Predictor time, receipt→publish time, stamp→publish time, and the
        worker's CPU time outside the Predictor.
        """
        with self._lock:
            self.recent.append((stamp_ns, inference_s, processing_s, glue_cpu_s))
            self.processed += 1
            self.overlays += int(overlay)
            self.detections += detections
            self._out_times.append(time.monotonic())
            self._inference_ms.append(1e3 * inference_s)
            self._processing_ms.append(1e3 * processing_s)
            self._latency_ms.append(1e3 * latency_s)

    def snapshot(self) -> dict[str, float | int | dict[str, int]]:
        """All figures at once (rates in Hz, times in ms, medians over the last frames)."""
        with self._lock:
            return {
                "frames_received": self.received, "frames_processed": self.processed,
                "frames_dropped": self.dropped, "detections": self.detections, "overlays": self.overlays,
                "frames_damaged": self.damaged, "detections_non_finite": self.non_finite,
                "reports_failed": self.reports_failed,
                "frames_skipped": dict(self.skipped), "input_rate_hz": _rate(self._in_times),
                "output_rate_hz": _rate(self._out_times), "inference_ms": _median(self._inference_ms),
                "processing_ms": _median(self._processing_ms), "latency_ms": _median(self._latency_ms),
            }


def diagnostic_array(stats: dict, *, name: str, hardware_id: str, model: str, device: str, stamp) -> DiagnosticArray:
    """One DiagnosticStatus named ``name`` with every figure of ``stats`` as a KeyValue."""
    skipped = stats["frames_skipped"]
    values = [KeyValue(key="model", value=model), KeyValue(key="device", value=device)]
    for key in ("inference_ms", "processing_ms", "latency_ms", "input_rate_hz", "output_rate_hz"):
        values.append(KeyValue(key=key, value=f"{stats[key]:.3f}"))
    for key in ("frames_received", "frames_processed", "frames_dropped", "detections", "overlays", "frames_damaged",
                "detections_non_finite", "reports_failed"):
        values.append(KeyValue(key=key, value=str(stats[key])))
    values.append(KeyValue(key="frames_skipped", value=str(sum(skipped.values()))))
    values.extend(KeyValue(key=f"skipped_{kind}", value=str(count)) for kind, count in sorted(skipped.items()))
    level, message = DiagnosticStatus.OK, "running"
    if stats["frames_received"] == 0:
        level, message = DiagnosticStatus.WARN, "no images received"
    elif stats["frames_processed"] == 0 and skipped:
        level, message = DiagnosticStatus.WARN, f"every frame skipped: {', '.join(sorted(skipped))}"
    elif stats["frames_dropped"] > DROP_WARN_RATIO * max(1, stats["frames_processed"]):
        level, message = DiagnosticStatus.WARN, "inference much slower than the input: frames dropped"
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id, values=values)
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array
