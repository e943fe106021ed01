"""Exact optimiser for the ``lanes`` model: maximise ``sum_i g_i(k_i)`` within the budget.

Works for any per-cell value table ``g[r, c, k]`` (``k = 0..max_visits``), concave in ``k`` or
not, so it serves every objective of docs/planning.md §Objectives.

Idea. Between passes the vehicle only walks along the outside column, one row per move, so a
plan is a lattice walk ``w_0 = start_row, w_1, ..., w_N`` plus, at some of its time steps, a
pass over the current row. Its cost is ``N + T (cols + 1) - 1`` for ``T`` full passes (the last
has no exit move), or ``N + T (cols + 1) + p`` when a partial pass of ``p`` cells ends it. A walk
is an Eulerian trail of the path graph with edge multiplicities ``m_r`` (between rows ``r`` and
``r+1``), and row ``r`` is occupied ``(m_(r-1) + m_r + [r = start] + [r = end]) / 2`` times; a
row can host as many passes as it is occupied. So the optimum is a chain dynamic programme over
rows whose state is ``m_(r-1)``, whether the end row is placed, the parity of the passes so far
(which fixes the side the partial pass enters from) and the cost used, with the exact value.
``m_r <= 2 max_visits + 1`` loses nothing (two fewer moves over an edge lower both ends' occupancy
by one, and an occupancy of ``max_visits`` is all a row can use). The result is proven optimal.

From a start state (docs/replanning.md "Continuations"): past visits cap the further visits of a
cell (values past the cap become ``-inf``, infeasible); from an outside cell that ended a pass over
its own row, the walk's first visit of that row cannot host a pass (re-running it needs the U-turn,
an ordinary walk over an edge and back); from an in-grid cell the optimum is the best of stopping
within the row after ``p`` cells and finishing the row, stepping out and continuing as from the far
outside cell.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from search_planner.planning.base import LanePlan, Pass, PlanError, plan_value
from search_planner.planning.exhaustive import best_plan
from search_planner.planning.ladder_dp import LadderDP, decompose_area
from search_planner.planning.maxplus import best_within, best_within_each, lane_step
from search_planner.planning.measured_cells import choose_batch
from search_planner.planning.threads import THREADED_ROW_WORK, cpus, helper_thread

if TYPE_CHECKING:
    from search_planner.planning.lanes import LanesModel

NEG = -np.inf
NONE, PARTIAL_EVEN, PARTIAL_ODD = 0, 1, 2  # modes: no partial pass / partial with T even / T odd
BEFORE = -1  # backtracking marker: the walk has not reached this row yet
HISTORY_LIMIT_BYTES = 192 * 2**20  # per-row DP states kept for back-tracking; beyond, checkpoints
ALL_MODES = 0b111


@dataclass(frozen=True)
class Solution:
    """An optimiser's answer: the plan, its objective and whether it is proven optimal."""

    plan: LanePlan
    value: float
    optimal: bool


def _increments(values: np.ndarray) -> np.ndarray:
    """``values[..., k+1] - values[..., k]``, ``-inf`` where ``k + 1`` is past a cell's cap (not nan)."""
    with np.errstate(invalid="ignore"):
        inc = values[..., 1:] - values[..., :-1]
    return np.where(np.isneginf(values[..., 1:]), NEG, inc)


def _prefix_gains(values: np.ndarray) -> np.ndarray:
    """``gain[r, side, n, p]``: value added by a partial pass of ``p`` cells over a row with ``n`` passes."""
    rows, _, k = values.shape
    inc = _increments(values)  # [R, cols, M]
    zero = np.zeros((rows, 1, k - 1))
    west = np.concatenate([zero, np.cumsum(inc, axis=1)], axis=1)
    east = np.concatenate([zero, np.cumsum(inc[:, ::-1], axis=1)], axis=1)
    return np.stack([west, east], axis=1).transpose(0, 1, 3, 2)


@dataclass
class _Choice:
    n: int = 0
    m_out: int = 0
    end_here: bool = False
    partial: int = 0


