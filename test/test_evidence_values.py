"""Evidence-conditioned value tables (docs/replanning.md §Values) against explicit enumeration.

The references below enumerate z-sequences (truncated where the dropped mass is < 1e-12) and
y-sequences one by one, straight from the definitions: no evidence classes, no multisets.
"""

import itertools
import math

import numpy as np
import pytest

from search_planner.model.cell_evidence import CellEvidence
from search_planner.model.scenario import load_scenario
from search_planner.model.sensor_model import SensorModel
from search_planner.planning.objectives import combined_entropy_values, combined_values, search_values
from search_planner.planning.planner import METHODS_OF, Planner
from test.reference import bayes_estimate, lik

Z_MAX = 25  # small's largest F is 0.3: P(z > 25) < 0.3**26 / 0.7 < 1e-13 per visit

# cell -> (z's, y's) of the non-empty evidence used below
EVIDENCE = {0: ([1, 0], [1]), 5: ([2], []), 7: ([], [0, 0]), 10: ([0], [1, 0])}


def _small_with_evidence():
    s = load_scenario("small")
    ev = CellEvidence.empty(s)
    for cell, (zs, ys) in EVIDENCE.items():
        if zs:
            ev.add_search(s, np.full(len(zs), cell), np.array(zs))
        if ys:
            ev.add_environment(s, np.full(len(ys), cell), np.array(ys))
    return s, ev


def entropy(p):
    return -sum(v * math.log(v) for v in p if v > 0)


class Cell:
    """One cell's joint posterior P(x, w | Z, Y) and its predictions, by plain loops."""

    def __init__(self, s, prior_env, zs, ys):
        self.s = s
        self.X = range(s.max_count + 1)
        self.W = range(s.n_env)
        self.px = list(s.object_prior)
        self.pw = list(prior_env)
        self.zs, self.ys = list(zs), list(ys)

    def lz(self, zs, x, j):
        return math.prod(lik(z, x, self.s.detection[j], self.s.false_alarm[j]) for z in zs)

    def ly(self, ys, j):
        return math.prod(self.s.env_sensor[y][j] for y in ys)

    def joint(self, zs, ys):
        """P(x, w, zs, ys | Z, Y) un-normalised by P(Z, Y): dict (x, j) -> mass."""
        return {(x, j): self.px[x] * self.pw[j] * self.lz(self.zs + zs, x, j) * self.ly(self.ys + ys, j)
                for x in self.X for j in self.W}

    def norm(self):
        return sum(self.joint([], []).values())

    def obj_given_env(self, zs, j):
        w = [self.px[x] * self.lz(self.zs + zs, x, j) for x in self.X]
        t = sum(w)
        return [v / t for v in w]

    def env_given_y(self, ys):
        w = [self.pw[j] * self.ly(self.ys + ys, j) for j in self.W]
        t = sum(w)
        return [v / t for v in w]

    def predictive(self, zs, ys):
        return sum(self.joint(zs, ys).values()) / self.norm()

    def accuracy(self, k):
        total = 0.0
        for j, pj in enumerate(self.env_given_y([])):
            q = self.obj_given_env([], j)
            for seq in itertools.product(range(Z_MAX + 1), repeat=k):
                total += pj * max(q[x] * self.lz(seq, x, j) for x in self.X)
        return total

    def _sequences(self, k):
        return itertools.product(itertools.product(range(Z_MAX + 1), repeat=k),
                                 itertools.product(self.W, repeat=k))

    def combined(self, k):
        total = 0.0
        for zs, ys in self._sequences(k):
            zs, ys = list(zs), list(ys)
            post = [self.obj_given_env(zs, j) for j in self.W]
            w = [max(p) for p in post]
            est = bayes_estimate(self.env_given_y(ys), w, self.s.over, self.s.under)
            total += self.predictive(zs, ys) * w[est]
        return total

    def mixture(self, zs, ys):
        e = self.env_given_y(ys)
        post = [self.obj_given_env(zs, j) for j in self.W]
        return [sum(e[j] * post[j][x] for j in self.W) for x in self.X]

    def object_gain(self, k):
        after = sum(self.predictive(list(zs), list(ys)) * entropy(self.mixture(list(zs), list(ys)))
                    for zs, ys in self._sequences(k))
        return entropy(self.mixture([], [])) - after

    def environment_gain(self, k):
        after = 0.0
        for ys in itertools.product(self.W, repeat=k):
            after += self.predictive([], list(ys)) * entropy(self.env_given_y(list(ys)))
        return entropy(self.env_given_y([])) - after


