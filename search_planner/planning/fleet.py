"""Fleets: several search vehicles on one area, each flying its own band of rows (docs/fleets.md).

A vehicle's **band** is a set of consecutive rows with a run; bands are disjoint. A vehicle measures
only cells of its band, by passes over the band's rows, while its moves between passes, before its
first pass and to its recovery cell follow the whole area's edges. The fleet objective is
``sum_i g_i(k_i)``, ``k_i`` counted from the one vehicle whose band holds cell ``i``.

Method (docs/fleets.md "The optimal split"):

- ``gain_v(s, e)``: vehicle ``v``'s best value added over the unmeasured area when its band is rows
  ``s .. e``. It is the single-vehicle optimum (:meth:`LanesModel.optimise`) of the vehicle's own
  mission continued from its start with every cell outside the band already at the visit cap, so
  that no pass can touch a row outside the band while every route still uses the whole area.
- The split: a dynamic programme over rows x subsets of vehicles, each band either skipped or given
  to a vehicle not yet used. Only **tight** bands (the rows a vehicle measures, first to last)
  are offered: any plan can be shrunk to its tight bands without changing the objective, and a
  tight band of ``n`` rows costs at least ``n - 1`` edge moves, one full pass of an end row and one
  more cell, which bounds ``n`` by the budget.
- ``gain_v`` is monotone in the band and a plan that measures rows ``a .. b`` is optimal for every
  band between ``a .. b`` and the band it was computed on, so each optimisation fills many bands.
- Branch and bound: the split runs on exact gains where known and on an upper bound of every tight
  path's value elsewhere; only the bands its best split uses are optimised, until that split is
  exact. On the rectangle each band is a fresh problem on its own rows.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from search_planner.planning.base import LanePlan, Pass, PlanError
from search_planner.planning.fleet_kernels import band_bounds, split_rows
from search_planner.planning.kernels import forced
from search_planner.planning.lanes import EAST, WEST, LanesModel, LaneState

__all__ = ["FleetPlan", "VehiclePlan", "band_model", "fleet_value", "load_fleet_kernels", "optimise_fleet",
           "tight_band"]

Band = tuple[int, int]


@dataclass(frozen=True)
class VehiclePlan:
    """One vehicle's part of a fleet plan: its mission (``lanes``, no state), plan and band."""

    name: str
    lanes: LanesModel
    plan: LanePlan
    band: Band | None


@dataclass(frozen=True)
class FleetPlan:
    """The fleet's plans in the vehicles' order, the fleet objective and whether it is proven optimal."""

    vehicles: tuple[VehiclePlan, ...]
    value: float
    optimal: bool
    optimisations: int = 0  # single-vehicle optimisations the split needed

    def visit_counts(self) -> np.ndarray:
        """Visits per cell ``[rows, cols]`` over all vehicles."""
        return sum(v.lanes.visit_counts(v.plan) for v in self.vehicles)


def tight_band(plan: LanePlan) -> Band | None:
    """The rows a plan measures, first to last (None: no pass)."""
    if not plan.passes:
        return None
    rows = [p.row for p in plan.passes]
    return min(rows), max(rows)


def band_model(lanes: LanesModel, band: Band | None) -> LanesModel:
    """``lanes`` continued from its start with every cell outside ``band`` at the visit cap: its
    plans are exactly the vehicle's plans that pass only over the band's rows."""
    visits = np.full((lanes.rows, lanes.cols), lanes.max_visits, dtype=np.int64)
    if band is not None:
        visits[band[0]: band[1] + 1] = 0
    state = LaneState(used=0, row=lanes.start_row, col=None, side=lanes.start_side, last_pass_row=None,
                      visits=visits)
    return lanes.continuation(state)


def fleet_value(vehicles: Sequence[VehiclePlan], values: np.ndarray) -> float:
    """``sum_i g_i(k_i)`` with ``k_i`` from the vehicle whose band holds cell ``i`` (docs/fleets.md)."""
    counts = np.zeros(values.shape[:2], dtype=np.int64)
    for v in vehicles:
        if v.band is None:
            continue
        mine = v.lanes.visit_counts(v.plan)
        outside = np.ones(values.shape[0], bool)
        outside[v.band[0]: v.band[1] + 1] = False
        if mine[outside].any():
            raise PlanError(f"vehicle {v.name}: measures a cell outside its band {list(v.band)}")
        counts += mine
    if counts.max(initial=0) >= values.shape[-1]:
        raise PlanError(f"a cell is measured {int(counts.max())} times, max_visits = {values.shape[-1] - 1}")
    return float(np.take_along_axis(values, counts[..., None], axis=-1).sum())


