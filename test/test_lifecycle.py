"""The managed nodes as real processes with ``autostart:=false``, driven through every transition by
``<node>/change_state`` as a lifecycle manager does: nothing is published while inactive, services
answer ``success: false``, cleanup removes the node's topics and services, shutdown ends the process
(docs/ros.md "Managed nodes")."""

import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from test.optional import need

need("rclpy")

from geometry_msgs.msg import PointStamped  # noqa: E402
from lifecycle_msgs.msg import State, Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from msg_adapters.arrays import from_multiarray  # noqa: E402
from msg_adapters.detections import detection_msg  # noqa: E402
from msg_adapters.paths import measured_cells, waypoints_to_path  # noqa: E402
from search_planner.io.belief_file import StateFileError, StateLock  # noqa: E402
from search_planner.model.belief import BeliefState  # noqa: E402
from search_planner.model.scenario import load_scenario  # noqa: E402
from search_planner.planning.planner import Planner  # noqa: E402
from test.processes import BIN, start, stop  # noqa: E402
from test.ros_helpers import Probe, wait_for  # noqa: E402

SMALL = load_scenario("small")
QUIET = 1.0  # seconds in which an inactive node must publish nothing


def change(probe: Probe, node: str, transition: int) -> bool:
    """``transition`` by ``node``'s change_state service (a planner's configure may compile its kernels)."""
    return probe.call(ChangeState, f"{node}/change_state",
                      ChangeState.Request(transition=Transition(id=transition)), timeout=60).success


def state(probe: Probe, node: str, timeout: float = 20.0) -> int:
    return probe.call(GetState, f"{node}/get_state", timeout=timeout).current_state.id


@contextmanager
def managed(ros, node: str, *params: str) -> Iterator[Probe]:
    """``node`` started as a process with ``autostart:=false`` and a probe to drive it; the process
    must have ended by itself (exit 0) after the block's shutdown transition."""
    process = start(BIN / node, "scenario:=small", "autostart:=false", *params)
    try:
        probe = ros.add(Probe(ros.context))
        for attempt in range(6):  # until discovery is complete both ways: a reply sent before is lost
            try:
                assert state(probe, node, timeout=5.0) == State.PRIMARY_STATE_UNCONFIGURED
                break
            except AssertionError:
                if attempt == 5:
                    raise
        yield probe
        assert process.wait(timeout=10) == 0  # finalized: the executable ends by itself
    finally:
        stop([process])


def held(state_file) -> bool:
    """Whether another process holds ``state_file``'s lock."""
    try:
        StateLock(state_file).release()
    except StateFileError:
        return True
    return False


