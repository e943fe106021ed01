"""Planners ignore malformed beliefs, evidence and poses (docs/reliability.md "Diagnostics"): a
throttled warning, a counter on diagnostics, no re-plan, and the last good path stays published."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from test.optional import need

need("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Point, Pose, PoseStamped  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64MultiArray, Header  # noqa: E402

from msg_adapters.arrays import to_multiarray  # noqa: E402
from msg_adapters.beliefs import environment_belief_from_multiarray  # noqa: E402
from msg_adapters.evidence import evidence_from_multiarray, evidence_to_multiarray  # noqa: E402
from msg_adapters.paths import measured_cells, pose_cell  # noqa: E402
from search_planner.model.belief import DetectionError, locate_detection  # noqa: E402
from search_planner.model.cell_evidence import CellEvidence  # noqa: E402
from search_planner.model.scenario import load_scenario, parse_scenario, scenario_text  # noqa: E402
from search_planner.nodes.common import POSE_QOS, wait_until  # noqa: E402
from search_planner.nodes.planners import CharacterizationPlanner, SearchPlanner  # noqa: E402
from search_planner.planning.planner import Planner  # noqa: E402
from test.ros_helpers import Probe, wait_for  # noqa: E402

SMALL = load_scenario("small")


def belief_msg(values: np.ndarray, labels=("rows", "cols", "environments")) -> Float64MultiArray:
    return to_multiarray(values, labels)


def pose(x: float, y: float, frame: str = "map") -> PoseStamped:
    return PoseStamped(header=Header(frame_id=frame), pose=Pose(position=Point(x=x, y=y)))


def good_belief(seed: int = 5) -> np.ndarray:
    return np.random.default_rng(seed).dirichlet([1.0, 1.0], SMALL.n_cells).reshape(SMALL.rows, SMALL.cols, 2)


def malformed_beliefs() -> list[Float64MultiArray]:
    b = good_belief(6)
    nan, negative, unnormalised = b.copy(), b.copy(), b.copy()
    nan[1, 2, 0] = np.nan
    negative[0, 0] = [-0.2, 1.2]
    unnormalised[2, 3] = [0.5, 0.6]
    bad_layout = belief_msg(b)
    bad_layout.layout.dim[0].size = 4  # layout does not fit the data
    return [belief_msg(b[:, :3]), belief_msg(nan), belief_msg(negative), belief_msg(unnormalised), bad_layout,
            belief_msg(b.reshape(SMALL.rows, -1), ("rows", "flat"))]


def malformed_evidence() -> list[Float64MultiArray]:
    """Eight ``belief/evidence`` messages the planners must ignore: NaN, a positive log-likelihood, a
    short array, and negative, fractional, infinite and too large (above 2^53, 1e300 beyond int64)
    visit counts."""
    good = evidence_to_multiarray(SMALL, CellEvidence.empty(SMALL))
    stats = np.array(good.data).reshape(SMALL.rows, SMALL.cols, -1)
    m, x = SMALL.n_env, SMALL.max_count + 1
    counts = m * x + m  # index of the search visit count
    changes = [(0, 0, 0, np.nan), (1, 1, 1, 0.5), (2, 3, counts, -1.0), (0, 2, counts + 1, 0.5),
               (1, 0, counts, np.inf), (0, 1, counts, 2.0**60), (2, 2, counts + 1, 1e300)]
    out = []
    for r, c, k, value in changes:
        bad = stats.copy()
        bad[r, c, k] = value
        out.append(to_multiarray(bad, ("rows", "cols", "statistics")))
    out.append(to_multiarray(stats[:, :, :-1], ("rows", "cols", "statistics")))  # one statistic short
    return out


@pytest.mark.parametrize("index", range(8))
def test_malformed_evidence_is_refused(index):
    with pytest.raises(ValueError, match="shape|log-likelihoods|visit counts"):
        evidence_from_multiarray(malformed_evidence()[index], SMALL)


@pytest.mark.parametrize("index", range(6))
def test_validation_names_what_is_wrong(index):
    with pytest.raises(ValueError, match="shape|probabilities|sums to|layout"):
        environment_belief_from_multiarray(malformed_beliefs()[index], SMALL)


def test_a_pose_too_far_for_a_cell_index_is_refused():
    fine = parse_scenario({**yaml.safe_load(scenario_text("small")),
                           "grid": {"rows": 3, "cols": 4, "resolution": 0.1}})
    with pytest.raises(ValueError, match="far off the grid"):
        pose_cell(pose(1.7e308, 0.0), fine)  # 1.7e308 / 0.1 overflows to inf
    with pytest.raises(DetectionError, match="outside the grid"):
        locate_detection(fine, "map", 1.7e308, 0.0, 1.0)


VEHICLES = {"search": (SearchPlanner, {}),
            "characterization": (CharacterizationPlanner, {"exact": False, "seed": SMALL.seed})}


@pytest.mark.parametrize("vehicle", list(VEHICLES))
def test_malformed_beliefs_evidence_and_poses_are_ignored_and_counted(ros, vehicle):
    node, options = VEHICLES[vehicle]
    planner = ros.add(node(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="small"), Parameter("replan_on_update", value=True),
        Parameter("plan_on_start", value=True)]))
    probe = ros.add(Probe(ros.context))
    paths = probe.listen(Path, f"{vehicle}/path")
    diagnostics = probe.listen(DiagnosticArray, "diagnostics", latched=False)
    good = good_belief()
    probe.publish(Float64MultiArray, "belief/environment", belief_msg(good), latched=True)
    wait_for(lambda: paths, what="the path planned on the good belief")
    expected = Planner(SMALL).plan(vehicle, "proposed", env_belief=good.reshape(SMALL.n_cells, 2), **options)
    assert measured_cells(paths[-1], SMALL) == expected.measured
    first = paths[-1]

    for n, msg in enumerate(malformed_beliefs(), start=1):  # latched, depth 1: one at a time
        probe.publish(Float64MultiArray, "belief/environment", msg, latched=True)
        wait_for(lambda n=n: planner.ignored["beliefs_ignored"] == n, what=f"malformed belief {n} ignored")
    for n, msg in enumerate(malformed_evidence(), start=1):
        probe.publish(Float64MultiArray, "belief/evidence", msg, latched=True)
        wait_for(lambda n=n: planner.ignored["evidence_ignored"] == n, what=f"malformed evidence {n} ignored")
    assert planner.evidence is None
    poses = probe.create_publisher(PoseStamped, f"{vehicle}/pose", POSE_QOS)
    wait_for(lambda: poses.get_subscription_count() > 0, what="the planner's pose subscription")
    off_path = [c for c in np.ndindex(SMALL.rows, SMALL.cols) if c not in expected.measured]
    for p in [pose(np.nan, 1.0), pose(1.0, np.inf), pose(2.5, 2.5, frame="odom"),  # ignored
              pose(1e308, 1.0), pose(-1.7e308, 1e308), pose(-500.0, 3.0),            # off the grid
              *[pose(*SMALL.cell_centre(*c)) for c in off_path]]:                    # in the grid, off the path
        poses.publish(p)

    def report():
        return {kv.key: int(kv.value) for kv in diagnostics[-1].status[0].values} if diagnostics else {}

    want = {"beliefs_ignored": 6, "evidence_ignored": 8, "poses_ignored": 3, "poses_off_path": 3 + len(off_path)}
    wait_until(lambda: report() == want, 15)
    assert report() == want
    assert diagnostics[-1].status[0].name == planner.get_name()
    # nothing re-planned, and a late joiner still gets the last good path
    assert len(paths) == 1
    late = ros.add(Probe(ros.context, "late"))
    late_paths = late.listen(Path, f"{vehicle}/path")
    wait_for(lambda: late_paths, what="the latched path")
    assert [(p.pose.position.x, p.pose.position.y) for p in late_paths[-1].poses] == \
        [(p.pose.position.x, p.pose.position.y) for p in first.poses]
    # the planner still plans on the last good belief
    assert planner.plan_and_publish().measured == expected.measured


def test_an_off_grid_pose_before_any_path_is_counted(ros):
    planner = ros.add(SearchPlanner(context=ros.context, parameter_overrides=[Parameter("scenario", value="small")]))
    assert planner.flight is None
    for p in [pose(-500.0, 3.0), pose(1e308, 1.0), pose(*SMALL.cell_centre(SMALL.rows, 0))]:  # no lane cell
        planner._on_pose(p)
    planner._on_pose(pose(*SMALL.cell_centre(1, -1)))  # an outside lane cell: where a vehicle may be
    planner._on_pose(pose(*SMALL.cell_centre(2, 0)))  # a grid cell
    assert planner.ignored == {"beliefs_ignored": 0, "evidence_ignored": 0, "poses_ignored": 0, "poses_off_path": 3}
    # no path to place them on: the first plan starts at the mission start and is published whole,
    # and the next one still has the whole budget (no move was taken as flown)
    assert planner.pose_cell is None
    first = planner.plan_and_publish()
    assert planner.flight.tracker.reached == 0  # published from its first pose
    second = planner.plan_and_publish()
    assert planner.replans[-1].used == 0 and second.cost == first.cost


def test_an_off_path_pose_leaves_the_next_path_alone(ros):
    """A pose behind the vehicle's progress is counted and changes nothing: the next plan starts
    where the vehicle really is and is published whole, even where it passes the bad pose's cell
    later (were the bad pose kept, the path would be published from that cell on)."""
    cases = 0
    for seed in range(5, 15):
        for k in (3, 4, 5):
            planner = ros.add(SearchPlanner(context=ros.context,
                                            parameter_overrides=[Parameter("scenario", value="small")]))
            planner._on_belief(belief_msg(good_belief(seed)))
            planner.plan_and_publish()
            cells = list(planner.flight.tracker.cells)
            for i in range(1, k + 1):
                planner._on_pose(pose(*SMALL.cell_centre(*cells[i])))
            behind = [c for c in cells[1:k] if c not in cells[k:]]
            if not behind:
                continue
            planner._on_pose(pose(*SMALL.cell_centre(*behind[0])))
            assert planner.ignored["poses_off_path"] == 1 and planner.pose_cell == cells[k]
            planner._on_belief(belief_msg(good_belief(seed + 100)))
            planner.plan_and_publish()
            tracker = planner.flight.tracker
            assert tracker.cells[0] == cells[k] and tracker.reached == 0
            cases += behind[0] in tracker.cells[1:]
    assert cases >= 1  # at least one new path passes the bad pose's cell later


def test_evidence_above_the_visit_cap_uses_the_cell_up(ros):
    """More search measurements at a cell than ``max_visits`` (another sender measured it too) are
    accepted: the cell counts as used up, so neither the first plan nor a re-plan from the same
    state visits it (row 0 holds it, so no pass over row 0), and planning keeps working."""
    planner = ros.add(SearchPlanner(context=ros.context, parameter_overrides=[Parameter("scenario", value="small")]))
    evidence = CellEvidence.empty(SMALL)
    evidence.search_visits[0 * SMALL.cols + 1] = SMALL.missions["search"].max_visits + 1
    planner._on_evidence(evidence_to_multiarray(SMALL, evidence))
    assert planner.ignored["evidence_ignored"] == 0
    first = planner.plan_and_publish()
    again = planner.plan_and_publish()  # from the state at move 0 of the first path
    assert planner.replans[-1].used == 0
    assert first.measured == again.measured and all(r != 0 for r, _ in first.measured)


def _lawnmower_then_proposed(ros, node):
    """A planner that published a lawnmower path, heard the vehicle at its waypoint 1, and was then
    switched to ``proposed`` with a new belief; its published paths and the first path's cells."""
    from msg_adapters.paths import pose_msg

    planner = ros.add(node(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="small"), Parameter("method", value="lawnmower")]))
    published = []
    publish = planner.pub_path.publish
    planner.pub_path.publish = lambda msg: (published.append(msg), publish(msg))
    planner.plan_and_publish()
    flown = list(planner.flight.tracker.cells)
    planner._on_pose(pose_msg(SMALL, *flown[1], 0.0))
    planner.set_parameters([Parameter("method", value="proposed")])
    belief = np.full((SMALL.rows, SMALL.cols, 2), 0.5)
    belief[:2] = [1.0, 0.0]
    planner._on_belief(belief_msg(belief))
    return planner, published, flown


