"""characterization_planner and search_planner: plan on the belief they last received (docs/ros.md).

Each subscribes ``belief/environment``, publishes its path (nav_msgs/Path, transient-local) and
plans on its trigger service, or whenever the belief changes when ``replan_on_update`` is set.
Planning runs in its own callback group, so new beliefs keep arriving while a plan is computed.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence

import numpy as np
from nav_msgs.msg import Path
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

from msg_adapters.arrays import from_multiarray
from msg_adapters.paths import waypoints_to_path
from search_planner.planning.lanes import PlanError
from search_planner.planning.planner import METHODS_OF, MethodError, Planner, PlanResult

from .common import LATCHED_QOS, ValidatedNode, at_least, one_of, run


class PlannerNode(ValidatedNode):
    """Shared shell: belief in, path out, plan on trigger or on update."""

    prefix = ""

    def __init__(self, name: str, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.scenario = self.declare_scenario()
        self.planner = Planner(self.scenario)
        self._declare_own()
        self.declare("method", "proposed", "planning method: proposed, entropy, lawnmower or no-env",
                     self._check_method)
        self.declare("replan_on_update", False, "re-plan whenever the belief changes (otherwise only on "
                     f"{self.prefix}/plan)")
        self.belief = np.array(self.scenario.env_prior)
        self.last: PlanResult | None = None
        self._lock = threading.Lock()  # the belief
        self._planning = threading.Lock()  # one plan at a time
        self._replan = threading.Event()
        self._closing = False
        self.pub_path = self.create_publisher(Path, f"{self.prefix}/path", LATCHED_QOS)
        self.create_subscription(Float64MultiArray, "belief/environment", self._on_belief, LATCHED_QOS,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.create_service(Trigger, f"{self.prefix}/plan", self._on_trigger,
                            callback_group=MutuallyExclusiveCallbackGroup())
        # re-planning on update runs on its own thread: beliefs keep arriving while it plans
        self._worker = threading.Thread(target=self._replan_loop, name=f"{name}_replan", daemon=True)
        self._worker.start()

    # ------------------------------------------------------------------ per vehicle

    def _declare_own(self) -> None: ...

    def vehicle(self) -> str:
        raise NotImplementedError

    def _check_method(self, method: str) -> str | None:
        allowed = METHODS_OF[self.vehicle()]
        return None if method in allowed else f"not defined for the {self.vehicle()} vehicle ({', '.join(allowed)})"

    def _plan(self, belief: np.ndarray) -> PlanResult:
        return self.planner.plan(self.vehicle(), self.param("method"), env_belief=belief)

    def _publish_extra(self, result: PlanResult) -> None: ...

    # ------------------------------------------------------------------ callbacks

    def _on_belief(self, msg: Float64MultiArray) -> None:
        s = self.scenario
        try:
            belief = from_multiarray(msg)
        except ValueError as exc:
            self.get_logger().warning(f"belief/environment ignored: {exc}", throttle_duration_sec=1.0)
            return
        if belief.shape != (s.rows, s.cols, s.n_env) or not np.all(np.isfinite(belief)):
            self.get_logger().warning(f"belief/environment ignored: shape {belief.shape}, expected "
                                      f"{(s.rows, s.cols, s.n_env)}, finite", throttle_duration_sec=1.0)
            return
        with self._lock:
            self.belief = belief.reshape(s.n_cells, s.n_env)
        if self.param("replan_on_update"):
            self._replan.set()

    def _replan_loop(self) -> None:
        while True:
            self._replan.wait()
            if self._closing:
                return
            self._replan.clear()
            try:
                self.plan_and_publish()
            except (PlanError, MethodError):
                pass  # logged; the node keeps running

    def destroy_node(self) -> None:
        self._closing = True
        if hasattr(self, "_replan"):  # absent when construction failed
            self._replan.set()
        super().destroy_node()

    def _on_trigger(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            result = self.plan_and_publish()
        except (PlanError, MethodError) as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success = True
        response.message = (f"{result.vehicle}/{result.method}: cost {result.cost}, objective {result.objective:.6f}, "
                            f"{len(result.measured)} measurements, {result.seconds * 1e3:.1f} ms")
        return response

    def plan_and_publish(self) -> PlanResult:
        with self._planning:
            with self._lock:
                belief = self.belief.copy()
            try:
                result = self._plan(belief)
            except (PlanError, MethodError) as exc:
                self.get_logger().error(f"planning failed: {exc}")
                raise
            self.last = result
            waypoints = result.lanes.waypoints(result.plan, self.scenario)
            stamp = self.get_clock().now().to_msg()
            self.pub_path.publish(waypoints_to_path(waypoints, self.scenario.frame_id, stamp))
            self._publish_extra(result)
        self.get_logger().info(f"published {self.prefix}/path: {result.vehicle}/{result.method}, cost {result.cost}, "
                               f"objective {result.objective:.4f} ({result.seconds * 1e3:.1f} ms)")
        return result


class CharacterizationPlanner(PlannerNode):
    prefix = "characterization"

    def __init__(self, name: str = "characterization_planner", **kwargs) -> None:
        super().__init__(name, **kwargs)

    def _declare_own(self) -> None:
        self.declare("seed", self.scenario.seed, "seed of the sampled characterization gain (Pbar)", at_least(0),
                     low=0)
        self.declare("exact", False, "characterization gain with exact Pbar (enumeration) instead of sampling")

    def vehicle(self) -> str:
        return "characterization"

    def _plan(self, belief: np.ndarray) -> PlanResult:
        return self.planner.plan("characterization", self.param("method"), env_belief=belief,
                                 exact=self.param("exact"), seed=self.param("seed"))


class SearchPlanner(PlannerNode):
    prefix = "search"

    def __init__(self, name: str = "search_planner", **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.pub_accuracy = self.create_publisher(Float64, "search/anticipated_accuracy", LATCHED_QOS)

    def _declare_own(self) -> None:
        self.declare("mode", "separate", "separate: the search vehicle measures z only; combined: z and y, planned "
                     "with the combined objective", self._check_mode)

    def _check_mode(self, mode: str) -> str | None:
        reason = one_of("separate", "combined")(mode)
        if reason:
            return reason
        if self.has_parameter("method"):
            vehicle = "combined" if mode == "combined" else "search"
            if self.param("method") not in METHODS_OF[vehicle]:
                return f"method {self.param('method')!r} is not defined in {mode} mode"
        return None

    def vehicle(self) -> str:
        return "combined" if self.param("mode") == "combined" else "search"

    def _publish_extra(self, result: PlanResult) -> None:
        self.pub_accuracy.publish(Float64(data=math.exp(result.objective)))


def main_characterization(args: Sequence[str] | None = None) -> int:
    return run(CharacterizationPlanner, args, threads=2)


def main_search(args: Sequence[str] | None = None) -> int:
    return run(SearchPlanner, args, threads=2)
