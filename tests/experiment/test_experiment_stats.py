"""Wilson intervals, McNemar's exact test, paired counts and taxonomies."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.stats import binomtest, norm

from tooluse.errors import ValidationError
from tooluse.experiment.stats import (
    cell,
    cells,
    failure_taxonomy,
    mcnemar_exact,
    paired_counts,
    wilson_interval,
)

Z = float(norm.ppf(0.975))


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        # closed forms: k = 0 -> upper z^2/(n+z^2); k = n -> lower n/(n+z^2)
        (0, 10, 0.0, Z**2 / (10 + Z**2)),
        (10, 10, 10 / (10 + Z**2), 1.0),
        # textbook values (Newcombe 1998, Table I: 81/263 -> 0.2553..0.3662)
        (81, 263, 0.2553, 0.3662),
        # symmetric case 5/10 -> 0.2366..0.7634
        (5, 10, 0.2366, 0.7634),
    ],
)
def test_wilson_known_values(k: int, n: int, lo: float, hi: float) -> None:
    got = wilson_interval(k, n)
    assert got[0] == pytest.approx(lo, abs=1e-4)
    assert got[1] == pytest.approx(hi, abs=1e-4)


@given(st.integers(1, 500).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_bounds_solve_the_score_equation(kn: tuple[int, int]) -> None:
    """Each bound p satisfies (p_hat - p)^2 = z^2 p (1 - p) / n (the definition)."""
    k, n = kn
    lo, hi = wilson_interval(k, n)
    p_hat = k / n
    assert 0.0 <= lo <= p_hat <= hi <= 1.0
    for p in (lo, hi):
        assert (p_hat - p) ** 2 == pytest.approx(Z**2 * p * (1 - p) / n, abs=1e-9)


def test_wilson_confidence_and_errors() -> None:
    narrow = wilson_interval(6, 12, confidence=0.5)
    wide = wilson_interval(6, 12, confidence=0.99)
    assert wide[0] < narrow[0] and narrow[1] < wide[1]
    assert wilson_interval(0, 0) == (0.0, 1.0)
    for bad in ((5, 4), (-1, 3)):
        with pytest.raises(ValidationError):
            wilson_interval(*bad)
    with pytest.raises(ValidationError):
        wilson_interval(1, 2, confidence=1.0)


@given(st.integers(0, 60), st.integers(0, 60))
def test_mcnemar_matches_scipy_binomtest(b: int, c: int) -> None:
    p = mcnemar_exact(b, c)
    if b + c == 0:
        assert p == 1.0
    else:
        assert p == pytest.approx(binomtest(b, b + c, 0.5).pvalue, rel=1e-9, abs=1e-15)
    assert p == mcnemar_exact(c, b)


def test_mcnemar_known_values() -> None:
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32)
    assert mcnemar_exact(1, 1) == 1.0
    assert mcnemar_exact(0, 10) == pytest.approx(2 / 1024)
    with pytest.raises(ValidationError):
        mcnemar_exact(-1, 2)


def _row(pair: str, method: str, ok: bool, tool: str = "drill", stage_fail: str = "") -> dict:
    stages = ["positioned", "pressed", "released", "neutral"]
    reached = stages if ok else stages[: stages.index(stage_fail)] if stage_fail else []
    reasons = {"positioned": "not_positioned", "pressed": "button_missed",
               "released": "not_released", "neutral": "not_neutral"}
    return {
        "pair_key": pair, "method": method, "success": ok, "tool": tool,
        **{f"stage_{s}": s in reached for s in stages},
        "failure_reason": "" if ok else reasons.get(stage_fail, "unreachable"),
        "first_failed_stage": "" if ok else (stage_fail or "positioned"),
    }


def test_paired_counts_and_cells() -> None:
    rows = [
        _row("a", "dmp", True), _row("a", "sequential-joint", True),
        _row("b", "dmp", True), _row("b", "sequential-joint", False, stage_fail="pressed"),
        _row("c", "dmp", False, stage_fail="released"), _row("c", "sequential-joint", True),
        _row("d", "dmp", True), _row("d", "sequential-joint", False),
        _row("e", "dmp", True),  # unmatched
    ]
    pc = paired_counts(rows, "dmp", "sequential-joint")
    assert (pc.both, pc.a_only, pc.b_only, pc.neither, pc.unmatched) == (1, 2, 1, 0, 1)
    assert pc.n == 4
    assert pc.p_value == pytest.approx(binomtest(1, 3, 0.5).pvalue)
    by = cells(rows, "method")
    dmp = by[("dmp",)]
    assert (dmp.trials, dmp.successes) == (5, 4)
    assert dmp.stage_counts == {"positioned": 5, "pressed": 5, "released": 4, "neutral": 4}
    assert dmp.failure_reasons == {"not_released": 1}
    assert math.isclose(dmp.rate, 0.8)
    base = cell([r for r in rows if r["method"] == "sequential-joint"])
    assert base.failure_reasons == {"button_missed": 1, "unreachable": 1}
    tax = failure_taxonomy(rows, "method")
    assert tax[("sequential-joint",)] == {
        "positioned:unreachable": 1, "pressed:button_missed": 1, "success": 2}


def test_paired_between_matches_one_method_across_two_studies() -> None:
    from tooluse.experiment.stats import paired_between

    def rows(outcomes: dict[str, bool]) -> list[dict[str, object]]:
        out: list[dict[str, object]] = []
        for k, ok in outcomes.items():
            out.append({"pair_key": k, "method": "dmp", "success": ok})
            out.append({"pair_key": k, "method": "sequential-joint", "success": not ok})
        return out

    a = rows({"p1": True, "p2": True, "p3": False, "p4": True, "only_a": True})
    b = rows({"p1": True, "p2": False, "p3": True, "p4": False, "only_b": False})
    pc = paired_between(a, b, "dmp", "scripted", "human")
    assert (pc.both, pc.a_only, pc.b_only, pc.neither, pc.unmatched) == (1, 2, 1, 0, 2)
    assert pc.method_a == "dmp (scripted)" and pc.method_b == "dmp (human)"
    assert pc.p_value == 1.0
    base = paired_between(a, b, "sequential-joint")
    assert (base.both, base.a_only, base.b_only, base.neither) == (0, 1, 2, 1)
    with pytest.raises(ValidationError, match="two runs"):
        paired_between(a + a, b, "dmp")
