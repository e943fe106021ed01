"""Counters -> diagnostic_msgs/DiagnosticArray (one status named after the node)."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Header


def counters_status(name: str, counters: dict[str, int], message: str = "", stamp: Time | None = None,
                    warn: bool = False) -> DiagnosticArray:
    level = DiagnosticStatus.WARN if warn else DiagnosticStatus.OK
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id="",
                              values=[KeyValue(key=k, value=str(v)) for k, v in counters.items()])
    return DiagnosticArray(header=Header(stamp=stamp or Time()), status=[status])