@pytest.fixture(scope="module")
def setup():
    s, ev = _small_with_evidence()
    model = SensorModel.for_scenario(s)
    cells = {i: Cell(s, s.env_prior[i], *EVIDENCE.get(i, ([], []))) for i in (0, 1, 5, 7, 10)}
    return s, ev, model, cells


@pytest.mark.parametrize("cell", [0, 1, 5, 7, 10])
def test_anticipated_accuracy_given_evidence(setup, cell):
    s, ev, model, cells = setup
    table = np.exp(search_values(model, s.env_prior, 2, ev))
    for k in range(3):
        assert table[cell, k] == pytest.approx(cells[cell].accuracy(k), abs=1e-11)


@pytest.mark.parametrize("cell", [0, 5, 7, 10])
def test_combined_accuracy_given_evidence(setup, cell):
    s, ev, model, cells = setup
    table = np.exp(combined_values(model, s.env_prior, 2, ev))
    for k in range(3):
        assert table[cell, k] == pytest.approx(cells[cell].combined(k), abs=1e-11)


@pytest.mark.parametrize("cell", [0, 5, 7, 10])
def test_entropy_values_given_evidence(setup, cell):
    s, ev, model, cells = setup
    groups = model.evidence_groups(ev, s.env_prior)
    for k in range(3):
        jx = model.object_entropy_gain_given(groups, s.env_prior, k)[cell]
        je = model.environment_entropy_gain_given(groups, s.env_prior, k)[cell]
        assert jx == pytest.approx(cells[cell].object_gain(k) if k else 0.0, abs=1e-11)
        assert je == pytest.approx(cells[cell].environment_gain(k) if k else 0.0, abs=1e-11)
    table = combined_entropy_values(model, s.env_prior, 2, 0.5, ev)
    ref = cells[cell]
    assert table[cell, 2] == pytest.approx(ref.object_gain(2) + 0.5 * ref.environment_gain(2), abs=1e-11)


def test_no_env_ignores_environment_evidence(setup):
    s, ev, model, cells = setup
    planner = Planner(s, model)
    table = np.exp(planner.cell_values("search", "no-env", s.env_prior, evidence=ev))
    # cell 7 has only y's: for no-env it is a fresh cell; cell 0 keeps its z's but its prior p(i)
    fresh = model.anticipated_accuracy(s.env_prior)
    assert np.array_equal(table[7], fresh[7, :3])
    ref = Cell(s, s.env_prior[0], EVIDENCE[0][0], [])
    assert table[0, 2] == pytest.approx(ref.accuracy(2), abs=1e-11)


@pytest.mark.parametrize("name", ["paper", "small"])
def test_empty_evidence_gives_todays_tables_exactly(name):
    s = load_scenario(name)
    planner = Planner(s)
    empty = CellEvidence.empty(s)
    for vehicle, methods in METHODS_OF.items():
        for method in methods:
            if method == "lawnmower":
                continue
            today = planner.cell_values(vehicle, method, s.env_prior, exact=True)
            given = planner.cell_values(vehicle, method, s.env_prior, exact=True, evidence=empty)
            assert np.array_equal(today, given), (vehicle, method)


@pytest.mark.parametrize("name", ["paper", "small"])
def test_general_formulas_reduce_to_todays_on_empty_evidence(name):
    # the conditioned code path itself (not the shortcut for empty cells) on empty evidence
    from search_planner.model import evidence_values as ev

    s = load_scenario(name)
    model = SensorModel.for_scenario(s)
    groups = model.evidence_groups(CellEvidence.empty(s), s.env_prior)
    k = model.k_max
    a = groups.expand(ev.conditioned_anticipated_accuracy(groups, model.class_lik, k))
    c = groups.expand(ev.conditioned_combined_accuracy(groups, model.class_lik, s.env_sensor, k, s.over, s.under))
    assert np.allclose(a, model.anticipated_accuracy(s.env_prior), rtol=0, atol=1e-15)
    assert np.allclose(c, model.combined_accuracy(s.env_prior), rtol=0, atol=1e-15)
    for visits in range(k + 1):
        jx = groups.expand(ev.conditioned_object_entropy_gain(groups, model.class_lik, s.object_prior,
                                                              s.env_sensor, visits))
        je = groups.expand(ev.conditioned_environment_entropy_gain(groups, s.env_sensor, visits))
        assert np.allclose(jx, model.object_entropy_gain(s.env_prior, visits), rtol=0, atol=1e-15)
        assert np.allclose(je, model.environment_entropy_gain(s.env_prior, visits), rtol=0, atol=1e-15)


def test_visit_counters():
    s, ev = _small_with_evidence()
    assert ev.search_visits.tolist() == [2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]
    assert ev.environment_visits.tolist() == [1, 0, 0, 0, 0, 0, 0, 2, 0, 0, 2, 0]


