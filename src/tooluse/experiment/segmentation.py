"""How often a human-like demonstration segments as the person meant it (issue 22).

The human teacher (:mod:`tooluse.sim.human_teacher`) records what the person meant with each
demonstration (:class:`~tooluse.sim.human_teacher.HumanIntent`). The intended structure is
its primitives (``intended_labels``, the scripted teacher's ``mp0, mp1.before, mp1.during,
mp1.after, mp2``) with the button arm's interaction phases repeated once per press *given*: a
double press is read correctly as ``before/during/after/before2/during2/after2``. A
segmentation matches when its sequence of labels equals that; otherwise the deviation is
classified (:func:`deviation`). Demonstrations are made from the teacher's script alone (no
simulation), so a thousand per tool take a minute or two.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from tooluse._validate import as_int
from tooluse.errors import ToolUseError, ValidationError

#: the configurations a segmentation is read with: today's and the robust one (corrections
#: merged, :mod:`tooluse.model.robust`)
CONFIGS = ("default", "robust")
MAX_DEMONSTRATIONS = 100_000

_PHASE = re.compile(r"^(mp\d+)\.(before|during|after)(\d*)$")


def intended_labels(intent: Any) -> tuple[str, ...]:
    """The labels a correct segmentation of the demonstration gives (see the module doc)."""
    out: list[str] = []
    for label in intent.intended_labels:
        m = _PHASE.match(label)
        if m is None:
            out.append(label)
        elif m.group(2) == "before" and not m.group(3):
            mp = m.group(1)
            for k in range(int(intent.presses_given)):
                suffix = "" if k == 0 else str(k + 1)
                out += [f"{mp}.before{suffix}", f"{mp}.during{suffix}", f"{mp}.after{suffix}"]
    return tuple(out)


def _primitives(labels: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(label.split(".")[0] for label in labels))


def deviation(found: Sequence[str], wanted: Sequence[str]) -> str | None:
    """``None`` if the labels are the intended ones, else the kind of deviation: ``extra
    primitive`` / ``missing primitive`` (more or fewer MPs), ``press count`` (another number
    of ``during`` phases), ``other labels``."""
    if tuple(found) == tuple(wanted):
        return None
    n_found, n_wanted = len(_primitives(found)), len(_primitives(wanted))
    if n_found > n_wanted:
        return "extra primitive"
    if n_found < n_wanted:
        return "missing primitive"
    if sum(".during" in x for x in found) != sum(".during" in x for x in wanted):
        return "press count"
    return "other labels"


@dataclass
class StudyCell:
    """One tool, level and configuration: how many matched, and every deviation seen."""

    tool: str
    level: str
    config: str
    n: int = 0
    matched: int = 0
    deviations: Counter[str] = field(default_factory=Counter)
    #: what the deviating demonstrations held, by deviation: corrections, presses given
    causes: dict[str, Counter[str]] = field(default_factory=dict)
    examples: dict[str, list[int]] = field(default_factory=dict)  #: a few seeds per kind

    @property
    def share(self) -> float:
        return self.matched / self.n if self.n else float("nan")

    def to_dict(self) -> dict[str, Any]:
        return {"tool": self.tool, "level": self.level, "config": self.config, "n": self.n,
                "matched": self.matched, "share": self.share,
                "deviations": dict(self.deviations),
                "causes": {k: dict(v) for k, v in self.causes.items()},
                "examples": self.examples}


def segmentation_study(
    tools: Sequence[str],
    levels: Sequence[str] = ("typical", "high"),
    n: int = 1000,
    first_seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> list[StudyCell]:
    """Segment ``n`` script-only human demonstrations per tool and level (seeds
    ``first_seed`` .. ``first_seed + n - 1``, at the tool's seen action point) with each of
    :data:`CONFIGS`, against the intended structure."""
    from tooluse.model.robust import clean
    from tooluse.segment import segment
    from tooluse.sim.human_teacher import (
        LEVELS,
        human_script_demonstration,
        intent_of,
        preset,
    )
    from tooluse.sim.teacher import seen_action_point

    n = as_int("n", n, low=1, high=MAX_DEMONSTRATIONS)
    first_seed = as_int("first_seed", first_seed, low=0, high=2**32 - 1 - n)
    if isinstance(tools, str) or not tools:
        raise ValidationError(f"tools must be a non-empty list of tool names, got {tools!r}")
    for level in levels:
        if level not in LEVELS:
            raise ValidationError(f"levels must be among {list(LEVELS)}, got {level!r}")
    cells: list[StudyCell] = []
    total, done = len(tools) * len(levels) * n, 0
    for tool in tools:
        p = seen_action_point(tool)
        for level in levels:
            params = preset(level)
            mine = {c: StudyCell(tool, level, c) for c in CONFIGS}
            for seed in range(first_seed, first_seed + n):
                demo = human_script_demonstration(tool, p, seed=seed, params=params)
                intent = intent_of(demo)
                assert intent is not None
                wanted = intended_labels(intent)
                cause = f"{intent.corrections} correction(s), {intent.presses_given} press(es)"
                for config, cell in mine.items():
                    try:
                        seg = segment(demo)
                        if config == "robust":
                            seg = clean(demo, seg).segmentation
                        kind = deviation([s.label for s in seg.segments], wanted)
                    except ToolUseError as exc:
                        kind = f"error: {type(exc).__name__}"
                    cell.n += 1
                    if kind is None:
                        cell.matched += 1
                        continue
                    cell.deviations[kind] += 1
                    cell.causes.setdefault(kind, Counter())[cause] += 1
                    seeds = cell.examples.setdefault(kind, [])
                    if len(seeds) < 5:
                        seeds.append(seed)
                done += 1
                if progress is not None:
                    progress(done, total)
            cells.extend(mine.values())
    return cells


def study_markdown(cells: Sequence[StudyCell]) -> str:
    """The study as a Markdown table: share matched per tool, level and configuration, and
    the deviations with what the deviating demonstrations held."""
    lines = ["| tool | level | configuration | intended structure | deviations (what they held) |",
             "|---|---|---|---|---|"]
    for c in cells:
        devs = "; ".join(
            f"{k} {v} ({', '.join(f'{cause}: {m}' for cause, m in c.causes[k].most_common())})"
            for k, v in c.deviations.most_common()) or "none"
        lines.append(f"| {c.tool} | {c.level} | {c.config} | {c.matched}/{c.n} "
                     f"({100 * c.share:.1f} %) | {devs} |")
    return "\n".join(lines) + "\n"


__all__ = ["CONFIGS", "StudyCell", "deviation", "intended_labels", "segmentation_study",
           "study_markdown"]
