"""Crash test with real processes (docs/reliability.md "How it is tested"): belief_server is
SIGKILLed in the middle of a detection stream, restarted on the same state file, and the whole
stream is resent; at the end every detection has been applied exactly once."""

from __future__ import annotations

import time

import numpy as np

from test.optional import need

need("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from msg_adapters.arrays import from_multiarray  # noqa: E402
from msg_adapters.detections import detection_msg  # noqa: E402
from search_planner.io.belief_file import read_state  # noqa: E402
from search_planner.model.cell_evidence import CellEvidence  # noqa: E402
from search_planner.model.fingerprint import model_fingerprint  # noqa: E402
from search_planner.model.likelihood import search_likelihood  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.nodes.common import DETECTION_QOS  # noqa: E402
from test.diagnostics_helpers import counters, until_counted  # noqa: E402
from test.processes import BIN, sigkill, start, stop  # noqa: E402
from test.ros_helpers import Probe, unique_namespace, wait_for  # noqa: E402

SMALL = load_scenario("small")
N = 600
KILL_POINTS = (150, 320, 480)  # messages of the (re)sent stream after which belief_server is killed


def stream(seed: int = 3) -> list[tuple[str, int, int, int]]:
    """(kind, stamp ns, cell, value): unique increasing stamps, random cells and valid values."""
    rng = np.random.default_rng(seed)
    kinds = rng.choice(["search", "environment"], N, p=[0.7, 0.3])
    cells = rng.integers(0, SMALL.n_cells, N)
    values = np.where(kinds == "search", rng.integers(0, 4, N), rng.integers(0, SMALL.n_env, N))
    return [(str(k), 1_000_000 * (i + 1), int(c), int(v)) for i, (k, c, v) in enumerate(zip(kinds, cells, values,
                                                                                            strict=True))]


def expected_evidence(detections) -> CellEvidence:
    """The core's evidence of each detection once, in stream order (per topic, as delivered)."""
    evidence = CellEvidence.empty(SMALL)
    search = [(c, v) for k, _, c, v in detections if k == "search"]
    env = [(c, v) for k, _, c, v in detections if k == "environment"]
    evidence.add_search(SMALL, np.array([c for c, _ in search]), np.array([v for _, v in search]))
    evidence.add_environment(SMALL, np.array([c for c, _ in env]), np.array([v for _, v in env]))
    return evidence


def test_sigkill_mid_stream_then_resend_applies_each_detection_once(ros, tmp_path):
    detections = stream()
    state_file = tmp_path / "belief.npz"
    ns = unique_namespace("crash")  # this test's server and probe only
    probe = ros.add(Probe(ros.context, namespace=ns))
    probe.listen(DiagnosticArray, "diagnostics", latched=False)
    beliefs = probe.listen(Float64MultiArray, "belief/objects")
    pubs = {k: probe.create_publisher(PointStamped, f"detections/{k}", DETECTION_QOS)
            for k in ("search", "environment")}
    msgs = [(k, detection_msg(SMALL, *divmod(c, SMALL.cols), v, Time(sec=s // 10**9, nanosec=s % 10**9)))
            for k, s, c, v in detections]
    log = open(tmp_path / "server.log", "w")  # noqa: SIM115 - closed at the end
    restored = []
    try:
        first = {kind: next(m for k, m in msgs if k == kind) for kind in pubs}
        for kill_at in (*KILL_POINTS, None):
            since = len(probe.received["diagnostics"])  # this server's reports only
            server = start(BIN / "belief_server", "scenario:=small", f"state_file:={state_file}", log=log,
                           namespace=ns)
            for kind, pub in pubs.items():  # both subscriptions live: a resent (or first) message is counted
                until_counted(probe, pub, first[kind], since)
            for i, (kind, msg) in enumerate(msgs):  # the whole stream, every time
                if i == kill_at:
                    removed = sigkill(server)
                    assert server.returncode == -9 and all("fastdds" in r for r in removed)
                    restored.append(int(read_state(state_file, model_fingerprint(SMALL))["counter.applied"]))
                    time.sleep(0.2)  # its last reports in flight arrive before the next server's
                    break
                pubs[kind].publish(msg)
                if i % 5 == 4:
                    time.sleep(0.005)  # a stream, not one burst: the kill falls between batches
        wait_for(lambda: counters(probe, since).get("applied") == N, timeout=30, what=f"{N} applied")
    finally:
        codes = stop([server])
        log.close()
    # the kills really cut the streams short: each restart found more of the stream saved, not all
    assert len(restored) == 3 and 0 < restored[0] <= restored[1] <= restored[2] < N, restored
    assert all(n <= k for k, n in zip(KILL_POINTS, restored, strict=True)), restored
    assert codes == [0], (tmp_path / "server.log").read_text()[-2000:]
    final = counters(probe)
    assert final["applied"] == N and final["dropped"] == 0
    expected = expected_evidence(detections)
    saved = read_state(state_file, model_fingerprint(SMALL))
    # Equal up to the rounding of a different summation (1e-12 relative); one detection applied twice
    # or not at all would move a cell's log-likelihood by |log P| >= 0.04 for this scenario.
    assert min_log_term() > 0.04
    np.testing.assert_allclose(saved["evidence.log_lik_z"], expected.log_lik_z, rtol=1e-12, atol=0)
    np.testing.assert_allclose(saved["evidence.log_lik_y"], expected.log_lik_y, rtol=1e-12, atol=0)
    _, objects = expected.beliefs(SMALL)
    wait_for(lambda: np.allclose(from_multiarray(beliefs[-1]).reshape(objects.shape), objects, rtol=1e-12, atol=0),
             what="the published belief to equal the core's posterior of each detection once")


def min_log_term() -> float:
    """The smallest |log P| one valid detection adds to a cell (search z = 0..3, every environment)."""
    z = search_likelihood(np.arange(4), SMALL.detection, SMALL.false_alarm, SMALL.max_count)
    return float(min(np.abs(np.log(z)).min(), np.abs(np.log(SMALL.env_sensor)).min()))