def _fly_during_the_next_plan(planner, cells) -> list:
    """During the planner's next plan only, the vehicle reports poses at ``cells``; the states every
    plan is made from are recorded in the list returned."""
    from msg_adapters.paths import pose_msg

    plan, calls = planner.planner.plan, []

    def plan_while_flying(*args, **kwargs):
        result = plan(*args, **kwargs)
        if not calls:
            for cell in cells:
                planner._on_pose(pose_msg(SMALL, *cell, 0.0))
        calls.append(kwargs["state"])
        return result

    planner.planner.plan = plan_while_flying
    return calls


@pytest.mark.parametrize("node", [SearchPlanner, CharacterizationPlanner])
def test_a_plan_overtaken_by_the_vehicle_is_made_again_from_where_it_is(ros, node):
    """The vehicle flies on along its lawnmower path while a new method's plan is computed, to a
    cell that plan does not pass: the plan is made again from the vehicle's new state, so the
    published path starts where the vehicle is (it used to start behind it)."""
    from msg_adapters.paths import path_cells

    planner, published, flown = _lawnmower_then_proposed(ros, node)
    calls = _fly_during_the_next_plan(planner, flown[2:8])  # six more moves
    planner.plan_and_publish()
    assert path_cells(published[-1], SMALL)[0] == flown[7]
    assert len(calls) == 2 and calls[-1].used == 7 and planner.replans[-1].used == 7
    assert planner.ignored["poses_off_path"] == 0


