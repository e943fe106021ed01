"""Moves in physical units (docs/scenario-file.md "Units"): a move is one cell side
(``grid.resolution`` metres); with ``vehicle.speed`` (m/s) it takes ``resolution / speed`` seconds."""

from __future__ import annotations

from typing import Any

from search_planner.model.scenario import Scenario


def length_m(scenario: Scenario, moves: int) -> float:
    """Metres flown in ``moves`` moves."""
    return moves * scenario.resolution


def duration_s(scenario: Scenario, moves: int) -> float | None:
    """Seconds ``moves`` moves take at ``vehicle.speed``; None without a speed."""
    return None if scenario.vehicle_speed is None else length_m(scenario, moves) / scenario.vehicle_speed


def units_json(scenario: Scenario, moves: int) -> dict[str, Any]:
    """``{"length_m": ..., "duration_s": ...}`` (``duration_s`` only with a vehicle speed)."""
    out: dict[str, Any] = {"length_m": length_m(scenario, moves)}
    seconds = duration_s(scenario, moves)
    if seconds is not None:
        out["duration_s"] = seconds
    return out


def moves_text(scenario: Scenario, moves: int) -> str:
    """``"14 moves (0.070 km, 0.02 h)"``; hours only with a vehicle speed."""
    seconds = duration_s(scenario, moves)
    hours = "" if seconds is None else f", {seconds / 3600.0:.2f} h"
    return f"{moves} moves ({length_m(scenario, moves) / 1000.0:.3f} km{hours})"
