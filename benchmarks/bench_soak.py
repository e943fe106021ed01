"""Soak (issue 13): belief_server in its own process, with a state file, fed 1,000 detections/s
for ``--minutes`` (default 10) while it publishes the belief and saves the state after each batch.

The sender's writer history is ``--sender-qos``: ``inbox`` (default; ``INBOX_QOS``, 20,000 deep,
as deep as the server's own queue, as docs/reliability.md "Senders" advises) or ``standard``
(``DETECTION_QOS``, 1,000 deep).

Targets: none lost (applied == sent; every detection is valid and unique), resident memory growth
<= 20 MB over the run. Baseline, measured in the same run: the server's resident memory right after
its start, and the offered rate. Writes ``out/bench/soak.csv`` and ``out/bench/soak.png`` (memory
and backlog over time).
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 101)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(ROOT / "config" / "fastdds_fast_discovery.xml"))

import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

from msg_adapters.detections import detection_msg  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.belief_server import INBOX_QOS  # noqa: E402
from search_planner.nodes.common import DETECTION_QOS, RCLError, wait_until  # noqa: E402

from .timing import table  # noqa: E402

BIN = Path(sys.executable).parent
RATE = 1000  # detections per second
BATCH = 20  # detections per send (every 20 ms)
GROWTH_LIMIT_MB = 20.0
OUT = ROOT / "out" / "bench"
SENDER_QOS = {"inbox": INBOX_QOS, "standard": DETECTION_QOS}  # --sender-qos


class Feeder(Node):
    """Publishes detections and follows belief_server's counters."""

    def __init__(self, qos: QoSProfile) -> None:
        super().__init__("soak_feeder")
        self.counters: dict[str, int] = {}
        # with the inbox QoS, a writer history as deep as the server's queue: a sample the transport
        # dropped while the server was starved of CPU can still be repaired (docs/reliability.md "Senders")
        self.pubs = {k: self.create_publisher(PointStamped, f"detections/{k}", qos)
                     for k in ("search", "environment")}
        self.create_subscription(DiagnosticArray, "diagnostics", self._on_diag, 10)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        self.counters = {kv.key: int(kv.value) for kv in msg.status[0].values}

    def counted(self) -> int:
        c = self.counters
        return c.get("applied", 0) + c.get("dropped", 0) + c.get("duplicates", 0)