class _BandGains:
    """``gain_v(s, e)`` of one vehicle (rows from the first row with a run): ``table[s, e]`` where
    ``known``, else the upper bound ``upper[s, e]``; ``-inf`` beyond the budget's reach."""

    def __init__(self, lanes: LanesModel, values: np.ndarray, first: int, last: int) -> None:
        self.lanes = lanes
        self.values = values[..., : lanes.max_visits + 1]
        self.first = first
        empty = LanePlan()
        if lanes.cost(empty) > lanes.budget:
            raise PlanError(f"budget {lanes.budget}: the recovery cell {lanes.end} is {lanes.cost(empty)} moves "
                            "from the start")
        self.empty = empty
        n = last - first + 1
        self.table = np.full((n, n), -np.inf)
        self.plan_of = np.full((n, n), -1, dtype=np.int64)
        self.plans: list[LanePlan] = [empty]
        self.optimisations = 0
        self.reach = _longest_tight_bands(lanes, first, n)
        self.base = float(self.values[..., 0].sum())
        self.upper = _upper_bounds(lanes, self.values, first, self.reach)

    def current(self) -> np.ndarray:
        """The exact gains where known, the upper bounds elsewhere."""
        return np.where(self.plan_of >= 0, self.table, self.upper)

    def known(self, s: int, e: int) -> bool:
        return bool(self.plan_of[s, e] >= 0)

    def solve(self, s: int, e: int) -> None:
        """The exact ``gain_v(s, e)``, and of every band its plan is optimal on."""
        try:
            gain, plan = self._optimise(self.first + s, self.first + e)
        except PlanError:  # not a single cell of the band fits the budget: stay out
            gain, plan = 0.0, self.empty
        self.optimisations += 1
        inside = self.upper[s: e + 1, s: e + 1]  # a path within any band inside s..e is one of s..e's
        np.minimum(inside, gain, out=inside)
        tight = tight_band(plan)
        if tight is None:  # nothing worth measuring in s..e: nor in any band inside it
            rows = cols = slice(s, e + 1)
            index = 0
        else:  # optimal on every band between the plan's rows a..b and s..e (monotonicity)
            rows, cols = slice(s, tight[0] - self.first + 1), slice(tight[1] - self.first, e + 1)
            self.plans.append(plan)
            index = len(self.plans) - 1
        fill = self.plan_of[rows, cols] < 0
        self.table[rows, cols][fill] = gain
        self.plan_of[rows, cols][fill] = index

    def _optimise(self, s: int, e: int) -> tuple[float, LanePlan]:
        """The best gain and plan with band ``s .. e`` (absolute rows); docs/fleets.md "Cropping"."""
        lanes = self.lanes
        if not lanes.area.is_full:
            solution = band_model(lanes, (s, e)).optimise(self.values)
            return solution.value - self.base, solution.plan
        # the rectangle: the band's rows as a grid of their own, the start moved to the band's
        # nearest row and the recovery cell to its row nearest the band, their distances off the budget
        start = min(max(lanes.start_row, s), e)
        budget = lanes.budget - abs(lanes.start_row - start)
        end = None
        if lanes.end is not None:
            end_row = min(max(lanes.end[0], s), e)
            budget -= abs(lanes.end[0] - end_row)
            end = (end_row - s, lanes.end[1])
        if budget < 1:
            raise PlanError(f"budget {lanes.budget}: no cell of rows {s}..{e} within reach")
        crop = dataclasses.replace(lanes, rows=e - s + 1, start_row=start - s, budget=budget, geometry=None, end=end)
        values = self.values[s: e + 1]
        solution = crop.optimise(values)
        plan = LanePlan(tuple(Pass(p.row + s, p.cells) for p in solution.plan.passes))
        return solution.value - float(values[..., 0].sum()), plan

    def plan(self, s: int, e: int) -> LanePlan:
        return self.plans[int(self.plan_of[s, e])]