class _LaneDP:
    """The chain DP over rows. ``full[r, n]`` is row ``r``'s value with ``n`` full passes,
    ``gains[r, side, n, p]`` what a partial pass of ``p`` cells adds; a partial pass may end the
    path only on rows where ``partial_rows`` is true, and costs nothing on ``free_partial_row``.
    With ``no_start_pass`` the walk's first visit of the start row hosts no pass.
    """

    def __init__(self, model: LanesModel, full: np.ndarray, gains: np.ndarray,
                 partial_rows: np.ndarray | None = None, free_partial_row: int | None = None,
                 no_start_pass: bool = False) -> None:
        self.no_start_pass = no_start_pass
        self.rows, self.cols, self.s = model.rows, model.cols, model.start_row
        self.max_visits = model.max_visits
        self.mmax = 2 * model.max_visits + 1
        self.cap = model.budget + 1  # mode NONE refunds the last exit move
        self.full = full
        self.gains = gains
        self.partial_rows = np.ones(self.rows, bool) if partial_rows is None else partial_rows
        self.free_partial_row = free_partial_row
        with np.errstate(invalid="ignore"):
            self.base_before = np.concatenate([[0.0], np.cumsum(full[:, 0])])
        self.partial_side = {PARTIAL_EVEN: model.start_side, PARTIAL_ODD: 1 - model.start_side}
        sides = [self.partial_side[PARTIAL_EVEN], self.partial_side[PARTIAL_ODD]]
        self._partial_sides = np.array(sides)
        self.threaded = self.cols * self.cap >= THREADED_ROW_WORK and cpus() >= 2

    # ------------------------------------------------------------------ forward pass
    #
    # The state array ``S[m, mode, end placed, parity, cost]`` holds, for ``m >= 1``, walks whose
    # support continues to the next row with ``m`` edges (their cost is charged when that row
    # reads them), and for ``m = 0`` walks whose support has ended.

    def _row_options(self, r: int):
        """(end_here, n, partial?) of row ``r``: the end row hosts the partial pass in partial modes."""
        for end_here in (0, 1):
            for n in range(self.max_visits + 1):
                for pe in (0, 1) if end_here and self.partial_rows[r] else (0,):
                    if not (pe and n == self.max_visits):
                        yield end_here, n, pe

    def _partial_gain(self, mode: int, r: int, n: int) -> np.ndarray:
        return self.gains[r, self.partial_side[mode], n, 1:]  # p = 1..cols

    def _need(self, passes, m_out, is_s: int, end_here: int):
        """The least ``m_in`` for a row with ``m_out`` to host ``passes``: occupancy ``(m_in + m_out +
        is_s + end_here) / 2`` of at least ``passes`` (one more on a start row that hosts no pass)."""
        need = 2 * passes - m_out - is_s - end_here
        if is_s and self.no_start_pass:
            need = need + 2 * (np.asarray(passes) > 0)
        return need

    def _step(self, r: int, state: np.ndarray, modes: int = ALL_MODES) -> np.ndarray:
        """The state after row ``r`` (compiled: :func:`~.maxplus.lane_step`), of the modes in the bit
        mask ``modes``."""
        return self.step_with(r, state, self.full[r], self.gains[r], bool(self.partial_rows[r]),
                              r == self.free_partial_row, modes)

    def step_with(self, r: int, state: np.ndarray, full_r: np.ndarray, gain_r: np.ndarray, partial_ok: bool,
                  free_partial: bool, modes: int = ALL_MODES) -> np.ndarray:
        """:meth:`_step` with row ``r``'s tables and partial-pass rules given. Every mode of a large
        row: the two partial modes (the costly ones) on two threads at once."""
        has_before = r <= self.s
        new = np.full(state.shape, NEG)
        args = (new, state, full_r, gain_r, self._partial_sides, int(r == self.s), r == self.rows - 1, partial_ok,
                free_partial, r != self.s, float(self.base_before[r]) if has_before else 0.0, has_before,
                self.no_start_pass)
        if modes == ALL_MODES and self.threaded:
            other = helper_thread().submit(lane_step, *args, 1 << PARTIAL_ODD)
            lane_step(*args, (1 << NONE) | (1 << PARTIAL_EVEN))
            other.result()
        else:
            lane_step(*args, modes)
        return new

    def checkpoint_every(self) -> int:
        """Keep every row's state if they fit in ``HISTORY_LIMIT_BYTES``, else every ``K``-th
        (``K ~ sqrt(rows)``), recomputing a block of ``K`` rows when back-tracking reaches it."""
        state_bytes = (self.mmax + 1) * 3 * 2 * 2 * (self.cap + 1) * 8
        if self.rows * state_bytes <= HISTORY_LIMIT_BYTES:
            return 1
        return math.isqrt(self.rows - 1) + 1

    def run(self, every: int = 1) -> tuple[np.ndarray, dict[int, np.ndarray]]:
        """Forward pass: ``final[mode, parity, cost]`` of complete plans and the states before
        every ``every``-th row (checkpoints)."""
        state = np.full((self.mmax + 1, 3, 2, 2, self.cap + 1), NEG)
        history = {}
        for r in range(self.rows):
            if r % every == 0:
                history[r] = state
            state = self._step(r, state)
        after = state[0]
        final = np.full((3, 2, self.cap + 1), NEG)
        final[NONE] = after[NONE, 1]
        final[PARTIAL_EVEN, 0, : self.cap] = after[PARTIAL_EVEN, 1, 0, : self.cap]
        final[PARTIAL_ODD, 1, : self.cap] = after[PARTIAL_ODD, 1, 1, : self.cap]
        return final, history

    def solve(self) -> Solution:
        if self.free_partial_row is not None:
            raise ValueError("solve() needs every pass charged")
        every = self.checkpoint_every()
        final, history = self.run(every)
        mode, par, c = np.unravel_index(int(np.argmax(final)), final.shape)
        value = float(final[mode, par, c])
        if not np.isfinite(value):
            raise RuntimeError("lane optimiser: no feasible plan")  # the empty plan is always feasible
        states = self._states_backwards(history, every, int(mode))  # mode slices [m, e, par, c]
        choices = self._backtrack(states, int(mode), int(par), int(c), value)
        return Solution(self._build_plan(choices), value, True)

    # ------------------------------------------------------------------ reconstruction

    def _states_backwards(self, history: dict[int, np.ndarray], every: int, mode: int | None = None
                          ) -> Iterator[np.ndarray]:
        """The state before each row, last row first, recomputed block by block from the checkpoints.
        With ``mode``, only that mode's slices ``[m, e, par, c]`` (all back-tracking reads), and a
        large problem's blocks computed two at a time, one on the helper thread."""
        starts = range((self.rows - 1) // every * every, -1, -every)
        modes = ALL_MODES if mode is None else 1 << mode

        def block(start: int) -> list[np.ndarray]:
            state = history[start]
            kept = [state if mode is None else state[:, mode].copy()]
            for r in range(start, min(start + every, self.rows) - 1):
                state = self._step(r, state, modes)
                kept.append(state if mode is None else state[:, mode].copy())
            return kept

        if mode is None or not self.threaded or every == 1:
            for start in starts:
                yield from reversed(block(start))
            return
        for i in range(0, len(starts), 2):  # blocks in pairs: this thread and the helper one each
            second = helper_thread().submit(block, starts[i + 1]) if i + 1 < len(starts) else None
            yield from reversed(block(starts[i]))
            if second is not None:
                yield from reversed(second.result())

    def _backtrack(self, states: Iterator[np.ndarray], mode: int, par: int, c: int, value: float) -> list[_Choice]:
        kind, e = 0, 1  # kind: the m_out of the row just processed (0: support ended)
        choices: list[_Choice] = []
        for r, state in zip(range(self.rows - 1, -1, -1), states, strict=True):
            choice, (kind, e, par, c, value) = self._predecessor(r, state, mode, kind, e, par, c, value)
            choices.append(choice)
            if kind == BEFORE:  # the walk starts further down: nothing happens on the rows above
                choices += [_Choice() for _ in range(r)]
                break
        choices.reverse()
        return choices

    def _predecessor(self, r: int, state: np.ndarray, mode: int, kind: int, e: int, par: int, c: int,
                     value: float):
        """The option and state entry row ``r``'s ``value`` came from. The forward pass's float
        operations are repeated exactly, so the match is exact (no tolerance to mistake a near-tie)."""
        is_s = int(r == self.s)
        full = self.full[r]
        if kind == 0 and r != self.s and state[0, e, par, c] + full[0] == value:
            return _Choice(), (0, e, par, c, state[0, e, par, c])
        for end_here, n, pe in self._row_options(r):
            if end_here and (e != 1 or pe != int(mode != NONE)):
                continue
            q = (kind + is_s + end_here) % 2
            need = self._need(n + pe, kind, is_s, end_here)
            prev_e, prev_par = (0 if end_here else e), par ^ (n % 2)
            gains = self._partial_gain(mode, r, n) if pe else None
            for p in range(1, self.cols + 1) if pe else (0,):
                row_cost = n * (self.cols + 1) + p
                gain = gains[p - 1] if pe else None
                for m_in in range(max(1, need), self.mmax + 1):
                    c_prev = c - row_cost - m_in
                    if m_in % 2 != q or c_prev < 0:
                        continue
                    source = state[m_in, prev_e, prev_par, c_prev]
                    if _reaches(source, gain, full[n], value):
                        return _Choice(n, kind, bool(end_here), p), (m_in, prev_e, prev_par, c_prev, source)
                starts = kind >= 1 or (is_s and end_here)
                if (r <= self.s and q == 0 and need <= 0 and starts and prev_e == 0 and prev_par == 0
                        and c == row_cost and _reaches(self.base_before[r], gain, full[n], value)):
                    return _Choice(n, kind, bool(end_here), p), (BEFORE, 0, 0, 0, self.base_before[r])
        raise RuntimeError(f"lane optimiser: no predecessor at row {r}")  # a bug, never bad input

    def _build_plan(self, choices: list[_Choice]) -> LanePlan:
        end = next(r for r, ch in enumerate(choices) if ch.end_here)
        trail = _euler_trail([ch.m_out for ch in choices[:-1]], self.s, end)
        taken = [False] * len(trail)
        taken[0] = self.no_start_pass
        events: list[tuple[int, Pass]] = []
        last = len(trail) - 1
        end_choice = choices[end]
        if end_choice.partial:
            events.append((last, Pass(end, end_choice.partial)))
            taken[last] = True
        elif end_choice.n:
            events.append((last, Pass(end, self.cols)))
            taken[last] = True
        for r, ch in enumerate(choices):
            todo = ch.n - (1 if r == end and not ch.partial and ch.n else 0)
            for t, row in enumerate(trail):
                if todo == 0:
                    break
                if row == r and not taken[t]:
                    taken[t] = True
                    events.append((t, Pass(r, self.cols)))
                    todo -= 1
            if todo:
                raise RuntimeError("lane optimiser: walk cannot host the passes")  # a bug
        events.sort(key=lambda ev: ev[0])
        return LanePlan(tuple(p for _, p in events))


def _reaches(source: float, gain: float | None, row_value: float, value: float) -> bool:
    """Whether ``source`` plus the row's (partial) gain gives ``value``, in the kernel's float order."""
    return (source if gain is None else source + gain) + row_value == value


def _euler_trail(multiplicity: list[int], start: int, end: int) -> list[int]:
    """Rows visited by an Eulerian trail of the path graph with edge multiplicities (Hierholzer)."""
    remaining = list(multiplicity)
    stack, trail = [start], []
    while stack:
        v = stack[-1]
        if v < len(remaining) and remaining[v] > 0:
            remaining[v] -= 1
            stack.append(v + 1)
        elif v > 0 and remaining[v - 1] > 0:
            remaining[v - 1] -= 1
            stack.append(v - 1)
        else:
            trail.append(stack.pop())
    trail.reverse()
    if trail[-1] != end:
        raise RuntimeError("lane optimiser: trail does not end at the end row")  # a bug
    return trail


def row_tables(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``full[r, n] = sum_c values[r, c, n]`` and the partial-pass gains ``gain[r, side, n, p]``."""
    return values.sum(axis=1), _prefix_gains(values)


def _check_values(model: LanesModel, values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    expected = (model.rows, model.cols, model.max_visits + 1)
    if values.shape != expected:
        raise ValueError(f"values has shape {values.shape}, expected {expected}")
    if not np.all(np.isfinite(values)):
        raise ValueError("values must be finite")
    return values


def _check(model: LanesModel, values: np.ndarray) -> np.ndarray:
    values = _check_values(model, values)
    if model.budget < 1:
        raise PlanError(f"budget {model.budget} is too small to measure any cell (one cell needs 1 move)")
    return values


def optimise_lanes(model: LanesModel, values: np.ndarray) -> Solution:
    """The plan maximising ``sum_i values[r, c, k_i]`` for ``model`` (proven optimal).

    ``values`` has shape ``[rows, cols, max_visits + 1]``. Raises :class:`PlanError` when the
    budget cannot measure a single cell (or, with a recovery cell, cannot reach it).

    The whole rectangle, or an area whose runs all span the same columns flown without recovery,
    is the fast case (every edge step 1 move on both sides: the row walk of :class:`_LaneDP` on the
    runs' box); any other area takes the ladder DP (:mod:`.ladder_dp`), whose edge steps may differ
    between the sides and which adds the recovery route.
    """
    values = _check_values(model, values)
    if model.state is None and model.end is None:
        _check(model, values)
    box = _box(model)
    if box is not None and box != (0, model.rows - 1, 0, model.cols - 1):
        return _on_box(model, values, box)
    if model.state is not None:
        return _optimise_continuation(model, values)
    if box is None or model.rows == 1:
        plan, value = _from_outside(model, values, model.start_row, model.start_side, model.budget, False)
        return _verified(model, values, plan, value)
    solution = _LaneDP(model, *row_tables(values)).solve()
    return _verified(model, values, solution.plan, solution.value)


def _box(model: LanesModel) -> tuple[int, int, int, int] | None:
    """``(first row, last row, first col, last col)`` of the runs when they all span the same columns
    and the path ends at its last measured cell (the fast case), else None."""
    if model.end is not None:
        return None
    area = model.area
    if area.is_full:
        return 0, model.rows - 1, 0, model.cols - 1
    first, last = area.run_rows
    starts, ends = area.run_start[first: last + 1], area.run_end[first: last + 1]
    if (starts == starts[0]).all() and (ends == ends[0]).all():
        return first, last, int(starts[0]), int(ends[0])
    return None


def _on_box(model: LanesModel, values: np.ndarray, box: tuple[int, int, int, int]) -> Solution:
    """The fast case on the runs' box: the same DP on the box as a grid of its own, the cells outside
    it unmeasured, the plan's rows shifted back."""
    r0, r1, c0, c1 = box
    state = model.state
    if state is not None:
        visits = None if state.visits is None else np.asarray(state.visits)[r0: r1 + 1, c0: c1 + 1]
        state = dataclasses.replace(state, row=state.row - r0, col=None if state.col is None else state.col - c0,
                                    last_pass_row=None if state.last_pass_row is None else state.last_pass_row - r0,
                                    visits=visits)
    inner = dataclasses.replace(model, rows=r1 - r0 + 1, cols=c1 - c0 + 1, start_row=model.start_row - r0,
                                state=state, geometry=None)
    outside = np.ones(values.shape[:2], bool)
    outside[r0: r1 + 1, c0: c1 + 1] = False
    constant = float(values[..., 0][outside].sum())
    solution = optimise_lanes(inner, values[r0: r1 + 1, c0: c1 + 1])
    plan = LanePlan(tuple(Pass(p.row + r0, p.cells) for p in solution.plan.passes), solution.plan.lead)
    return _verified(model, values, plan, solution.value + constant)


def _verified(model: LanesModel, values: np.ndarray, plan: LanePlan, value: float) -> Solution:
    """Check the plan is feasible and worth what the optimiser said (a mismatch is a bug)."""
    solution = Solution(plan, value, True)
    model.validate(solution.plan)
    achieved = plan_value(model, values, solution.plan)
    if abs(achieved - solution.value) > 1e-7 * max(1.0, abs(achieved)):
        raise RuntimeError(f"lane optimiser: plan value {achieved} != optimum {solution.value}")  # a bug
    return Solution(solution.plan, achieved, True)


def _capped(values: np.ndarray, past: np.ndarray, max_visits: int) -> np.ndarray:
    """``values`` with ``-inf`` (infeasible) past each cell's remaining cap ``max_visits - past``."""
    k = np.arange(values.shape[-1])
    return np.where(k[None, None, :] <= (max_visits - past)[..., None], values, NEG)


def _from_outside(model: LanesModel, capped: np.ndarray, row: int, side: int, budget: int,
                  no_start_pass: bool) -> tuple[LanePlan, float]:
    """Best plan from edge cell ``(row, side)`` within ``budget`` for capped values: enumeration on
    one row with a run, the row walk on the rectangle, the ladder DP on any other area."""
    fresh = dataclasses.replace(model, start_row=row, start_side=side, budget=budget, state=None)
    first, last = fresh.area.run_rows
    if first == last:  # every plan is short: enumerate them
        if no_start_pass:  # (only continuations have just ended a pass) at the edge cell, visits capped
            fresh = fresh.continuation(dataclasses.replace(model.state, used=0, row=row, col=None, side=side,
                                                           last_pass_row=row, visits=None))
        return best_plan(fresh, capped)
    if _box(fresh) is not None:
        if budget < 1:
            return LanePlan(), float(capped[..., 0].sum())
        solution = _LaneDP(fresh, *row_tables(capped), no_start_pass=no_start_pass).solve()
        return solution.plan, solution.value
    plan, value, dp_cost = LadderDP(fresh, capped, row, side, budget, no_start_pass).solve()
    best = None
    if fresh.cost(LanePlan()) <= budget:
        best = (LanePlan(), float(capped[..., 0].sum()))
    if plan is not None:
        if fresh.cost(plan) > dp_cost:  # the trail's walks are never shorter than the model's moves
            raise RuntimeError(f"ladder optimiser: plan costs {fresh.cost(plan)} moves, the DP counted {dp_cost}")
        if best is None or value > best[1]:
            best = (plan, value)
    if best is None:
        raise PlanError(f"budget {budget} cannot reach the recovery cell {model.end}")
    return best


def _optimise_continuation(model: LanesModel, values: np.ndarray) -> Solution:
    """The best continuation from ``model.state``: ``values[..., k]``, ``k`` = further visits."""
    first, last = model.area.run_rows
    if first == last:  # every continuation is short: enumerate them
        plan, value = best_plan(model, values)
        return Solution(plan, value, True)
    state = model.state
    past = model.past_visits()
    capped = _capped(values, past, model.max_visits)
    if not model.in_grid:
        plan, value = _from_outside(model, capped, state.row, state.side, model.remaining,
                                    no_start_pass=state.last_pass_row == state.row)
        return _verified(model, values, plan, value)
    left = model.cells_left()
    lead_cells = model.lead_cells(left)
    # stop within the row after p = 0..left cells ahead (and fly to the recovery cell, if any)
    steps = [float(capped[..., 0].sum())]
    for r, c in lead_cells:
        if not np.isfinite(capped[r, c, 1]):  # the cell is at its cap: the pass cannot go on
            break
        steps.append(steps[-1] + float(capped[r, c, 1] - capped[r, c, 0]))
    feasible = [p for p in range(len(steps)) if model.cost(LanePlan((), p)) <= model.remaining]
    best = None
    if feasible:
        best_lead = max(feasible, key=lambda p: (steps[p], -p))
        best = (LanePlan((), best_lead), steps[best_lead])
    # finish the row, step out, go on as from the far edge cell (last pass = this row)
    budget = model.remaining - left - 1
    if budget >= 1 and len(steps) == left + 1:
        shifted = capped.copy()
        for r, c in lead_cells:
            shifted[r, c] = np.concatenate([capped[r, c, 1:], [NEG]])
        try:
            plan, value = _from_outside(model, shifted, state.row, state.side, budget, no_start_pass=True)
        except PlanError:  # the recovery cell is out of reach from there
            plan, value = LanePlan(), NEG
        if plan.passes and (best is None or value > best[1]):
            best = (LanePlan(plan.passes, left), value)
    if best is None:
        raise PlanError(f"state: the {model.remaining} moves left cannot reach the recovery cell {model.end}")
    return _verified(model, values, *best)


@dataclass(frozen=True)
class RowDecomposition:
    """The optimum as a function of one row's values: ``max_kappa rest[kappa] + row_value(kappa)``.

    ``rest_full[n]``: best value of the other rows when row ``row`` gets ``n`` full passes and no
    partial pass. ``rest_partial[n, side, p]``: the same when a partial pass of ``p`` cells entering
    from ``side`` ends the path on that row (``-inf`` where impossible).
    """

    row: int
    rest_full: np.ndarray  # [M+1]
    rest_partial: np.ndarray  # [M, 2, L+1]; p = 0 unused (-inf); L = the run's length
    run: tuple[int, int] | None = None  # the row's survey cells first..last (None: the whole row)

    def columns(self, cols: int) -> range:
        """The columns a pass over the row measures."""
        return range(cols) if self.run is None else range(self.run[0], self.run[1] + 1)

    def best(self, row_values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Optimal objective and measured-cell mask for a batch of row value tables ``[N, cols, M+1]``
        (compiled: :func:`~.measured_cells.choose_batch`; on a survey area over the run's cells, the
        others never measured)."""
        row_values = np.asarray(row_values, dtype=float)
        if self.run is None:
            return choose_batch(np.ascontiguousarray(row_values), self.rest_full, self.rest_partial)
        inside = np.zeros(row_values.shape[1], bool)
        inside[self.run[0]: self.run[1] + 1] = True
        own = row_values[:, ~inside, 0].sum(axis=1)
        measured = np.zeros(row_values.shape[:2], bool)
        if not inside.any():
            return self.rest_full[0] + own, measured
        best, measured[:, inside] = choose_batch(np.ascontiguousarray(row_values[:, inside]), self.rest_full,
                                                 self.rest_partial)
        return best + own, measured


def decompose_rows(model: LanesModel, values: np.ndarray) -> list[RowDecomposition]:
    """:class:`RowDecomposition` of every row, each given the other rows' values (docs/planning.md
    "Row decomposition").

    A plan splits at the boundary below any row into the part on the rows above and the part on the
    rows below, which meet in the number of moves across the boundary. The DP is symmetric under
    reversing the row order (start row ``rows - 1 - start_row``), so one pass down and one pass up
    give the states above and below every row; each row's forced options are stepped from the state
    above it and met with the state below it: ``O(rows)`` DP steps, not one DP per row and option.
    """
    values = _check(model, values)
    first, last = model.area.run_rows
    if first == last:
        raise PlanError("row decomposition needs at least two rows with survey cells")
    if not model.area.is_full or model.end is not None:
        return _decompose_area(model, values)
    full, gains = row_tables(values)
    down = _LaneDP(model, full, gains)
    mirrored = dataclasses.replace(model, start_row=model.rows - 1 - model.start_row)
    up = _LaneDP(mirrored, full[::-1].copy(), gains[::-1].copy())
    every = up.checkpoint_every()
    _, history = up.run(every)
    with np.errstate(invalid="ignore"):
        tail = np.concatenate([np.cumsum(full[::-1, 0])[::-1][1:], [0.0]])  # rows below r, no visits
    above = np.full((down.mmax + 1, 3, 2, 2, down.cap + 1), NEG)
    out = []
    for r, below in zip(range(model.rows), up._states_backwards(history, every), strict=True):
        out.append(_decompose_at(down, r, above, below, float(tail[r])))
        above = down._step(r, above)
    return out


def _decompose_area(model: LanesModel, values: np.ndarray) -> list[RowDecomposition]:
    """:func:`decompose_rows` on a survey area (:func:`~.ladder_dp.decompose_area`); a row without a
    run is never measured: its rest is the optimum without its own cells."""
    by_row = {r: RowDecomposition(r, full, partial, (int(model.area.run_start[r]), int(model.area.run_end[r])))
              for r, full, partial, _ in decompose_area(model, values)}
    optimum = optimise_lanes(model, values).value
    out = []
    for r in range(model.rows):
        if r not in by_row:
            rest = np.full(model.max_visits + 1, NEG)
            rest[0] = optimum - float(values[r, :, 0].sum())
            by_row[r] = RowDecomposition(r, rest, np.full((model.max_visits, 2, 1), NEG), (0, -1))
        out.append(by_row[r])
    return out


def _decompose_at(dp: _LaneDP, r: int, above: np.ndarray, below: np.ndarray, tail: float) -> RowDecomposition:
    """Row ``r``'s decomposition from the states above it (before the row) and below it (the mirrored
    DP's state before the row: the rows under it, with the moves across the boundary not charged)."""
    m, cols, budget = dp.max_visits, dp.cols, dp.cap - 1
    below_best = np.maximum.accumulate(below, axis=-1)  # by cost: "within a budget of"
    rest_full = np.full(m + 1, NEG)
    rest_partial = np.full((m, 2, cols + 1), NEG)
    zero_gain = np.zeros_like(dp.gains[r])
    ends_here = above.copy()
    ends_here[:, PARTIAL_EVEN:, 1] = NEG  # a partial pass on this row ends the plan: no end above
    low = budget - cols  # the limits budget - p, p = cols..1
    for n in range(m + 1):
        forced = np.full(m + 1, NEG)
        forced[n] = 0.0
        top = dp.step_with(r, above, forced, zero_gain, partial_ok=False, free_partial=False)
        rest_full[n] = _meet(dp, r, top, below, below_best, tail, n == 0)
        if n == m:
            continue
        top = dp.step_with(r, ends_here, forced, zero_gain, partial_ok=True, free_partial=True)
        for mode in (PARTIAL_EVEN, PARTIAL_ODD):
            by_limit = np.full(cols, NEG)  # by_limit[j]: within budget low + j
            for par_top in (0, 1):
                par_below = par_top ^ (mode - PARTIAL_EVEN)
                for moves in range(1, dp.mmax + 1):
                    best_within_each(top[moves, mode, 1, par_top], below_best[moves, mode, 0, par_below],
                                     low - moves, by_limit)
                if dp.s <= r and (par_top == mode - PARTIAL_EVEN):
                    alone = np.maximum.accumulate(top[0, mode, 1, par_top]) + tail
                    for j in range(max(0, -low), cols):
                        by_limit[j] = max(by_limit[j], alone[low + j])
            for p in range(1, min(cols, budget) + 1):
                rest_partial[n, dp.partial_side[mode], p] = by_limit[cols - p]
    return RowDecomposition(r, rest_full, rest_partial)


def _meet(dp: _LaneDP, r: int, top: np.ndarray, below: np.ndarray, below_best: np.ndarray, tail: float,
          may_lie_below: bool) -> float:
    """The best plan from the state after row ``r`` (``top``) and the state below it: plans crossing
    the boundary, plans above it only (the start row above) and, if ``may_lie_below``, below it only."""
    best = NEG
    for mode in (NONE, PARTIAL_EVEN, PARTIAL_ODD):
        limit = dp.cap if mode == NONE else dp.cap - 1  # mode NONE refunds the last exit move
        for par_top in (0, 1):
            for par_below in (0, 1):
                if mode != NONE and par_top ^ par_below != mode - PARTIAL_EVEN:
                    continue
                for end_top in (0, 1):
                    for moves in range(1, min(dp.mmax, limit) + 1):
                        best = max(best, best_within(top[moves, mode, end_top, par_top],
                                                     below_best[moves, mode, 1 - end_top, par_below], limit - moves))
        for par in (0, 1) if mode == NONE else (mode - PARTIAL_EVEN,):
            if dp.s <= r:
                best = max(best, float(top[0, mode, 1, par, : limit + 1].max()) + tail)
            elif may_lie_below:
                best = max(best, float(below[0, mode, 1, par, : limit + 1].max()) + float(dp.base_before[r]))
    return best


