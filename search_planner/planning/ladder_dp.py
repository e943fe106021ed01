"""Exact optimiser for survey areas whose edge moves differ between the sides (docs/planning.md
"Survey areas: the ladder DP").

A plan is a walk over the **ladder** of edge cells: node ``(r, side)`` is row ``r``'s edge cell on
that side, a vertical edge joins the edge cells of adjacent rows on one side (cost
``step_cost(r, r + 1, side)``), a rung is a full pass over row ``r`` (cost ``run_length(r) + 1``),
and the walk ends with a (partial or full) last pass of ``p`` cells and the recovery route (cost
``p + recovery``). Every such walk is a trail through a multigraph whose edge multiplicities are
the DP's choices; the trail exists when the support is connected, every node's degree is even (the
walk's two ends counted as virtual edges) and each node's incidences can be paired without two
passes in a row at one edge cell (the vehicle must turn between them) and without a bounce back
down at a row (``r + 1 -> r -> r + 1``), which only the last row's U-turn may make. The chain DP
over rows holds, per side, the multiplicity of the vertical edge to the next row, whether the two
sides' parts above are joined, whether the last pass is placed, and the cost; so it is exact.
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import TYPE_CHECKING

import numpy as np

from search_planner.planning.base import LanePlan, Pass
from search_planner.planning.ladder_kernel import ladder_step, scratch_size
from search_planner.planning.maxplus import best_within, best_within_each
from search_planner.planning.threads import THREADED_ROW_WORK, cpus, helper_thread

if TYPE_CHECKING:
    from search_planner.planning.lanes import LanesModel

NEG = -np.inf
WEST, EAST = 0, 1
BEFORE, DONE = 0, 1  # the join flag of a boundary no edge crosses: the walk has not begun / has ended


def _increments(values: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        inc = values[..., 1:] - values[..., :-1]
    return np.where(np.isneginf(values[..., 1:]), NEG, inc)


@dataclasses.dataclass
class _Rows:
    """The DP's per-row tables over the rows with a run (index ``i`` = row ``first + i``)."""

    first: int
    length: np.ndarray  # [R] run lengths
    full: np.ndarray  # [R, M+1] the run's value with n visits
    gain: list  # gain[i][side, n, p], p = 0..L: what a last pass of p cells adds on top of n
    term_cost: list  # term_cost[i][side, p]: moves of a last pass of p cells plus the recovery route
    step: np.ndarray  # [R-1, 2] vertical edge costs per side
    constant: float  # the value of the cells no pass measures


