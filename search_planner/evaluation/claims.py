"""Verdicts on the paper's §VII claims for ``docs/results.md`` (docs/trade-studies.md "Verdicts").

Each bullet of the paper's two result lists is split into the statements it makes; each statement
gets a verdict computed from the runs of the results page, never typed in: **reproduced** (holds on
`paper` with the 95 % interval on the right side of 0, or a published figure inside our interval),
**reproduced only under stated conditions** (holds at some sweep points, which are named, or
significantly on a share of random layouts beyond chance, which is given), or **not reproduced**.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from search_planner.evaluation.intervals import excludes_zero, paired_difference_ci, wilson_ci
from search_planner.evaluation.monte_carlo import BASELINE, PAPER_METHODS, Evaluation, EvaluationResult

PAPER_REDUCTION = {"combined": {"proposed": 0.85, "entropy": 0.56, "lawnmower": 0.60},
                   "separate": {"proposed": 0.60, "entropy": 0.16}}
NEAR_ZERO = 0.01  # an error below this (1 % in accuracy) counts as "very close to zero"
MANY = 0.25  # "in many of the iterations": at least a quarter of the trials
SIMILAR = 0.20  # entropy "very similar" to no information: removes at most 20 % of the baseline error
# A one-sided verdict of a two-sided 95 % interval comes up by chance on 2.5 % of layouts where the
# methods do not differ: a share of layouts is a condition only if its Wilson interval lies above that.
CHANCE = 0.025

REPRODUCED, CONDITIONAL, NOT = "reproduced", "reproduced only under stated conditions", "not reproduced"


@dataclass(frozen=True)
class Verdict:
    status: str
    text: str


def _ci(value: float, ci: Any, pct: bool = False) -> str:
    if pct:
        return f"{value:.1%} [{ci[0]:.1%}, {ci[1]:.1%}]"
    return f"{value:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]"


def error_side(comparisons: list[dict[str, Any]], a: str, b: str) -> int:
    """−1 if ``a`` errs significantly less than ``b``, +1 if more, 0 if the interval contains 0."""
    for c in comparisons:
        if (c["a"], c["b"]) == (a, b):
            return excludes_zero(c["error_difference_ci"])
        if (c["a"], c["b"]) == (b, a):
            return -excludes_zero(c["error_difference_ci"])
    raise KeyError((a, b))


def proposed_record(comparisons: list[dict[str, Any]]) -> tuple[list[str], list[str]]:
    """(methods proposed errs significantly less than, methods it errs significantly more than)."""
    others = [c["b"] for c in comparisons if c["a"] == "proposed"]
    return ([m for m in others if error_side(comparisons, "proposed", m) < 0],
            [m for m in others if error_side(comparisons, "proposed", m) > 0])


def _where(sweeps: dict[str, dict[str, dict]], mode: str, holds) -> list[str]:
    """``key=value`` of every sensitivity point of ``mode`` whose evaluate JSON satisfies ``holds``."""
    out = []
    for key, payload in sweeps.get(mode, {}).items():
        for point in payload["points"]:
            if point.get("result") and holds(point["result"]):
                out.append(f"`{key.split('.')[-1] if key.endswith('accuracy') else key}={point['set'][key]}`")
    return out


def _conditional(holds_here: bool, where: list[str], extra: str = "") -> str:
    if holds_here:
        return REPRODUCED
    return CONDITIONAL if where or extra else NOT


def _share(entry: dict[str, Any]) -> str:
    return _ci(entry["share"], entry["ci"], True)


def _diff(result: EvaluationResult, a: str, b: str, perf: bool = False) -> str:
    mean, ci = result.perf_difference(a, b) if perf else result.error_difference(a, b)
    return _ci(mean, ci)


def _beats_all(comparisons, rivals) -> bool:
    return all(error_side(comparisons, "proposed", r) < 0 for r in rivals)


def _region_share(evaluation: Evaluation, method: str, region: str) -> float:
    counts = evaluation.counts[method]
    labels = np.array(evaluation.scenario.region_names)
    return float(counts[labels == region].sum() / max(counts.sum(), 1))


def combined_claims(evaluation: Evaluation, result: EvaluationResult, sharp: EvaluationResult, sharp_accuracy: float,
                    sweeps: dict, robust: dict) -> list[tuple[str, list[Verdict]]]:
    s, comps = result.summary(), result.comparisons()
    rivals = ("entropy", "lawnmower")
    share = robust["combined"]
    order_where = _where(sweeps, "combined", lambda r: _beats_all(r["comparisons"], rivals))
    significant = share["significant"]
    layouts_hold = "layouts" if significant["ci"][0] > CHANCE else ""
    on_layouts = (f"significantly on {significant['share']:.1%} [{significant['ci'][0]:.1%}, "
                  f"{significant['ci'][1]:.1%}], " + ("more than" if layouts_hold else "no more than")
                  + f" the {CHANCE:.1%} that chance gives")
    order = Verdict(_conditional(_beats_all(comps, rivals), order_where, layouts_hold),
                    f"Proposed errs less than entropy and lawnmower: paired error differences proposed − entropy "
                    f"{_diff(result, 'proposed', 'entropy')}, proposed − lawnmower "
                    f"{_diff(result, 'proposed', 'lawnmower')}. At the sensitivity points it holds at "
                    f"{', '.join(order_where) or 'none'}; over random layouts on "
                    f"{share['proposed_beats_entropy_and_lawnmower']:.1%} [{share['ci'][0]:.1%}, {share['ci'][1]:.1%}] "
                    f"of them by point estimate, {on_layouts}.")
    numbers = _paper_numbers("combined", s, sweeps)
    worse = [m for m in PAPER_METHODS["combined"]
             if m != "proposed" and excludes_zero(result.perf_difference("proposed", m)[1]) < 0]
    perf = Verdict(REPRODUCED if not worse else NOT,
                   "Actual performance of proposed no worse than the others: proposed − "
                   + ", proposed − ".join(f"{m} {_diff(result, 'proposed', m, perf=True)}"
                                          for m in PAPER_METHODS["combined"] if m != "proposed")
                   + (f"; significantly worse than {', '.join(worse)}." if worse else "; never significantly worse."))
    near = [float(np.mean(r.error["proposed"] < NEAR_ZERO)) for r in (result, sharp)]
    cis = [wilson_ci(int(np.sum(r.error["proposed"] < NEAR_ZERO)), r.trials) for r in (result, sharp)]
    zero = Verdict(REPRODUCED if cis[0][0] >= MANY else (CONDITIONAL if cis[1][0] >= MANY else NOT),
                   f"Share of trials with proposed's error below {NEAR_ZERO} ('very close to zero'; 'many' read as "
                   f"at least {MANY:.0%}): {_ci(near[0], cis[0], True)} with the paper's sensor, "
                   f"{_ci(near[1], cis[1], True)} with every a_ii = {sharp_accuracy}. The paper itself ties this "
                   "to its environment-sensor model.")
    lawn_err = error_side(comps, "lawnmower", "entropy") < 0
    lawn_worst = all(excludes_zero(result.perf_difference("lawnmower", m)[1]) < 0
                     for m in PAPER_METHODS["combined"] if m != "lawnmower")
    mechanism = (f"lawnmower spends {_region_share(evaluation, 'lawnmower', 'A1'):.0%} of its search visits on A1, "
                 f"entropy {_region_share(evaluation, 'entropy', 'A3'):.0%} of its visits on A3")
    lawn = [Verdict(REPRODUCED if lawn_err else NOT,
                    f"Lawnmower errs less than entropy: lawnmower − entropy {_diff(result, 'lawnmower', 'entropy')} "
                    f"({mechanism})."),
            Verdict(REPRODUCED if lawn_worst else NOT,
                    "Lawnmower has the worst actual performance: lawnmower − "
                    + ", lawnmower − ".join(f"{m} {_diff(result, 'lawnmower', m, perf=True)}"
                                            for m in PAPER_METHODS["combined"] if m != "lawnmower") + ".")]
    same_path = bool(np.array_equal(evaluation.counts["proposed"], evaluation.counts["no-env"]))
    identical = bool(np.array_equal(result.performance["proposed"], result.performance["no-env"]))
    better = error_side(comps, "proposed", "no-env") < 0
    noenv = [Verdict(REPRODUCED if identical else NOT,
                     f"Proposed and no-env search the same cells ({'same' if same_path else 'different'} "
                     "visit counts), "
                     f"so their actual performance is {'identical in every trial' if identical else 'different'} "
                     f"({s['proposed']['perf_mean']:.3f} vs {s['no-env']['perf_mean']:.3f})."),
             Verdict(REPRODUCED if better else NOT,
                     f"With environment information the anticipated performance is more accurate: proposed − no-env "
                     f"error {_diff(result, 'proposed', 'no-env')}.")]
    return [("Proposed errs less than entropy and mowing-the-lawn (85 %, 56 %, 60 % reductions); its actual "
             "performance is no worse", [order, *numbers, perf]),
            ("In many trials the error is very close to zero", [zero]),
            ("Mowing-the-lawn errs less than entropy (it visits A1, entropy A3) but has the worst actual "
             "performance", lawn),
            ("Proposed and no-env have identical actual performance (same cells); environment information "
             "makes the anticipated performance more accurate", noenv)]


def separate_claims(results: dict[str, EvaluationResult], sweeps: dict, robust: dict
                    ) -> list[tuple[str, list[Verdict]]]:
    result = results["separate"]
    s, comps = result.summary(), result.comparisons()
    share = robust["separate"]
    holds = _beats_all(comps, ("entropy", "none"))
    where = _where(sweeps, "separate", lambda r: _beats_all(r["comparisons"], ("entropy", "none")))
    order = Verdict(_conditional(holds, where),
                    f"Proposed errs significantly less than entropy and none: proposed − entropy "
                    f"{_diff(result, 'proposed', 'entropy')}, proposed − none {_diff(result, 'proposed', 'none')}. "
                    f"At the sensitivity points: {', '.join(where) or 'none'}. Over random layouts proposed errs "
                    f"less than entropy on {share['proposed_beats_entropy']:.1%} [{share['ci'][0]:.1%}, "
                    f"{share['ci'][1]:.1%}] of them, significantly on {_share(share['significant'])}, "
                    f"significantly more on {_share(share['significantly_worse'])}.")
    numbers = _paper_numbers("separate", s, sweeps)
    ent = s["entropy"]
    similar = Verdict(REPRODUCED if ent["error_reduction_ci"][1] <= SIMILAR else NOT,
                      f"Entropy's error is close to no characterization's (read as: it removes at most "
                      f"{SIMILAR:.0%} of the baseline error): entropy's reduction "
                      f"{_ci(ent['error_reduction'], ent['error_reduction_ci'], True)}.")
    comb = results["combined"]
    err_gap = (float(np.mean(result.error["proposed"] - comb.error["proposed"])),
               paired_difference_ci(result.error["proposed"], comb.error["proposed"]))
    perf_gap = (float(np.mean(result.performance["proposed"] - comb.performance["proposed"])),
                paired_difference_ci(result.performance["proposed"], comb.performance["proposed"]))
    modes = [Verdict(REPRODUCED if excludes_zero(err_gap[1]) > 0 else NOT,
                     f"Error higher with separate vehicles than with one (proposed, paired by trial: the two modes "
                     f"draw the same truths): separate − combined {_ci(*err_gap)}."),
             Verdict(REPRODUCED if excludes_zero(perf_gap[1]) > 0 else NOT,
                     f"Actual performance better with separate vehicles: separate − combined {_ci(*perf_gap)}.")]
    return [("Proposed characterization gives a significantly smaller error (60 % vs entropy's 16 %); entropy's "
             "error distribution is very similar to no characterization's", [order, *numbers, similar]),
            ("Separate vehicles: higher error than one vehicle, but better actual performance", modes)]


def _overall(verdicts: list[Verdict]) -> str:
    statuses = {v.status for v in verdicts}
    if statuses == {REPRODUCED}:
        return REPRODUCED
    if statuses == {NOT}:
        return NOT
    return "partly reproduced" if NOT in statuses else CONDITIONAL


def claims_section(evaluations: dict[str, Evaluation], results: dict[str, EvaluationResult], sharp: EvaluationResult,
                   sharp_accuracy: float, sweeps: dict, robust: dict) -> list[str]:
    """The paper's §VII claims, bullet by bullet, with a verdict per statement and per bullet."""
    lines = ["## The paper's claims (§VII), one by one", "",
             "Each bullet of the paper's two result lists, split into the statements it makes. Verdicts are "
             "computed from the runs above: *reproduced* where it holds on `paper` (a difference whose 95 % "
             "interval lies on the claimed side of 0, or a published figure inside our interval), *reproduced "
             "only under stated conditions* where it holds only at the named sensitivity points or, "
             f"significantly, on more random layouts than the {CHANCE:.1%} chance gives, *not reproduced* "
             "otherwise. A bullet is *partly reproduced* when some of its statements are not.", ""]
    sections = (("Both sensors on one vehicle", combined_claims(evaluations["combined"], results["combined"], sharp,
                                                                 sharp_accuracy, sweeps, robust)),
                ("Sensors on separate vehicles", separate_claims(results, sweeps, robust)))
    for title, bullets in sections:
        lines += [f"### {title}", ""]
        for n, (claim, verdicts) in enumerate(bullets, start=1):
            lines.append(f"{n}. **{claim}** — **{_overall(verdicts)}**.")
            lines += [f"   - *{v.status}*: {v.text}" for v in verdicts]
        lines.append("")
    baseline = ", ".join(f"{m} for {mode}" for mode, m in BASELINE.items())
    lines += [f"Error reductions are against the no-information baselines ({baseline}).", ""]
    return lines


def _paper_numbers(mode: str, s: dict[str, Any], sweeps: dict[str, dict[str, dict]]) -> list[Verdict]:
    """One verdict per method: is the paper's error reduction inside our interval (and at which
    sensitivity points)?"""
    numbers = []
    for method, paper in PAPER_REDUCTION[mode].items():
        ci = s[method]["error_reduction_ci"]
        where = _where(sweeps, mode, lambda r, m=method, p=paper:
                       r["methods"][m]["error_reduction_ci"][0] <= p <= r["methods"][m]["error_reduction_ci"][1])
        numbers.append(Verdict(_conditional(ci[0] <= paper <= ci[1], where),
                               f"{method}: paper {paper:.0%}, here {_ci(s[method]['error_reduction'], ci, True)}; "
                               "the paper's figure is inside the interval at "
                               f"{', '.join(where) or 'no sensitivity point'}."))
    return numbers
