"""Fuzz test (docs/reliability.md "How it is tested"): 100,000 random and malformed detections into
a running belief_server process. It never stops, counts every message exactly once as applied,
dropped or duplicate, and its belief is the core's posterior of the valid, first-seen ones, as
classified here independently of the node's code."""

from __future__ import annotations

import numpy as np

from test.optional import need

need("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Point, PointStamped  # noqa: E402
from std_msgs.msg import Float64MultiArray, Header  # noqa: E402

from msg_adapters.arrays import from_multiarray  # noqa: E402
from search_planner.model.cell_evidence import CellEvidence  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.common import DETECTION_QOS  # noqa: E402
from test.diagnostics_helpers import counted, counters, until_counted  # noqa: E402
from test.processes import BIN, start, stop  # noqa: E402
from test.ros_helpers import Probe, unique_namespace, wait_for  # noqa: E402

PAPER = load_scenario("paper")
N = 100_000
IN_FLIGHT = 500  # well below the detection QoS depth (1000): reliable delivery loses nothing
FAR_FUTURE = (2**31 - 1, 999_999_999)


def fuzz_stream(seed: int = 11):
    """(kind, sec, nanosec, frame, x, y, z) of N messages: valid ones, every kind of malformed one,
    stamps 0 and far in the future, and exact resends of earlier messages."""
    rng = np.random.default_rng(seed)
    s = PAPER
    width, height = s.cols * s.resolution, s.rows * s.resolution
    kind = np.where(rng.random(N) < 0.6, "search", "environment")
    frame = rng.choice(["map", "", "odom", "MAP", "map "], N, p=[0.86, 0.035, 0.035, 0.035, 0.035])
    # positions: cell centres, anywhere in the grid, outside lanes, far away, non-finite, huge
    col, row = rng.integers(0, s.cols, N), rng.integers(0, s.rows, N)
    x, y = (col + 0.5) * s.resolution, (row + 0.5) * s.resolution
    how = rng.choice(8, N, p=[0.70, 0.12, 0.04, 0.04, 0.03, 0.03, 0.02, 0.02])
    x = np.where(how == 1, rng.uniform(0, width, N), x)
    y = np.where(how == 1, rng.uniform(0, height, N), y)
    x = np.where(how == 2, rng.choice([-0.5, width + 0.5], N) * np.ones(N), x)     # outside lane cells
    y = np.where(how == 3, rng.uniform(-1e6, -1e-9, N), y)                         # negative, off the grid
    x = np.where(how == 4, np.nan, x)
    y = np.where(how == 5, rng.choice([np.inf, -np.inf], N), y)
    x = np.where(how == 6, rng.choice([1e300, -1e300, 1.7e308], N), x)
    x = np.where(how == 7, rng.choice([0.0, width, width - 1e-9], N), x)           # edges: in, out, in
    # values: valid counts / indices, negative, non-integral, non-finite, huge, out of range
    z = np.where(kind == "search", rng.integers(0, 6, N), rng.integers(0, s.n_env, N)).astype(float)
    bad = rng.choice(8, N, p=[0.72, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04, 0.04])
    z = np.where(bad == 1, -rng.integers(1, 5, N), z)
    z = np.where(bad == 2, z + 0.5, z)
    z = np.where(bad == 3, np.nan, z)
    z = np.where(bad == 4, rng.choice([np.inf, -np.inf], N), z)
    z = np.where(bad == 5, 1e300, z)
    z = np.where(bad == 6, np.where(kind == "search", rng.integers(6, 30, N), s.n_env + rng.integers(0, 3, N)), z)
    z = np.where(bad == 7, -0.0, z)  # negative zero: a valid 0
    # stamps: increasing and unique, zero, far future
    stamp = rng.choice(3, N, p=[0.9, 0.05, 0.05])
    ns = np.arange(N, dtype=np.int64) * 7_919_000 + 1_700_000_000 * 10**9
    sec = np.where(stamp == 0, ns // 10**9, np.where(stamp == 1, 0, FAR_FUTURE[0]))
    nsec = np.where(stamp == 0, ns % 10**9, np.where(stamp == 1, 0, FAR_FUTURE[1]))
    out = [(str(kind[i]), int(sec[i]), int(nsec[i]), str(frame[i]), float(x[i]), float(y[i]), float(z[i]))
           for i in range(N)]
    # exact resends of earlier messages (valid or not), 8 %
    for i in np.flatnonzero(rng.random(N) < 0.08):
        if i > 0:
            out[i] = out[int(rng.integers(0, i))]
    return out


def expected(stream):
    """Applied / dropped / duplicate counts and the evidence of the applied ones, from the spec of a
    valid detection (grid frame, finite, inside the grid, integral, in range) and its identity."""
    s = PAPER
    kind, sec, nsec, frame, x, y, z = (np.array(c) for c in zip(*stream, strict=True))
    with np.errstate(invalid="ignore", over="ignore"):
        c = np.floor((x - s.origin[0]) / s.resolution)
        r = np.floor((y - s.origin[1]) / s.resolution)
        valid = ((frame == s.frame_id) & np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
                 & (c >= 0) & (c < s.cols) & (r >= 0) & (r < s.rows) & (z == np.round(z))
                 & np.where(kind == "search", (z >= 0) & (z <= 10**6), (z >= 0) & (z < s.n_env)))
    seen, first = set(), np.zeros(len(stream), dtype=bool)
    for i in np.flatnonzero(valid):
        key = (kind[i], int(sec[i]) * 10**9 + int(nsec[i]), frame[i], x[i] + 0.0, y[i] + 0.0, z[i] + 0.0)
        if key not in seen:
            seen.add(key)
            first[i] = True
    cells = np.where(valid, r * s.cols + c, 0).astype(np.int64)
    evidence = CellEvidence.empty(s)
    search, env = first & (kind == "search"), first & (kind == "environment")
    evidence.add_search(s, cells[search], z[search].astype(np.int64))
    evidence.add_environment(s, cells[env], z[env].astype(np.int64))
    return {"applied": int(first.sum()), "dropped": int((~valid).sum()),
            "duplicates": int((valid & ~first).sum())}, evidence


def message(kind, sec, nsec, frame, x, y, z) -> PointStamped:
    return PointStamped(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=frame), point=Point(x=x, y=y, z=z))


def test_fuzzed_detections_are_all_counted_and_only_valid_ones_applied_once(ros, tmp_path):
    stream = fuzz_stream()
    want, evidence = expected(stream)
    # the stream exercises every outcome in quantity
    assert min(want.values()) > 5_000 and sum(want.values()) == N
    ns = unique_namespace("fuzz")  # this test's server and probe only
    probe = ros.add(Probe(ros.context, namespace=ns))
    probe.listen(DiagnosticArray, "diagnostics", latched=False)
    beliefs = probe.listen(Float64MultiArray, "belief/objects")
    env_beliefs = probe.listen(Float64MultiArray, "belief/environment")
    pubs = {k: probe.create_publisher(PointStamped, f"detections/{k}", DETECTION_QOS)
            for k in ("search", "environment")}
    # a window larger than the stream: nothing is evicted, so duplicates are exactly the resends
    log = open(tmp_path / "server.log", "w")  # noqa: SIM115 - closed below
    server = start(BIN / "belief_server", "scenario:=paper", "dedup_window:=200000", log=log, namespace=ns)
    try:
        msgs = [message(*m) for m in stream]
        # readiness: an invalid message on each topic is counted (then subtracted from the totals)
        probes = {k: message(k, 0, 0, "not-the-grid", 0.0, 0.0, 0.0) for k in pubs}
        for k, pub in pubs.items():
            until_counted(probe, pub, probes[k], 0)
        base = counters(probe)
        offset = counted(probe)
        for i, (m, msg) in enumerate(zip(stream, msgs, strict=True)):
            pubs[m[0]].publish(msg)
            if i % 100 == 99 and i + 1 - (counted(probe) - offset) > IN_FLIGHT:
                wait_for(lambda n=i + 1: n - (counted(probe) - offset) <= IN_FLIGHT // 2, timeout=30,
                         what="belief_server to catch up")
        wait_for(lambda: counted(probe) - offset == N, timeout=60, what=f"all {N} messages counted")
        assert server.poll() is None  # never stopped
        got = {k: v - base[k] for k, v in counters(probe).items()}
        assert (got["applied"], got["dropped"], got["duplicates"]) == (
            want["applied"], want["dropped"], want["duplicates"]), (got, want)
        assert got["stale"] == 0
        env, objects = evidence.beliefs(PAPER)
        wait_for(lambda: np.allclose(from_multiarray(beliefs[-1]).reshape(objects.shape), objects, rtol=1e-9,
                                     atol=1e-12), what="the belief of the valid first-seen detections")
        np.testing.assert_allclose(from_multiarray(env_beliefs[-1]).reshape(env.shape), env, rtol=1e-9, atol=1e-12)
    finally:
        codes = stop([server])
        log.close()
    assert codes == [0], (tmp_path / "server.log").read_text()[-2000:]