def _tables(model: LanesModel, values: np.ndarray) -> _Rows:
    area = model.area
    first, last = area.run_rows
    rows = range(first, last + 1)
    survey = area.survey
    constant = float(np.where(survey, 0.0, values[..., 0]).sum())
    length, full, gain, term_cost = [], [], [], []
    home = None if model.end is None else area.recovery_distance(model.end)  # moves to the recovery cell
    for r in rows:
        cells = values[r, area.run_start[r]: area.run_end[r] + 1]  # [L, M+1]
        length.append(cells.shape[0])
        with np.errstate(invalid="ignore"):
            full.append(cells.sum(axis=0))
        inc = _increments(cells)  # [L, M]
        zero = np.zeros((1, inc.shape[1]))
        west = np.concatenate([zero, np.cumsum(inc, axis=0)])
        east = np.concatenate([zero, np.cumsum(inc[::-1], axis=0)])
        gain.append(np.stack([west.T, east.T]))  # [2, M, L+1]
        cost = np.zeros((2, cells.shape[0] + 1), dtype=np.int64)
        moves = np.arange(1, cells.shape[0] + 1)
        # the route home from each cell of the run (home's columns count from -1), in the order passed
        run = slice(area.run_start[r] + 1, area.run_end[r] + 2)
        back_w = np.zeros(cells.shape[0], dtype=np.int64) if home is None else home[r, run]
        for side, back in ((WEST, back_w), (EAST, back_w[::-1])):
            cost[side, 1:] = np.where(back >= 0, moves + back, np.iinfo(np.int64).max // 4)
        term_cost.append(cost)
    step = np.array([[area.step_cost(r, r + 1, s) for s in (WEST, EAST)] for r in rows[:-1]], dtype=np.int64)
    widest = max(length) + 1
    gain = [_padded(g, widest, NEG) for g in gain]
    term_cost = [_padded(c, widest, np.iinfo(np.int64).max // 4) for c in term_cost]
    gain = [_undominated(g, c) for g, c in zip(gain, term_cost, strict=True)]
    return _Rows(first, np.array(length), np.array(full), gain, term_cost, step.reshape(-1, 2), constant)


def _padded(table: np.ndarray, width: int, fill) -> np.ndarray:
    """``table`` with its last axis filled up to ``width`` with ``fill`` (np.pad took half the tables' time)."""
    out = np.full(table.shape[:-1] + (width,), fill, dtype=table.dtype)
    out[..., : table.shape[-1]] = table
    return out


def _undominated(gain: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """``gain[side, n, p]`` with ``-inf`` for each last-pass length ``p`` that another length of the
    same side beats: no more costly and worth at least as much on top of the same ``n`` passes.

    Exact: the last pass is a dangling edge, so changing its length changes only the plan's value and
    cost, and every reader of the DP's state takes its best value within a cost (the final maximum
    over costs, the row decomposition's meets), which the dominated lengths never improve."""
    out = np.full_like(gain, NEG)
    for side, n in itertools.product((WEST, EAST), range(gain.shape[1])):
        order = np.lexsort((-gain[side, n, 1:], cost[side, 1:])) + 1  # by cost, then the most valuable first
        ranked = gain[side, n, order]
        before = np.concatenate([[NEG], np.maximum.accumulate(ranked)[:-1]])
        keep = order[ranked > before]
        out[side, n, keep] = gain[side, n, keep]
    return out


def _groups(links: list[tuple[str, str]], nodes: list[str]) -> dict[str, str]:
    """Each of ``nodes``'s component representative under ``links`` (a tiny union-find)."""
    parent = {x: x for x in "uvWE"}

    def find(x: str) -> str:
        while parent[x] != x:
            x = parent[x]
        return x

    for x, y in links:
        parent[find(x)] = find(y)
    return {x: find(x) for x in nodes}


def _further_visits(area, values: np.ndarray, row: int) -> int:
    """The most further visits any cell of ``row``'s run may have (values past a cap are ``-inf``)."""
    cells = values[row, area.run_start[row]: area.run_end[row] + 1]
    return int(np.isfinite(cells).sum(axis=-1).max()) - 1


def _join_table() -> dict:
    """``(up_w, up_e, flag, down_w, down_e, rung, act_w, act_e) -> new flag`` (absent: not allowed).

    ``u``/``v`` are the parts above on the west/east side, ``W``/``E`` this row's edge cells; every
    part must reach the next row, unless it is the whole walk, which then ends here (DONE)."""
    table = {}
    for key in itertools.product((0, 1), repeat=8):
        up_w, up_e, flag, down_w, down_e, rung, act_w, act_e = key
        if (up_w and not act_w) or (up_e and not act_e) or (down_w and not act_w) or (down_e and not act_e):
            continue
        if rung and not (act_w and act_e):
            continue
        if not up_w and not up_e and flag == DONE:
            if not (act_w or act_e):
                table[key] = DONE
            continue
        links = [link for link, on in ((("u", "W"), up_w), (("v", "E"), up_e), (("u", "v"), up_w and up_e and flag),
                                       (("W", "E"), rung)) if on]
        present = [x for x, on in (("u", up_w), ("v", up_e), ("W", act_w), ("E", act_e)) if on]
        root = _groups(links, [*present, "W", "E"])
        groups = {root[x] for x in present}
        if not groups:
            table[key] = BEFORE
            continue
        ported = {root[x] for x, on in (("W", down_w), ("E", down_e)) if on}
        if groups - ported:
            if len(groups) == 1 and not ported:
                table[key] = DONE
            continue
        table[key] = int(down_w and down_e and root["W"] == root["E"])
    return table


JOIN = _join_table()
JOIN_ARRAY = np.full(256, -1, dtype=np.int8)
for _key, _flag in JOIN.items():
    JOIN_ARRAY[int("".join(map(str, _key)), 2)] = _flag
# the two threads' split of a row (LadderDP._helper_jobs), in units of one last-pass length's
# convolution: a job's aggregation and the maximum of the two outputs (measured on survey_box)
JOB_LENGTHS, MERGE_LENGTHS = 40, 80
HISTORY_LIMIT_BYTES = 192 * 2**20  # states kept for back-tracking; beyond, every K-th and recomputed


def full_axis(halves: np.ndarray, n_c: int) -> np.ndarray:
    """A state stored by parity (``[..., q, j]``: cost ``2 j + q``) on the plain cost axis ``[..., c]``."""
    out = np.empty(halves.shape[:-2] + (n_c,))
    out[..., 0::2] = halves[..., 0, : (n_c + 1) // 2]
    out[..., 1::2] = halves[..., 1, : n_c // 2]
    return out


def value_at(state, a: int, b: int, flag: int, placed: int, c: int) -> float:
    """``state``'s value at cost ``c`` (a state stored by parity, or its :class:`_Reachable` part)."""
    if isinstance(state, _Reachable):
        return state[a, b, flag, placed, c]
    return state[a, b, flag, placed, c % 2, c // 2]


class _Reachable:
    """A DP state's halves ``[a, b, flag, placed, parity]`` with a reachable cost (the others all
    ``-inf``), read ``kept[a, b, flag, placed, c]``: about a sixth of its memory. ``first``: each
    half's first finite index as the kernel found it (``n_c``: none), else the state is read."""

    def __init__(self, state: np.ndarray, first: np.ndarray | None = None, n_c: int = 0) -> None:
        if first is None:
            live = state.max(axis=-1) > NEG
        else:
            live = first.reshape(state.shape[:-1]) < n_c
        self.at = np.full(live.shape, -1)  # each half's row in ``blocks`` (-1: none reachable)
        self.at[live] = np.arange(int(live.sum()))
        self.blocks = state[live]  # one copy of them all (a copy per block took longer than a DP row)

    def __getitem__(self, index: tuple[int, int, int, int, int]) -> float:
        c = index[4]
        at = self.at[index[:4] + (c % 2,)]
        return NEG if at < 0 else self.blocks[at, c // 2]


class LadderDP:
    """The ladder DP for ``model``'s area from edge cell ``(row, side)`` within ``budget`` moves, on
    ``values[r, c, k]`` (``-inf``: past a cell's cap). ``no_start_pass``: the vehicle has just ended
    a pass over ``row`` there, so re-running it needs a U-turn."""

    def __init__(self, model: LanesModel, values: np.ndarray, row: int, side: int, budget: int,
                 no_start_pass: bool = False, reverse: bool = False) -> None:
        self.t = _tables(model, values)
        self.n_rows = len(self.t.length)
        self.start = (row - self.t.first, side)
        self.reverse = reverse  # the rows last first (the row decomposition's pass up)
        if reverse:
            t = self.t
            self.t = _Rows(t.first, t.length[::-1].copy(), t.full[::-1].copy(), t.gain[::-1], t.term_cost[::-1],
                           t.step[::-1].copy(), t.constant)
            self.start = (self.n_rows - 1 - self.start[0], side)
        self.budget = budget
        self.no_start_pass = no_start_pass
        self.max_visits = values.shape[-1] - 1
        # enough: an edge used more often can drop two crossings and stay a walk (docs/planning.md);
        # next to a start that has just ended a pass, the start counts as one more pass there
        self.k = self.max_visits + 1
        if no_start_pass:
            self.k = max(self.k, _further_visits(model.area, values, row) + 2)
        self.history: dict[int, np.ndarray] = {}
        self.keep_all = False
        self._work: tuple[np.ndarray, ...] | None = None
        self._shares: dict[int, np.ndarray] = {}  # each row's helper jobs (_helper_jobs: the row's tables only)
        self.threaded = int(self.t.length.max()) * (budget + 1) >= THREADED_ROW_WORK and cpus() >= 2

    # ------------------------------------------------------------------ node rules

    def _node_ok(self, i: int, side: int, up: int, down: int, n: int, term: bool) -> bool:
        """Whether edge cell ``(i, side)`` with ``up``/``down`` vertical edges, ``n`` passes and the
        last pass (``term``) has an even degree and a pairing of its incidences (the rule of the
        pass down, which back-tracking follows; the kernel's :func:`~.ladder_kernel._bounds` is the
        same rule as bounds)."""
        here = int(self.start == (i, side))
        passes = n + int(term) + (here if self.no_start_pass else 0)
        degree = up + down + n + int(term) + here
        if degree % 2 or 2 * passes > degree:
            return False
        bounce_ok = i + 1 == self.n_rows - 1  # r + 1 -> r -> r + 1: only the last row's U-turn
        return bounce_ok or 2 * down <= degree

    def _active(self, i: int, side: int, up: int, down: int, n: int, term: bool) -> bool:
        return up + down + n + int(term) + int(self.start == (i, side)) > 0

    def _options(self, i: int):
        """(n, terminal side or None) of row ``i``: the rows without the last pass first."""
        for n in range(self.max_visits + 1):
            yield n, None
        for n in range(self.max_visits):
            yield n, WEST
            yield n, EAST

    def step(self, i: int, state: np.ndarray, full: np.ndarray | None = None, gain: np.ndarray | None = None,
             cost: np.ndarray | None = None, variants: int = 0b111, out: np.ndarray | None = None) -> np.ndarray:
        """The state ``[a, b, flag, placed, parity, cost // 2]`` after row ``i`` from the one before it (compiled:
        :func:`~.ladder_kernel.ladder_step`), in ``out`` if given; ``full``/``gain``/``cost`` replace
        the row's tables, and only the ``variants`` (bit 0: no last pass here, bits 1, 2: the last
        pass from west / east)."""
        if out is None:
            new = np.full(state.shape, NEG)
        else:
            new = out
            new.fill(NEG)
        last = i == self.n_rows - 1
        step = self.t.step[i] if not last else np.zeros(2, dtype=np.int64)
        # the last row's U-turn via the row before it: two edges up meet there (in-edges when reversed)
        out_ok, in_ok = (True, i == 1) if self.reverse else (i + 1 == self.n_rows - 1, True)
        args = (state, self.t.full[i] if full is None else full, self.t.gain[i] if gain is None else gain,
                self.t.term_cost[i] if cost is None else cost, int(self.t.length[i]), self.budget + 1,
                int(step[0]), int(step[1]),
                int(self.start == (i, WEST)), int(self.start == (i, EAST)), self.no_start_pass, out_ok, in_ok,
                0 if last else self._out_limit(i), JOIN_ARRAY)
        mine, helper, other, first, first_other = self._buffers(state.shape)
        jobs = np.zeros((3, self.max_visits + 1), dtype=np.bool_)  # (variant, n)
        for variant in range(3):
            jobs[variant] = (variants >> variant) & 1
        if not self.threaded or variants != 0b111:
            ladder_step(new, *args, jobs, mine, first)
            return new
        if i not in self._shares:
            self._shares[i] = self._helper_jobs(i)
        theirs = self._shares[i]  # last passes only: ``other``'s states not placed stay -inf
        other[:, :, :, 1].fill(NEG)
        job = helper_thread().submit(ladder_step, other, *args, theirs, helper, first_other)
        ladder_step(new, *args, jobs & ~theirs, mine, first)
        job.result()
        np.minimum(first, first_other, out=first)
        return np.maximum(new, other, out=new)  # (contiguous: faster than over the placed half alone)

    def _helper_jobs(self, i: int) -> np.ndarray:
        """The helper thread's share of row ``i``: last-pass jobs ``(side, n)`` given, largest first,
        to the thread with less work so far, a job's work being about ``JOB_LENGTHS`` plus its
        undominated lengths (the main thread starts with the jobs without a last pass and the
        maximum of the two outputs, ``MERGE_LENGTHS``)."""
        live = np.isfinite(self.t.full[i])
        mine = MERGE_LENGTHS + JOB_LENGTHS * int(live.sum())
        theirs = 0
        share = np.zeros((3, self.max_visits + 1), dtype=np.bool_)
        kept = np.isfinite(self.t.gain[i][:, :, 1:]).sum(axis=-1)  # [side, n]
        work = sorted(((JOB_LENGTHS + int(kept[side, n]), side, n) for side in (WEST, EAST)
                       for n in range(self.max_visits) if live[n]), reverse=True)
        for size, side, n in work:
            if theirs <= mine:
                share[1 + side, n] = True
                theirs += size
            else:
                mine += size
        return share

    def _buffers(self, shape: tuple) -> tuple[np.ndarray, ...]:
        """The kernel's work buffers (one per thread), the helper thread's output and the first finite
        index of each cost row of the last step's output (``first``) and of the helper's, made once."""
        if self._work is None or self._work[2].shape != shape:
            size, rows = scratch_size(shape[0], shape[-1]), int(np.prod(shape[:-1]))
            self._work = (np.empty(size), np.empty(size), np.full(shape, NEG), np.empty(rows, np.int64),
                          np.empty(rows, np.int64))
        return self._work

    def _out_limit(self, i: int) -> int:
        """The most edges between rows ``i`` and ``i + 1`` an optimum needs: ``max_visits + 1``, up
        to one more next to a start that has just ended a pass (its start counts as a pass there)."""
        return self.k if self.start[0] in (i, i + 1) else self.max_visits + 1

    def every(self) -> int:
        """Keep every row's state if they fit in ``HISTORY_LIMIT_BYTES``, else every ``K``-th."""
        if self.keep_all:
            return 1
        state_bytes = (self.k + 1) ** 2 * 4 * (self.budget + 1) * 8
        return 1 if self.n_rows * state_bytes <= HISTORY_LIMIT_BYTES else int(np.sqrt(self.n_rows - 1)) + 1

    def run(self) -> np.ndarray:
        state = np.full((self.k + 1, self.k + 1, 2, 2, 2, (self.budget + 2) // 2), NEG)  # by parity
        state[0, 0, BEFORE, 0, 0, 0] = 0.0
        self.history = {}
        every = self.every()
        # every row's state kept for back-tracking only: its reachable blocks, the DP in two buffers
        kept = every == 1 and not self.keep_all
        spare = np.empty_like(state) if kept else None
        first = None  # the first finite index of each of the state's cost rows (the last step's)
        for i in range(self.n_rows):
            if i % every == 0:
                self.history[i] = _Reachable(state, first, self.budget + 1) if kept else state
            new = self.step(i, state, out=spare)
            first = self._work[3]
            if kept:
                spare = state
            state = new
        return state

    def states_backwards(self):
        """The state before each row, last row first (recomputed block by block from the kept ones)."""
        every = self.every()
        for start in range((self.n_rows - 1) // every * every, -1, -every):
            block = [self.history[start]]
            for i in range(start, min(start + every, self.n_rows) - 1):
                block.append(self.step(i, block[-1]))
            yield from reversed(block)

    # ------------------------------------------------------------------ back-tracking

    def solve(self) -> tuple[LanePlan | None, float, int]:
        """The best non-empty plan, its value and the DP's cost of it (None, -inf, 0 if none)."""
        final = full_axis(self.run()[0, 0, DONE, 1], self.budget + 1)
        c = int(np.argmax(final))
        value = float(final[c])
        if not np.isfinite(value):
            return None, NEG, 0
        choices = self._backtrack(c, value)
        return self._plan(choices), value + self.t.constant, c

    def _backtrack(self, c: int, value: float) -> list[tuple]:
        """Per row: (n, terminal side, p, up_w, up_e, down_w, down_e)."""
        a2, b2, flag2, placed2 = 0, 0, DONE, 1
        out = []
        for i, state in zip(range(self.n_rows - 1, -1, -1), self.states_backwards(), strict=True):
            found = self._predecessor(i, state, a2, b2, flag2, placed2, c, value)
            if found is None:
                raise RuntimeError(f"ladder optimiser: no predecessor at row {i}")  # a bug, never bad input
            n, term, p, a, b, flag, placed, c, value = found
            out.append((n, term, p, a, b, a2, b2))
            a2, b2, flag2, placed2 = a, b, flag, placed
        out.reverse()
        return out

    def _predecessor(self, i: int, state: np.ndarray, a2: int, b2: int, flag2: int, placed2: int, c: int,
                     value: float):
        k = self.k
        last = i == self.n_rows - 1
        step = self.t.step[i] if not last else np.zeros(2, dtype=np.int64)
        length = int(self.t.length[i])
        for n, term in self._options(i):
            if term is not None and placed2 != 1:
                continue
            row_value = float(self.t.full[i, n])
            if not np.isfinite(row_value):
                continue
            move = n * (length + 1) + a2 * int(step[0]) + b2 * int(step[1])
            for a, b in itertools.product(range(k + 1), range(k + 1)):
                if not (self._node_ok(i, WEST, a, a2, n, term == WEST)
                        and self._node_ok(i, EAST, b, b2, n, term == EAST)):
                    continue
                act_w = self._active(i, WEST, a, a2, n, term == WEST)
                act_e = self._active(i, EAST, b, b2, n, term == EAST)
                for flag in (0, 1):
                    key = (int(a > 0), int(b > 0), flag, int(a2 > 0), int(b2 > 0), int(n > 0), int(act_w), int(act_e))
                    if JOIN.get(key) != flag2:
                        continue
                    if term is None:
                        prev = c - move
                        if prev >= 0 and value_at(state, a, b, flag, placed2, prev) + row_value == value:
                            return n, None, 0, a, b, flag, placed2, prev, value_at(state, a, b, flag, placed2, prev)
                        continue
                    gains, costs = self.t.gain[i][term, n], self.t.term_cost[i][term]
                    for p in range(1, length + 1):
                        prev = c - move - int(costs[p])
                        if prev < 0 or not np.isfinite(gains[p]):
                            continue
                        source = value_at(state, a, b, flag, 0, prev)
                        if (source + gains[p]) + row_value == value:
                            return n, term, p, a, b, flag, 0, prev, source
        return None

    # ------------------------------------------------------------------ the trail

    def _plan(self, choices: list[tuple]) -> LanePlan:
        """The passes of a trail through the chosen multigraph (a pairing at every node, the closed
        trails it makes joined at shared nodes)."""
        edges: list[tuple] = []  # (node_u, node_v, kind, payload)
        start_v, term_v = ("start",), ("term",)
        node_start = self.start
        edges.append((start_v, node_start, "S", None))
        for i, (n, term, p, _a, _b, down_w, down_e) in enumerate(choices):
            for _ in range(n):
                edges.append(((i, WEST), (i, EAST), "R", i))
            if term is not None:
                edges.append(((i, term), term_v, "T", (i, p)))
            for side, down in ((WEST, down_w), (EAST, down_e)):
                for _ in range(down):
                    edges.append(((i, side), (i + 1, side), "V", None))
        edges.append((term_v, start_v, "X", None))
        trail = _euler(edges, self._kind_at)
        passes = []
        for index, _forward in trail:
            _u, _v, kind, payload = edges[index]
            if kind == "R":
                passes.append(Pass(self.t.first + payload, int(self.t.length[payload])))
            elif kind == "T":
                i, p = payload
                passes.append(Pass(self.t.first + i, int(p)))
        return LanePlan(tuple(passes))

    def _kind_at(self, node: tuple, edge: tuple, end: int) -> str:
        """The pairing type of an incidence: 'N' (a pass), 'B' (down, restricted), 'free'."""
        kind = edge[2]
        if kind in ("R", "T"):
            return "N"
        if kind == "S":
            return "N" if self.no_start_pass else "free"
        if kind == "V" and node == edge[0] and edge[0][0] + 1 != self.n_rows - 1:
            return "B"  # the edge goes down from this node
        return "free"


def _euler(edges: list[tuple], kind_at) -> list[tuple[int, bool]]:
    """An Euler circuit of ``edges`` starting with edge 0, pairing incidences at every node so that
    no two of one restricted type meet ('N' with 'N', 'B' with 'B'): ``(edge index, forward)``."""
    at: dict = {}
    for index, (u, v, _kind, _payload) in enumerate(edges):
        at.setdefault(u, []).append((index, 0))
        at.setdefault(v, []).append((index, 1))
    partner: dict = {}
    for node, items in at.items():
        def rank(item, node=node):
            edge = edges[item[0]]
            kind = kind_at(node, edge, item[1])
            return {"N": 0, "B": 1}.get(kind, 2)
        ordered = sorted(items, key=rank)
        half = len(ordered) // 2
        for j in range(half):
            partner[ordered[j]] = ordered[j + half]
            partner[ordered[j + half]] = ordered[j]

    def cycles() -> dict:
        label, count = {}, 0
        for start in partner:
            if start in label:
                continue
            item = start
            while item not in label:
                label[item] = count
                other = (item[0], 1 - item[1])
                label[other] = count
                item = partner[other]
            count += 1
        return label

    def allowed(node, x, y) -> bool:
        kx = kind_at(node, edges[x[0]], x[1])
        ky = kind_at(node, edges[y[0]], y[1])
        return not (kx == ky and kx in ("N", "B"))

    while True:
        label = cycles()
        if len(set(label.values())) <= 1:
            break
        merged = False
        for node, items in at.items():
            seen = {}
            for item in items:
                seen.setdefault(label[item], item)
            if len(seen) < 2:
                continue
            (x1, x2) = list(seen.values())[:2]
            y1, y2 = partner[x1], partner[x2]
            if allowed(node, x1, x2) and allowed(node, y1, y2):
                pairs = ((x1, x2), (y1, y2))
            else:
                pairs = ((x1, y2), (x2, y1))
            for p, q in pairs:
                partner[p], partner[q] = q, p
            merged = True
            break
        if not merged:
            raise RuntimeError("ladder optimiser: the chosen edges are not connected")  # a bug
    # walk from edge 0 leaving the start node (its end 0)
    trail = []
    item = (0, 0)
    for _ in range(len(edges)):
        trail.append((item[0], item[1] == 0))
        other = (item[0], 1 - item[1])
        item = partner[other]
    return trail


# ---------------------------------------------------------------------- the row decomposition

def decompose_area(model: LanesModel, values: np.ndarray) -> list[tuple[int, np.ndarray, np.ndarray, float]]:
    """Per row with a run: ``(row, rest_full [M+1], rest_partial [M, 2, L+1], own)`` of
    :class:`~.lane_optimizer.RowDecomposition`, ``p`` counting the run's cells from ``side``, and
    ``own`` the value of the row's cells outside its run (never measured).

    One pass down keeps the state before every row, one pass up (the rows in reverse order, whose
    node rule mirrors the U-turn's) the state of the rows below it; each forced option of a row is
    stepped from the state above and met with the state below, the edges across the boundary
    counted once (both passes charge them) and the two parts' joins combined."""
    row, side, budget = model.start_row, model.start_side, model.budget
    down = LadderDP(model, values, row, side, budget)
    up = LadderDP(model, values, row, side, budget, reverse=True)
    down.keep_all = up.keep_all = True
    down.run()
    up.run()
    t, n_rows, m = down.t, down.n_rows, down.max_visits
    survey = model.area.survey
    out = []
    for i in range(n_rows):
        r = t.first + i
        above, below = down.history[i], up.history[n_rows - 1 - i]
        below_best = np.maximum.accumulate(full_axis(below, budget + 1), axis=-1)
        extra = (0, 0) if i == n_rows - 1 else (int(t.step[i, 0]), int(t.step[i, 1]))
        length = int(t.length[i])
        own = float(np.where(survey[r], 0.0, values[r, :, 0]).sum())
        constant = t.constant - own
        rest_full = np.full(m + 1, NEG)
        rest_partial = np.full((m, 2, length + 1), NEG)
        for n in range(m + 1):
            forced = np.full(m + 1, NEG)
            forced[n] = 0.0
            top = down.step(i, above, full=forced, variants=0b001)
            rest_full[n] = _meet(top, below_best, budget, extra, placed_top=None) + constant
            if n == m:
                continue
            for side in (WEST, EAST):
                gain = np.full_like(t.gain[i], NEG)
                gain[side, n, 1] = 0.0
                cost = np.zeros_like(t.term_cost[i])
                top = down.step(i, above, full=forced, gain=gain, cost=cost, variants=0b010 << side)
                costs = t.term_cost[i][side, 1: length + 1]
                limits = _meet_each(top, below_best, budget, extra, costs)
                rest_partial[n, side, 1:] = limits + constant
        out.append((r, rest_full, rest_partial, own))
    return out


def _pairs(top: np.ndarray, placed_top: int | None, n_c: int):
    """``(a, b, flag below, placed below, top's block on the plain cost axis)`` that join into one walk
    with one last pass, where the block above has a reachable cost."""
    k1 = top.shape[0]
    for a, b in itertools.product(range(k1), range(k1)):
        for g_top, g_below in itertools.product((0, 1), (0, 1)):
            if a == 0 and b == 0:
                if {g_top, g_below} != {BEFORE, DONE}:
                    continue
            elif a > 0 and b > 0:
                if not (g_top or g_below):
                    continue
            elif g_top or g_below:
                continue
            for e_top in (0, 1) if placed_top is None else (placed_top,):
                if top[a, b, g_top, e_top].max() > NEG:
                    yield a, b, g_below, 1 - e_top, full_axis(top[a, b, g_top, e_top], n_c)


def _meet(top: np.ndarray, below_best: np.ndarray, budget: int, extra: tuple[int, int],
          placed_top: int | None) -> float:
    """The best walk of a part above (``top``, by parity, the boundary's edges charged) and one below."""
    best = NEG
    for a, b, g_below, e_below, above in _pairs(top, placed_top, below_best.shape[-1]):
        limit = budget + a * extra[0] + b * extra[1]
        best = max(best, best_within(above, below_best[a, b, g_below, e_below], limit))
    return best


def _meet_each(top: np.ndarray, below_best: np.ndarray, budget: int, extra: tuple[int, int],
               costs: np.ndarray) -> np.ndarray:
    """:func:`_meet` with the last pass in ``top``, once per length ``p`` of it costing ``costs[p - 1]``."""
    out = np.full(costs.shape[0], NEG)
    for a, b, g_below, e_below, above in _pairs(top, 1, below_best.shape[-1]):
        base = budget + a * extra[0] + b * extra[1]
        limits = base - costs
        low = int(max(limits.min(), 0))
        by_limit = np.full(int(max(limits.max(), 0)) - low + 1, NEG)
        best_within_each(above, below_best[a, b, g_below, e_below], low, by_limit)
        ok = limits >= 0
        out[ok] = np.maximum(out[ok], by_limit[limits[ok] - low])
    return out
