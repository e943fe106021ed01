"""What every node shares: QoS profiles, validated parameters, the scenario, ``main()``."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from search_planner.model.scenario import Scenario, ScenarioError, load_scenario

# Maps, beliefs, paths, ground truth: late joiners get the latest message.
LATCHED_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Detections: every one counts.
DETECTION_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
# Vehicle poses: every move counts, late joiners need none (the next move brings a fresh one).
POSE_QOS = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

RCLError = rclpy_implementation.RCLError  # what rclpy raises when the middleware refuses a call

Validator = Callable[[Any], str | None]  # returns the reason a value is refused, or None


def one_of(*choices: str) -> Validator:
    return lambda v: None if v in choices else f"must be one of {', '.join(choices)}"


def at_least(low: float) -> Validator:
    return lambda v: None if v >= low else f"must be >= {low}"


class ValidatedNode(Node):
    """A node whose parameters are declared with descriptions and checked whenever they are set."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._validators: dict[str, Validator] = {}
        self.add_on_set_parameters_callback(self._check_parameters)

    def declare(self, name: str, default: Any, description: str, validator: Validator | None = None,
                read_only: bool = False, low: float | None = None, high: float | None = None) -> Any:
        descriptor = ParameterDescriptor(description=description, read_only=read_only)
        if low is not None and isinstance(default, int) and not isinstance(default, bool):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high or 2**31 - 1), step=1)]
        elif low is not None and isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                                  to_value=float(high or 1e9), step=0.0)]
        if validator:
            self._validators[name] = validator
        return self.declare_parameter(name, default, descriptor).value

    def _check_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        for p in parameters:
            check = self._validators.get(p.name)
            reason = check(p.value) if check else None
            if reason:
                return SetParametersResult(successful=False, reason=f"{p.name} = {p.value!r}: {reason}")
        return SetParametersResult(successful=True)

    def param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def declare_scenario(self) -> Scenario:
        """The ``scenario`` parameter (path or packaged name), loaded and validated."""
        loaded: dict[str, Scenario] = {}

        def valid(value: str) -> str | None:
            try:
                loaded[value] = load_scenario(value)
            except ScenarioError as exc:  # the parameter check names "scenario = value" already
                message, named = str(exc), f"scenario = {value!r}: "
                return message.removeprefix(named)
            return None

        name = self.declare("scenario", "paper", "path to a scenario YAML file or a packaged scenario's name",
                            valid, read_only=True)
        return loaded[name]


def wait_until(condition: Callable[[], bool], timeout: float, poll: float = 0.005) -> bool:
    """Poll ``condition`` until it holds (True) or ``timeout`` seconds pass (False)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll)
    return True


def topic_token(name: str) -> str:
    """A string usable as one token of a ROS topic name: every character but an ASCII letter, digit
    or ``_`` becomes ``_``, and a leading digit gets ``w_`` in front (docs/ros.md "Nodes")."""
    token = "".join(ch if (ch.isascii() and ch.isalnum()) or ch == "_" else "_" for ch in name)
    return token if token and not token[0].isdigit() else f"w_{token}"


class Throttle:
    """At most one event per ``period`` seconds for each key: ``throttle(key)`` says whether this one
    may go out. Checked in Python: rclpy's own throttling costs more than a detection, and keys one
    call site for every kind of warning."""

    def __init__(self, period: float = 1.0) -> None:
        self.period = period
        self._last: dict[str, float] = {}

    def __call__(self, key: str = "") -> bool:
        now = time.monotonic()
        if now - self._last.get(key, -float("inf")) < self.period:
            return False
        self._last[key] = now
        return True


# what a node that cannot start raises: a bad scenario, a parameter out of range or of the wrong type
STARTUP_ERRORS = (ScenarioError, ValueError, InvalidParameterValueException, InvalidParameterTypeException)


def make_executor(threads: int) -> Executor:
    """A single-threaded executor (fastest dispatch) or a multi-threaded one for ``threads > 1``."""
    return SingleThreadedExecutor() if threads <= 1 else MultiThreadedExecutor(num_threads=threads)


def init_ros(args: Sequence[str] | None) -> bool:
    """``rclpy.init``; False, with the reason on stderr, for ROS arguments rcl cannot parse (e.g. an
    empty ``-p name:=``: write ``-p "name:=''"``) or a parameter file it cannot read."""
    try:
        rclpy.init(args=args)
    except RCLError as exc:
        print(f"error: cannot start with these ROS arguments: {exc}", file=sys.stderr)
        return False
    return True


def run(node_factory: Callable[[], Node], args: Sequence[str] | None = None, threads: int = 1) -> int:
    """``main()`` of a node executable: init, spin, clean shutdown on SIGINT/SIGTERM.

    A node that cannot start (bad scenario or parameter) reports why and exits with code 2; one
    stopped by a signal while it is starting exits with code 0, like one stopped later.
    """
    if not init_ros(args):
        return 2
    nodes: list[Node] = []
    try:
        try:
            nodes = [node_factory()]
        except STARTUP_ERRORS as exc:  # only while the node is built: a callback's error is no usage error
            print(f"error: {exc}", file=sys.stderr)
            return 2
        executor = make_executor(threads)
        executor.add_node(nodes[0])
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:
        if rclpy.ok() or (nodes and not isinstance(exc, RCLError)):
            raise
        # SIGINT/SIGTERM while the node was being built: rclpy shut the context down under it, so
        # its next publisher or timer failed. That is a stop, not a crash (what the node had
        # written by then, e.g. belief_server's first state file, is complete). Likewise once it
        # spins: a signal between two waits makes the executor's next wait set fail with RCLError
        # ("the given context is not valid") instead of ExternalShutdownException.
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