def test_a_plan_made_while_the_vehicle_went_back_to_its_previous_path_is_made_again(ros):
    """The vehicle never took the last path: while a plan is made from that path's start, its poses
    on the path before arrive and the node takes that path back. The plan is made again from there,
    so the published path starts where the vehicle is."""
    from msg_adapters.paths import path_cells

    planner, published, first = _lawnmower_then_proposed(ros, SearchPlanner)
    planner.plan_and_publish()  # the second path, from first[1]; the vehicle keeps flying the first
    second = list(planner.flight.tracker.cells)
    assert first[7] not in second
    calls = _fly_during_the_next_plan(planner, first[2:8])
    planner.set_parameters([Parameter("method", value="entropy")])
    planner.plan_and_publish()
    assert path_cells(published[-1], SMALL)[0] == first[7]
    assert len(calls) == 2 and calls[-1].used == 7


class WarningLines:
    """The planner's logger, recording each warning it is asked to emit."""

    def __init__(self, logger) -> None:
        self.logger, self.lines = logger, []

    def warning(self, message: str, **kwargs) -> bool:
        self.lines.append(message)
        return self.logger.warning(message, **kwargs)

    def __getattr__(self, name: str):
        return getattr(self.logger, name)


def test_warnings_are_throttled_per_counter(ros, monkeypatch):
    planner = ros.add(SearchPlanner(context=ros.context, parameter_overrides=[Parameter("scenario", value="small")]))
    log = WarningLines(planner.get_logger())
    monkeypatch.setattr(planner, "_logger", log)
    planner._warning_due.period = 3600.0  # every message below falls within one throttle period
    beliefs = malformed_beliefs()
    for msg in beliefs:
        planner._on_belief(msg)
    for _ in range(4):
        planner._on_pose(pose(np.nan, 1.0))
    for msg in malformed_evidence():
        planner._on_evidence(msg)
    # every message counted, one line per counter: a flood of one kind hides no other kind
    assert (planner.ignored["beliefs_ignored"], planner.ignored["poses_ignored"],
            planner.ignored["evidence_ignored"]) == (6, 4, 8)
    assert [line.split(" ignored")[0] for line in log.lines] == ["belief/environment", "search/pose",
                                                                 "belief/evidence"]
    planner._warning_due.period = 0.0  # the period is over: the next one is logged, with the count so far
    planner._on_belief(beliefs[0])
    assert len(log.lines) == 4 and log.lines[-1].endswith("(7 beliefs ignored so far)")


@pytest.mark.parametrize(("name", "token"), [("mud", "mud"), ("coarse sand", "coarse_sand"), ("2b", "w_2b"),
                                             ("sablé", "sabl_"), ("", "w_")])
def test_environment_names_become_valid_topic_tokens(name, token):
    """docs/ros.md "Nodes": the environment topics' last token; rclpy accepts the name it makes."""
    from rclpy.validate_topic_name import validate_topic_name

    from search_planner.nodes.common import topic_token

    assert topic_token(name) == token
    assert validate_topic_name(f"belief/environment/{topic_token(name)}")


def test_environments_whose_topics_would_clash_stop_the_belief_server():
    """Two names with one topic token would share belief/environment/<token>: refused at start."""
    from search_planner.nodes.belief_server import _distinct_topics

    _distinct_topics(["mud", "sand", "sand_2"])
    with pytest.raises(ValueError, match="'sand-bank' and 'sand bank' would both publish on "
                                         "belief/environment/sand_bank"):
        _distinct_topics(["mud", "sand-bank", "sand bank"])