def _last_passes(lanes: LanesModel, run: np.ndarray, row: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row ``row``'s last passes in the bound, one per side and length ``p`` (docs/fleets.md
    "Bounds"): ``(moves[o], value[o, n], side[o])``. After ``n`` full passes a last pass of ``p``
    cells adds the first ``p`` cells' next visit, for its ``p`` moves plus the columns its last cell
    lies from the recovery cell. Without a recovery cell the side changes no move and is dropped
    (side 0, the better of the two directions)."""
    area, length = lanes.area, run.shape[0]
    step = run[:, 1:] - run[:, :-1]  # [L, cap]: one more visit after n
    p = np.arange(1, length + 1)
    west, east = np.cumsum(step, axis=0), np.cumsum(step[::-1], axis=0)
    if lanes.end is None:
        return p, np.maximum(west, east), np.zeros(length, dtype=np.int64)
    last_west, last_east = int(area.run_start[row]) + p - 1, int(area.run_end[row]) - p + 1
    moves = np.concatenate([p + np.abs(last_west - lanes.end[1]), p + np.abs(last_east - lanes.end[1])])
    return moves, np.concatenate([west, east]), np.repeat(np.array([WEST, EAST], dtype=np.int64), length)


def _unavoidable_moves(lanes: LanesModel, first: int, n: int) -> np.ndarray:
    """``moves[s, e]``: the edge moves no path whose passes span rows ``s .. e`` avoids. From the
    start row ``a`` it reaches both ``s`` and ``e`` and ends its passes on a row ``x`` of the band
    (``e - s`` rows plus the way from ``a`` to the first end it reaches and from the other end back to
    ``x``), then its recovery route goes at least ``|x - end row|`` rows; minimised over ``x``."""
    a = lanes.start_row
    s = first + np.arange(n)[:, None]
    e = first + np.arange(n)[None, :]
    if lanes.end is None:
        return (e - s) + np.minimum(np.abs(a - s), np.abs(a - e))
    best = np.full((n, n), np.iinfo(np.int64).max // 4)
    for x in range(first, first + n):
        moves = (e - s) + np.minimum(np.abs(a - s) + (e - x), np.abs(a - e) + (x - s)) + abs(x - lanes.end[0])
        np.minimum(best, np.where((s <= x) & (x <= e), moves, best), out=best)
    return best


def _upper_bounds(lanes: LanesModel, values: np.ndarray, first: int, reach: np.ndarray) -> np.ndarray:
    """``upper[s, e]`` >= the value added by any path whose passes lie in rows ``s .. e`` and include
    both (a tight band; docs/fleets.md "Bounds"): a knapsack over the band's rows of full passes
    (each its run plus the exit move) and one last pass (:func:`_last_passes`), within the budget
    less :func:`_unavoidable_moves` (compiled: :func:`~.fleet_kernels.band_bounds`). The order
    of the passes is dropped; with a recovery cell the sides are kept: the last pass enters from the
    start side after an even number of full passes, from the other after an odd one."""
    area, cap, n = lanes.area, lanes.max_visits, len(reach)
    inc = values - values[..., :1]  # [rows, cols, cap + 1], gain over the unmeasured cell
    runs = [inc[first + t, int(area.run_start[first + t]): int(area.run_end[first + t]) + 1] for t in range(n)]
    last = [_last_passes(lanes, run, first + t) for t, run in enumerate(runs)]
    options = max(len(moves) for moves, _, _ in last)
    term_moves = np.full((n, options), lanes.budget + 1, dtype=np.int64)  # padding: beyond the budget
    term_value = np.zeros((n, options, cap))
    term_side = np.zeros((n, options), dtype=np.int64)
    for t, (moves, value, side) in enumerate(last):
        term_moves[t, : len(moves)], term_value[t, : len(moves)], term_side[t, : len(moves)] = moves, value, side
    full_gain = np.array([run.sum(axis=0) for run in runs])
    pass_cost = np.array([run.shape[0] + 1 for run in runs], dtype=np.int64)
    upper = np.full((n, n), -np.inf)
    band_bounds(full_gain, pass_cost, term_moves, term_value, term_side, np.asarray(reach, dtype=np.int64),
                _unavoidable_moves(lanes, first, n).astype(np.int64), lanes.end is not None, int(lanes.start_side),
                int(lanes.budget), upper)
    return upper


def load_fleet_kernels() -> None:
    """Run the split's compiled kernels once on a tiny problem, so that the first fleet plan does not
    pay for loading them (as :func:`~.planner.load_kernels` does for the lane optimiser's)."""
    with forced("compiled"):
        upper = _upper_bounds(LanesModel(2, 2, 0, WEST, 3, 1), np.zeros((2, 2, 2)), 0, np.array([1, 1]))
        _split([upper, upper])


def _longest_tight_bands(lanes: LanesModel, first: int, n: int) -> np.ndarray:
    """``reach[t]``: the last row (counted from ``first``) a tight band starting at row ``first + t``
    can reach within the budget: a tight band ``s .. e`` with ``e > s`` has passes over both rows,
    so at least ``e - s`` edge moves, one full pass of one of them (its run plus the exit move) and
    one more cell. The band grows while every longer one fits."""
    rows = first + np.arange(n)
    length = np.asarray(lanes.area.run_end)[rows] - np.asarray(lanes.area.run_start)[rows] + 1
    t, e = np.arange(n)[:, None], np.arange(n)[None, :]
    fails = (e > t) & ((e - t) + np.minimum(length[:, None], length[None, :]) + 2 > lanes.budget)
    return np.where(fails.any(axis=1), fails.argmax(axis=1), n) - 1


def optimise_fleet(names: Sequence[str], missions: Sequence[LanesModel], values: np.ndarray) -> FleetPlan:
    """The proven-optimal fleet plan: bands, which vehicle flies which, and each vehicle's path,
    for per-cell values ``values[r, c, k]`` (``k = 0 .. max_visits``, the largest of the missions').

    A single vehicle is planned exactly as on its own (the whole area, its band the rows it
    measures)."""
    if len(names) != len(missions) or not names:
        raise ValueError("a fleet needs one name per mission and at least one vehicle")
    if any(lanes.state is not None for lanes in missions):
        raise ValueError("a fleet is planned from its missions' starts (no continuation states)")
    values = np.asarray(values, dtype=float)
    if len(missions) == 1:
        lanes = missions[0]
        solution = lanes.optimise(values[..., : lanes.max_visits + 1])
        return FleetPlan((VehiclePlan(names[0], lanes, solution.plan, tight_band(solution.plan)),),
                         solution.value, solution.optimal, 1)
    first, last = missions[0].area.run_rows
    gains = [_BandGains(lanes, values, first, last) for lanes in missions]
    while True:  # branch and bound: the split on exact gains where known, upper bounds elsewhere
        bands, total = _split([g.current() for g in gains])
        open_bands = [(g, band) for g, band in zip(gains, bands, strict=True)
                      if band is not None and not g.known(*band)]
        if not open_bands:
            break  # every band of the best split is exact: no other split can beat it
        for g, band in open_bands:
            g.solve(*band)
    plans = []
    for v, (name, lanes) in enumerate(zip(names, missions, strict=True)):
        plan = gains[v].empty if bands[v] is None else gains[v].plan(*bands[v])
        plans.append(VehiclePlan(name, lanes, plan, tight_band(plan)))
        lanes.validate(plan)
    value = fleet_value(plans, values)
    expected = float(values[..., 0].sum()) + total
    if abs(value - expected) > 1e-7 * max(1.0, abs(value)):
        raise RuntimeError(f"fleet optimiser: plan value {value} != optimum {expected}")  # a bug
    return FleetPlan(tuple(plans), value, True, sum(g.optimisations for g in gains))


def _split(tables: list[np.ndarray]) -> tuple[list[Band | None], float]:
    """The best disjoint bands and their vehicles (compiled: :func:`~.fleet_kernels.split_rows`)."""
    count, n = len(tables), tables[0].shape[0]
    full = 1 << count
    best = np.full((n + 1, full), -np.inf)
    best[0, 0] = 0.0
    back_t, back_v, back_s = (np.full((n + 1, full), -1, dtype=np.int64) for _ in range(3))
    split_rows(np.stack(tables), best, back_t, back_v, back_s)
    subset = int(np.argmax(best[n]))
    total = float(best[n, subset])
    bands: list[Band | None] = [None] * count
    t = n
    while t > 0:
        t0, v, s0 = int(back_t[t, subset]), int(back_v[t, subset]), int(back_s[t, subset])
        if v >= 0:
            bands[v] = (t0, t - 1)
        t, subset = t0, s0
    return bands, total
