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
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from search_planner.model.scenario import Scenario, ScenarioError, load_scenario

from .parameters import Param, help_text, wants_help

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

    parameters: dict[str, Param] = {}  # the node's table (nodes/parameters.py): what declare() takes by name

    def declare(self, name: str, default: Any = None, description: str | None = None,
                validator: Validator | None = None, read_only: bool = False, low: float | None = None,
                high: float | None = None) -> Any:
        """Declare ``name`` with a description; without one, default, description, read-only and
        range come from the node's table (``default`` given: where the table shows a computed one).
        A managed node configured again keeps the value it has."""
        if self.has_parameter(name):
            return self.param(name)
        if description is None:
            entry = self.parameters[name]
            default = entry.default if default is None else default
            description, read_only, low, high = entry.description, entry.read_only, entry.low, entry.high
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

    def log_ready(self) -> None:
        """One line saying the node is up: its scenario and the topics and services it offers and takes."""
        publishes = sorted({p.topic_name for p in self.publishers} - {"/rosout", "/parameter_events"})
        takes = sorted({s.topic_name for s in self.subscriptions} - {"/parameter_events"})
        own = f"{self.get_name()}/"  # the parameter services every node has
        serves = sorted(s.srv_name for s in self.services if not s.srv_name.lstrip("/").startswith(own))
        scenario = getattr(self, "scenario", None)
        where = f"scenario {scenario.name} ({scenario.rows}x{scenario.cols}); " if scenario is not None else ""
        self.get_logger().info(f"ready: {where}publishes {', '.join(publishes) or '-'}; subscribes "
                               f"{', '.join(takes) or '-'}; serves {', '.join(serves) or '-'}")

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

        if self.has_parameter("scenario"):  # a managed node configured again: loaded afresh
            return load_scenario(self.param("scenario"))
        name = self.declare("scenario", validator=valid)
        return loaded[name]


class _StartsWhenBuilt(type):
    """Metaclass of ManagedNode: once a node is fully built (subclass constructors included), it
    configures and activates itself if its ``autostart`` parameter says so."""

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        node = super().__call__(*args, **kwargs)
        if node.param("autostart"):
            try:
                node.start()
            except BaseException:
                node.destroy_node()
                raise
        return node


class ManagedNode(ValidatedNode, LifecycleNode, metaclass=_StartsWhenBuilt):
    """A lifecycle node (docs/ros.md "Managed nodes") whose transitions call per-node hooks.

    ``_configure`` declares the parameters, loads the scenario and state and makes the node's
    publishers, subscriptions, services and timers; everything it makes is destroyed again on
    cleanup and shutdown, after ``_release`` has given back what else it took (files, threads).
    Publishers made in ``_configure`` are lifecycle publishers: they publish only while the node
    is active. Services made there answer only while active (else ``success: false`` where the
    response has it). ``_activate`` and ``_deactivate`` run after the node became active and
    before it stops being active. ``autostart`` (default true) configures and activates at once.
    """

    _configuring = False  # a class attribute: Node.__init__ creates publishers before ours are set
    _active = False
    _starting = False  # in start(): a failed configure is raised, not logged

    def __init__(self, name: str, **kwargs: Any) -> None:
        self._made: list | None = None  # what _configure made; None while unconfigured
        self.failure: Exception | None = None
        self.finalized = Future()  # done once shut down: the executable exits (``run``)
        super().__init__(name, **kwargs)
        self.declare("autostart")

    # ------------------------------------------------------------------ per-node hooks

    def _configure(self) -> None: ...

    def _activate(self) -> None: ...

    def _deactivate(self) -> None: ...

    def _release(self) -> None: ...

    @property
    def active(self) -> bool:
        return self._active

    def start(self) -> None:
        """Configure and activate; what made configuring fail is raised (e.g. a bad scenario), not
        logged: the caller reports it (``run``: one line, exit code 2)."""
        self._starting = True
        try:
            for step in (self.trigger_configure, self.trigger_activate):
                if step() != TransitionCallbackReturn.SUCCESS:
                    failure, self.failure = self.failure, None
                    raise failure or RuntimeError(f"{self.get_name()}: {step.__name__} failed")
        finally:
            self._starting = False

    # ------------------------------------------------------------------ entities

    def create_publisher(self, *args: Any, **kwargs: Any) -> Any:
        if self._configuring:
            return self.create_lifecycle_publisher(*args, **kwargs)
        return super().create_publisher(*args, **kwargs)

    def create_service(self, srv_type: Any, name: str, callback: Callable, **kwargs: Any) -> Any:
        if self._configuring:
            callback = self._when_active(callback)
        return super().create_service(srv_type, name, callback, **kwargs)

    def _when_active(self, callback: Callable) -> Callable:
        def answer(request: Any, response: Any) -> Any:
            if self._active:
                return callback(request, response)
            if hasattr(response, "success"):
                label = self._state_machine.current_state[1]
                response.success, response.message = False, f"{self.get_name()} is {label}: not active"
            return response
        return answer

    def _entities(self) -> list:
        return [*self._publishers, *self._subscriptions, *self._services, *self._timers, *self._clients]

    def _destroy_made(self) -> None:
        kinds = ((self._publishers, self.destroy_lifecycle_publisher), (self._subscriptions, self.destroy_subscription),
                 (self._services, self.destroy_service), (self._timers, self.destroy_timer),
                 (self._clients, self.destroy_client))
        for entity in self._made or []:
            destroy = next((destroy for entities, destroy in kinds if entity in entities), None)
            if destroy:
                destroy(entity)
        self._made = None

    def _let_go(self) -> None:
        """``_release`` and destroy what ``_configure`` made (cleanup, shutdown, a failed configure)."""
        try:
            self._release()
        finally:
            self._destroy_made()

    # ------------------------------------------------------------------ transitions

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        before = {id(e) for e in self._entities()}
        self._configuring, self.failure = True, None
        try:
            self._configure()
        except Exception as exc:  # e.g. a bad scenario or parameter: back to unconfigured, the reason logged
            self.failure = exc
        finally:
            self._configuring = False
            self._made = [e for e in self._entities() if id(e) not in before]
        if self.failure is not None:
            self._let_go()
            if not self._starting:  # a manager's request: the node's log says why
                self.get_logger().error(f"configure failed: {self.failure}")
            return TransitionCallbackReturn.FAILURE
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = super().on_activate(state)  # enables the lifecycle publishers
        self._active = True
        self._activate()
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._deactivate()
        self._active = False
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._let_go()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._active:
            self.on_deactivate(state)
        if self._made is not None:
            self._let_go()
        self.finalized.set_result(True)
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised: back to unconfigured with everything released."""
        self._active = False
        if self._made is not None:
            self._let_go()
        return super().on_error(state)

    def destroy_node(self) -> None:
        if self._made is not None:
            self._active = False
            self._let_go()
        if not self.finalized.done():
            self.finalized.set_result(True)
        super().destroy_node()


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


def run(node_factory: type[ValidatedNode], args: Sequence[str] | None = None, threads: int = 1) -> int:
    """``main()`` of a node executable: ``--help`` (its parameter table, no ROS), else init, spin,
    clean shutdown on SIGINT/SIGTERM.

    A node that cannot start (bad scenario or parameter) reports why and exits with code 2; one
    stopped by a signal while it is starting exits with code 0, like one stopped later.
    """
    if wants_help(args):
        print(help_text(node_factory.executable))
        return 0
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
        if isinstance(nodes[0], ManagedNode):  # until SIGINT/SIGTERM or the shutdown transition
            executor.spin_until_future_complete(nodes[0].finalized)
        else:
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
