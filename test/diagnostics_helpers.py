"""Reading belief_server's counters from the diagnostics a Probe heard; waiting until a
(re)started server demonstrably receives a detection topic."""

from __future__ import annotations

from search_planner.nodes.common import wait_until
from test.ros_helpers import wait_for


def counters(probe, since: int = 0) -> dict[str, int]:
    """The latest diagnostics counters, if any arrived after the first ``since`` messages."""
    msgs = probe.received["diagnostics"][since:]
    return {kv.key: int(kv.value) for kv in msgs[-1].status[0].values} if msgs else {}


def counted(probe, since: int = 0) -> int:
    """applied + dropped + duplicates of the latest report after ``since`` (-1 before any)."""
    c = counters(probe, since)
    return c["applied"] + c["dropped"] + c["duplicates"] if c else -1


def until_counted(probe, publisher, msg, since: int, timeout: float = 30.0) -> None:
    """Publish ``msg`` every 0.1 s until the server's count grows: its subscription is live (a
    publisher's match count alone says nothing after a SIGKILL: the dead reader stays matched
    until its lease expires, and the new reader may not yet know the writer)."""
    seen = counted(probe, since)

    def once() -> bool:
        publisher.publish(msg)
        return wait_until(lambda: counted(probe, since) > seen, 0.1)

    wait_for(once, timeout=timeout, what=f"belief_server to count a message on {publisher.topic_name}")