def test_belief_server_through_every_transition(ros, tmp_path):
    state_file = tmp_path / "belief.npz"
    with managed(ros, "belief_server", f"state_file:={state_file}") as probe:
        beliefs = probe.listen(Float64MultiArray, "belief/objects")
        assert state(probe, "belief_server") == State.PRIMARY_STATE_UNCONFIGURED
        assert probe.count_publishers("belief/objects") == 0  # configure makes the publishers

        assert change(probe, "belief_server", Transition.TRANSITION_CONFIGURE)
        assert state(probe, "belief_server") == State.PRIMARY_STATE_INACTIVE
        assert held(state_file)  # configure took the state file
        wait_for(lambda: probe.count_publishers("belief/objects") == 1 and probe.count_services("belief/reset") == 1,
                 what="belief_server's publishers and services")
        reset = probe.call(Trigger, "belief/reset")
        assert not reset.success and "inactive" in reset.message
        time.sleep(QUIET)
        assert beliefs == []  # configured, not active: no belief yet

        assert change(probe, "belief_server", Transition.TRANSITION_ACTIVATE)
        wait_for(lambda: beliefs, what="the prior on activation")
        np.testing.assert_allclose(from_multiarray(beliefs[-1]).reshape(-1, 2), BeliefState(SMALL).objects(),
                                   atol=1e-12)
        assert probe.call(Trigger, "belief/reset").success

        assert change(probe, "belief_server", Transition.TRANSITION_DEACTIVATE)
        assert state(probe, "belief_server") == State.PRIMARY_STATE_INACTIVE
        seen = len(beliefs)
        wait_for(lambda: probe.count_subscribers("detections/search") == 1, what="the detection subscription")
        probe.publish(PointStamped, "detections/search", detection_msg(SMALL, 0, 2, 3))
        time.sleep(QUIET)
        assert len(beliefs) == seen  # taken in, not published while inactive
        assert not probe.call(Trigger, "belief/reset").success

        assert change(probe, "belief_server", Transition.TRANSITION_ACTIVATE)
        core = BeliefState(SMALL)
        core.apply("search", 2, 3)
        wait_for(lambda: len(beliefs) > seen, what="the belief on re-activation")
        np.testing.assert_allclose(from_multiarray(beliefs[-1]).reshape(-1, 2), core.objects(), atol=1e-12)

        assert change(probe, "belief_server", Transition.TRANSITION_DEACTIVATE)
        assert change(probe, "belief_server", Transition.TRANSITION_CLEANUP)
        assert state(probe, "belief_server") == State.PRIMARY_STATE_UNCONFIGURED
        wait_for(lambda: probe.count_publishers("belief/objects") == 0
                 and probe.count_subscribers("detections/search") == 0, what="cleanup to remove the topics")
        wait_for(lambda: probe.count_services("belief/reset") == 0, what="cleanup to remove the services")
        assert not held(state_file)  # released, with the final state written: the one detection
        saved = BeliefState(SMALL)
        saved.load(state_file)
        assert saved.counters.applied == 1
        np.testing.assert_allclose(saved.objects(), core.objects(), atol=1e-12)

        assert change(probe, "belief_server", Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)


def test_planner_plans_and_publishes_only_while_active(ros):
    with managed(ros, "search_planner") as probe:
        paths = probe.listen(PathMsg, "search/path")
        assert change(probe, "search_planner", Transition.TRANSITION_CONFIGURE)
        answer = probe.call(Trigger, "search/plan", timeout=20)
        assert not answer.success and "inactive" in answer.message

        assert change(probe, "search_planner", Transition.TRANSITION_ACTIVATE)
        assert probe.call(Trigger, "search/plan", timeout=20).success
        wait_for(lambda: paths, what="the path")
        assert measured_cells(paths[-1], SMALL) == Planner(SMALL).plan("search", "proposed").measured

        assert change(probe, "search_planner", Transition.TRANSITION_DEACTIVATE)
        seen = len(paths)
        assert not probe.call(Trigger, "search/plan", timeout=20).success
        time.sleep(QUIET)
        assert len(paths) == seen

        assert change(probe, "search_planner", Transition.TRANSITION_INACTIVE_SHUTDOWN)


def test_simulated_sensor_flies_only_while_active(ros):
    with managed(ros, "simulated_sensor") as probe:
        heard = probe.listen(PointStamped, "detections/search", latched=False)
        plan = Planner(SMALL).plan("search", "proposed")
        path = waypoints_to_path(plan.lanes.waypoints(plan.plan, SMALL), SMALL.frame_id)
        probe.publish(PathMsg, "search/path", path, latched=True)
        assert change(probe, "simulated_sensor", Transition.TRANSITION_CONFIGURE)
        wait_for(lambda: probe.count_subscribers("detections/search") == 1
                 and probe.count_publishers("detections/search") == 1, what="the sensor's publisher")
        time.sleep(QUIET)
        assert heard == []  # inactive: the latched path is not flown

        assert change(probe, "simulated_sensor", Transition.TRANSITION_ACTIVATE)  # takes up the latched path
        wait_for(lambda: len(heard) == len(plan.measured), what="one detection per measured cell")

        assert change(probe, "simulated_sensor", Transition.TRANSITION_ACTIVE_SHUTDOWN)
