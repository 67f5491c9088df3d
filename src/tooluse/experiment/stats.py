"""Statistics of success counts: Wilson intervals, McNemar's exact test, taxonomies.

Formulas:

* Wilson score interval for k successes in n trials at confidence 1 - alpha, with
  z = Phi^-1(1 - alpha/2) and p = k/n::

      centre = (p + z^2 / 2n) / (1 + z^2 / n)
      half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / 4n^2)

* McNemar's exact test on paired binary outcomes: with b = runs only method A passed and
  c = runs only method B passed, under H0 each discordant pair is A-only with probability
  1/2, so the two-sided p-value is ``min(1, 2 * P[Binom(b + c, 1/2) <= min(b, c)])``
  (1 when b + c = 0).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from scipy.stats import binom, norm

from tooluse.errors import ValidationError
from tooluse.experiment.trial import STAGES

Row = Mapping[str, Any]


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval (lower, upper) for a binomial proportion; (0, 1) if n == 0."""
    if trials < 0 or successes < 0 or successes > trials:
        raise ValidationError(
            f"need 0 <= successes <= trials, got successes={successes}, trials={trials}"
        )
    if not 0.0 < confidence < 1.0:
        raise ValidationError(f"confidence must be in (0, 1), got {confidence!r}")
    if trials == 0:
        return 0.0, 1.0
    z = float(norm.ppf(0.5 + confidence / 2.0))
    n = float(trials)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    lo, hi = max(0.0, centre - half), min(1.0, centre + half)
    # exact bounds at the edges (rounding must not exclude 0 successes' p = 0)
    if successes == 0:
        lo = 0.0
    if successes == trials:
        hi = 1.0
    return lo, hi


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value from the discordant counts b and c."""
    if b < 0 or c < 0:
        raise ValidationError(f"discordant counts must be >= 0, got b={b}, c={c}")
    n = b + c
    if n == 0:
        return 1.0
    return float(min(1.0, 2.0 * binom.cdf(min(b, c), n, 0.5)))


@dataclass(frozen=True)
class PairedCounts:
    """Outcomes of methods A and B on the same runs (matched by ``pair_key``)."""

    method_a: str
    method_b: str
    both: int
    a_only: int
    b_only: int
    neither: int
    unmatched: int = 0  #: pairs where one method's run is missing (not counted above)

    @property
    def n(self) -> int:
        return self.both + self.a_only + self.b_only + self.neither

    @property
    def p_value(self) -> float:
        return mcnemar_exact(self.a_only, self.b_only)

    def to_dict(self) -> dict[str, Any]:
        return {
            "method_a": self.method_a,
            "method_b": self.method_b,
            "n_pairs": self.n,
            "both": self.both,
            "a_only": self.a_only,
            "b_only": self.b_only,
            "neither": self.neither,
            "unmatched": self.unmatched,
            "mcnemar_exact_p": self.p_value,
        }


def paired_counts(rows: Iterable[Row], method_a: str, method_b: str) -> PairedCounts:
    """Match runs of two methods by ``pair_key`` and count the 2 x 2 outcome table."""
    by_pair: dict[str, dict[str, bool]] = {}
    for row in rows:
        if row["method"] in (method_a, method_b):
            by_pair.setdefault(row["pair_key"], {})[row["method"]] = bool(row["success"])
    counts: Counter[tuple[bool, bool]] = Counter()
    unmatched = 0
    for outcome in by_pair.values():
        if method_a not in outcome or method_b not in outcome:
            unmatched += 1
            continue
        counts[(outcome[method_a], outcome[method_b])] += 1
    return PairedCounts(
        method_a,
        method_b,
        both=counts[(True, True)],
        a_only=counts[(True, False)],
        b_only=counts[(False, True)],
        neither=counts[(False, False)],
        unmatched=unmatched,
    )


def paired_between(
    rows_a: Iterable[Row], rows_b: Iterable[Row], method: str,
    label_a: str = "a", label_b: str = "b",
) -> PairedCounts:
    """One method's runs in two studies of the same design (e.g. two teachers, two learning
    configurations) matched by ``pair_key`` (the same action point, condition and seeds) and
    counted as a 2 x 2 table: A is ``rows_a``, B is ``rows_b``."""
    def outcomes(rows: Iterable[Row]) -> dict[str, bool]:
        out: dict[str, bool] = {}
        for row in rows:
            if row["method"] == method:
                if row["pair_key"] in out:
                    raise ValidationError(
                        f"pair {row['pair_key']!r} has two runs of {method!r} in one study; "
                        "pass the rows of one results folder")
                out[row["pair_key"]] = bool(row["success"])
        return out

    a, b = outcomes(rows_a), outcomes(rows_b)
    counts: Counter[tuple[bool, bool]] = Counter((a[k], b[k]) for k in a.keys() & b.keys())
    return PairedCounts(
        f"{method} ({label_a})", f"{method} ({label_b})",
        both=counts[(True, True)], a_only=counts[(True, False)],
        b_only=counts[(False, True)], neither=counts[(False, False)],
        unmatched=len(a.keys() ^ b.keys()),
    )


@dataclass(frozen=True)
class Cell:
    """Success of one method in one group of runs, with its Wilson interval."""

    trials: int
    successes: int
    stage_counts: dict[str, int]  #: runs that passed each stage (checked independently)
    failure_reasons: dict[str, int]
    ci_low: float
    ci_high: float

    @property
    def rate(self) -> float:
        return self.successes / self.trials if self.trials else float("nan")

    def to_dict(self) -> dict[str, Any]:
        return {
            "trials": self.trials,
            "successes": self.successes,
            "rate": None if self.trials == 0 else self.rate,
            "wilson95": [self.ci_low, self.ci_high],
            "stages": dict(self.stage_counts),
            "failure_reasons": dict(self.failure_reasons),
        }


def cell(rows: Sequence[Row], confidence: float = 0.95) -> Cell:
    n = len(rows)
    k = sum(bool(r["success"]) for r in rows)
    stages = {s: sum(bool(r[f"stage_{s}"]) for r in rows) for s in STAGES}
    reasons = Counter(r["failure_reason"] for r in rows if r["failure_reason"])
    lo, hi = wilson_interval(k, n, confidence)
    return Cell(n, k, stages, dict(sorted(reasons.items())), lo, hi)


def group(rows: Iterable[Row], *fields: str) -> dict[tuple[Any, ...], list[Row]]:
    """Rows grouped by the values of ``fields`` (insertion order of first appearance)."""
    groups: dict[tuple[Any, ...], list[Row]] = {}
    for row in rows:
        groups.setdefault(tuple(row[f] for f in fields), []).append(row)
    return groups


def cells(rows: Iterable[Row], *fields: str) -> dict[tuple[Any, ...], Cell]:
    """One :class:`Cell` per combination of ``fields`` (e.g. "tool", "method")."""
    return {k: cell(v) for k, v in sorted(group(rows, *fields).items(), key=lambda kv: kv[0])}


def failure_taxonomy(rows: Iterable[Row], *fields: str) -> dict[tuple[Any, ...], dict[str, int]]:
    """Per group, how many runs stopped at each stage (first stage failed) and why.

    Keys of the inner dict are ``"<first failed stage>:<failure reason>"`` (first failed
    stage ``all-stages-ok`` when every stage passed but the run still failed, e.g. on a
    collision), plus ``"success"``.
    """
    out: dict[tuple[Any, ...], dict[str, int]] = {}
    for key, members in sorted(group(rows, *fields).items(), key=lambda kv: kv[0]):
        c: Counter[str] = Counter()
        for r in members:
            if r["success"]:
                c["success"] += 1
            else:
                stage = r["first_failed_stage"] or "all-stages-ok"
                c[f"{stage}:{r['failure_reason'] or 'unknown'}"] += 1
        out[key] = dict(sorted(c.items()))
    return out


__all__ = [
    "Cell",
    "PairedCounts",
    "cell",
    "cells",
    "failure_taxonomy",
    "group",
    "mcnemar_exact",
    "paired_between",
    "paired_counts",
    "wilson_interval",
]