def test_belief_state_counts_visits_like_cell_evidence():
    # the belief server's state folds detections in one by one; its counters match add_search/add_environment
    from search_planner.model.belief import ENVIRONMENT, SEARCH, BeliefState

    s, ev = _small_with_evidence()
    belief = BeliefState(s)
    for cell, (zs, ys) in EVIDENCE.items():
        for z in zs:
            belief.apply(SEARCH, cell, z)
        for y in ys:
            belief.apply(ENVIRONMENT, cell, y)
    assert np.array_equal(belief.evidence.search_visits, ev.search_visits)
    assert np.array_equal(belief.evidence.environment_visits, ev.environment_visits)
    assert np.allclose(belief.evidence.log_lik_z, ev.log_lik_z, rtol=0, atol=1e-12)


def _posterior_by_hand(s, cell, ys):
    w = [s.env_prior[cell][j] * math.prod(s.env_sensor[y][j] for y in ys) for j in range(s.n_env)]
    return [v / sum(w) for v in w]


def test_characterization_values_on_the_environment_posterior(setup):
    s, ev, model, cells = setup
    planner = Planner(s, model)
    # J_i(E) on P(.|Y_i), by hand: H(q) - sum_y P(y|Y) H(P(.|Y, y))
    table = planner.cell_values("characterization", "entropy", s.env_prior, evidence=ev)
    for cell in (0, 7, 10, 3):
        q = _posterior_by_hand(s, cell, EVIDENCE.get(cell, ([], []))[1])
        expected = entropy(q)
        for y in range(s.n_env):
            joint = [q[j] * s.env_sensor[y][j] for j in range(s.n_env)]
            expected -= sum(joint) * entropy([v / sum(joint) for v in joint])
        assert table[cell, 1] == pytest.approx(expected, abs=1e-12)
        assert table[cell, 0] == 0.0
    # G_i: the gain of docs/planning.md with the prior replaced by P(.|Y) (Pbar exact)
    posterior = np.array([_posterior_by_hand(s, i, EVIDENCE.get(i, ([], []))[1]) for i in range(s.n_cells)])
    given = planner.cell_values("characterization", "proposed", s.env_prior, exact=True, evidence=ev)
    on_posterior = planner.cell_values("characterization", "proposed", posterior, exact=True)
    assert np.allclose(given, on_posterior, rtol=0, atol=1e-12)
    assert not np.allclose(given, planner.cell_values("characterization", "proposed", s.env_prior, exact=True))


class ImpossibleCell(Cell):
    """The reference with the impossible-evidence rule: P(x | Z, w) counts as all zeros where P(Z | w) = 0."""

    def obj_given_env(self, zs, j):
        w = [self.px[x] * self.lz(self.zs + zs, x, j) for x in self.X]
        t = sum(w)
        return [v / t for v in w] if t > 0 else [0.0] * len(w)


def test_impossible_evidence_in_one_environment():
    # w1 has no false alarms: z = 2 with at most one object is impossible there, possible in w2
    from search_planner.model.scenario import parse_scenario

    s = parse_scenario({
        "name": "impossible", "grid": {"rows": 1, "cols": 2},
        "objects": {"max_count": 1, "prior": [0.5, 0.5]},
        "environments": [{"detection": 0.7, "false_alarm": 0.0}, {"detection": 0.9, "false_alarm": 0.2}],
        "environment_sensor": {"accuracy": [0.8, 0.8]},
        "regions": {"R": [0.6, 0.4]}, "layout": ["R R"],
        "missions": {"search": {"budget": 3, "max_visits": 2}, "characterization": {"budget": 3},
                     "combined": {"budget": 3, "max_visits": 2}},
    })
    model = SensorModel.for_scenario(s)
    ev = CellEvidence.empty(s)
    ev.add_search(s, np.array([0]), np.array([2]))
    ev.add_environment(s, np.array([0]), np.array([0]))
    ref = ImpossibleCell(s, s.env_prior[0], [2], [0])
    a = np.exp(search_values(model, s.env_prior, 2, ev))
    c = np.exp(combined_values(model, s.env_prior, 2, ev))
    for k in range(3):
        assert a[0, k] == pytest.approx(ref.accuracy(k), abs=1e-11)
        assert c[0, k] == pytest.approx(ref.combined(k), abs=1e-11)
    # V(w1 | Z) = 0, so A(0 | Z, Y) = P(w2 | Y) max_x P(x | Z, w2)
    p_w2 = 0.4 * 0.2 / (0.6 * 0.8 + 0.4 * 0.2)
    assert a[0, 0] == pytest.approx(p_w2 * max(ref.obj_given_env([], 1)), abs=1e-12)