def rss_mb(pid: int) -> float:
    """Resident memory of a process and its descendants (MB)."""
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f"/proc/{p}/status") as f:
                total += next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
            with open(f"/proc/{p}/task/{p}/children") as f:
                todo += [int(c) for c in f.read().split()]
        except (OSError, StopIteration):
            pass
    return total / 1024


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks soak", description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="how long to feed (default 10)")
    parser.add_argument("--sender-qos", choices=sorted(SENDER_QOS), default="inbox",
                        help="the feeder's writer history: inbox (INBOX_QOS, 20,000 deep; default) or standard "
                             "(DETECTION_QOS, 1,000 deep)")
    args = parser.parse_args(argv)
    qos = SENDER_QOS[args.sender_qos]
    scenario = load_scenario("paper")
    rclpy.init()
    feeder = Feeder(qos)
    executor = SingleThreadedExecutor()
    executor.add_node(feeder)
    threading.Thread(target=executor.spin, daemon=True).start()
    workdir = Path(tempfile.mkdtemp(prefix="soak-"))
    server = subprocess.Popen([str(BIN / "belief_server"), "--ros-args", "-p", "scenario:=paper", "-p",
                               f"state_file:={workdir / 'belief.npz'}"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rng = np.random.default_rng(0)
    samples: list[tuple[float, float, int]] = []  # (seconds, RSS MB, backlog = sent - counted)
    sent = refused = 0
    try:
        # readiness: the server counts an (invalid) message on each topic
        for pub in feeder.pubs.values():
            seen = feeder.counted()
            wait_until(lambda p=pub, s=seen: p.publish(detection_msg(scenario, -5, -5, 0)) or
                       wait_until(lambda s=s: feeder.counted() > s, 0.1), 30)
        offset = feeder.counted()
        base_rss = rss_mb(server.pid)
        start = time.monotonic()
        duration = args.minutes * 60
        next_sample, batch_index = start, 0
        progress = sys.stdout.isatty()
        while (now := time.monotonic()) - start < duration:
            due = start + batch_index * BATCH / RATE
            if now < due:
                time.sleep(due - now)
            stamp_ns = time.time_ns()
            for j in range(BATCH):
                kind = "environment" if rng.random() < 0.2 else "search"
                cell = int(rng.integers(0, scenario.n_cells))
                value = int(rng.integers(0, scenario.n_env)) if kind == "environment" else int(rng.integers(0, 4))
                ns = stamp_ns + j
                msg = detection_msg(scenario, *divmod(cell, scenario.cols), value,
                                    Time(sec=ns // 10**9, nanosec=ns % 10**9))
                while True:  # a full writer history (the server is behind): wait and send again
                    try:
                        feeder.pubs[kind].publish(msg)
                        break
                    except RCLError:
                        refused += 1
                        time.sleep(0.005)
            sent += BATCH
            batch_index += 1
            if now >= next_sample:
                samples.append((now - start, rss_mb(server.pid), sent - (feeder.counted() - offset)))
                next_sample += 5.0
                if progress:
                    print(f"\rsoak: {now - start:6.0f} s / {duration:.0f} s, RSS {samples[-1][1]:.1f} MB, "
                          f"backlog {samples[-1][2]}", end="", flush=True)
        elapsed = time.monotonic() - start
        wait_until(lambda: feeder.counted() - offset >= sent, 30.0)
        samples.append((time.monotonic() - start, rss_mb(server.pid), sent - (feeder.counted() - offset)))
        if progress:
            print()
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
        executor.shutdown()
        feeder.destroy_node()
        rclpy.try_shutdown()
    c = feeder.counters
    applied = c.get("applied", 0)  # the readiness messages were dropped, not applied
    lost = sent - applied
    end_rss = samples[-1][1]
    peak_rss = max(s[1] for s in samples)
    growth = peak_rss - base_rss
    rows = [
        ["detections sent", f"{sent:,} in {elapsed:.0f} s", f"{sent / elapsed:,.0f}/s offered, {refused:,} "
         "publish calls refused (writer full) and retried",
         f"{RATE:,}/s", f"{sent / elapsed / RATE:.2f}x", "-"],
        ["applied / lost / duplicates", f"{applied:,} / {lost:,} / {c.get('duplicates', 0):,}",
         f"max backlog {max(s[2] for s in samples):,}", "0 lost", "-", "yes" if lost == 0 else "NO"],
        ["resident memory (server)", f"start {base_rss:.1f} MB, end {end_rss:.1f} MB, peak {peak_rss:.1f} MB",
         f"growth {growth:+.1f} MB", f"<= {GROWTH_LIMIT_MB:.0f} MB", f"{growth / GROWTH_LIMIT_MB:.2f}x of limit",
         "yes" if growth <= GROWTH_LIMIT_MB else "NO"],
    ]
    print(table(f"benchmark: soak, belief_server with a state file, {args.minutes:g} min at {RATE:,} det/s, "
                f"sender QoS {args.sender_qos} (writer history {qos.depth:,}) (issue 13)",
                ["quantity", "measured", "detail", "target", "ratio", "met"], rows))
    _write_outputs(samples, base_rss)


def _write_outputs(samples: list[tuple[float, float, int]], base_rss: float) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / "soak.csv", "w") as f:
        f.write("seconds,rss_mb,backlog\n")
        f.writelines(f"{t:.1f},{m:.2f},{b}\n" for t, m, b in samples)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([s[0] for s in samples]) / 60
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    ax1.plot(t, [s[1] for s in samples])
    ax1.axhline(base_rss + GROWTH_LIMIT_MB, color="r", ls="--", label="start + 20 MB")
    ax1.set_ylabel("belief_server RSS (MB)")
    ax1.legend()
    ax2.plot(t, [s[2] for s in samples])
    ax2.set_ylabel("backlog (sent - counted)")
    ax2.set_xlabel("minutes")
    fig.suptitle("Soak: 1,000 detections/s into belief_server")
    fig.tight_layout()
    fig.savefig(OUT / "soak.png", dpi=100)
    print(f"wrote {OUT / 'soak.csv'} and {OUT / 'soak.png'}")
