"""Several scripted demonstrations of one tool: different action points, seeds and speeds.

Demonstration 0 is :func:`tooluse.sim.teacher.teach_run` at the seen action point with the
given seed and speed 1 -- exactly the one demonstration of the paper's setting. Demonstration
``k >= 1`` is taught at the seen point moved by :data:`DEMO_OFFSETS` ``[k - 1]`` (dx, dy, yaw;
dy mirrored for a left tool arm; all inside the paper grid's rectangle, so the held-out
points of the extended protocol -- drawn at random over that rectangle widened by 5 cm --
are not among them), with seed ``seed + k`` (the teacher's tremor and pauses differ) and a
speed drawn uniformly in ``SPEED_RANGE`` from ``numpy.random.default_rng(seed + k)``. A point
at which the careful teacher cannot keep its clearances (``DemonstrationError``), or whose run
fails the monitor (the button missed, say: a teacher would do that one again), is skipped for
a spare offset (``DEMO_OFFSETS[PRIMARY:]``, starting at spare ``(k - 1) mod #spares``), and
recorded in the demonstration's ``metadata["refused_points"]``. Demonstration 0 is kept as it is,
as in the one-demonstration experiment.

With ``teacher`` (:class:`~tooluse.sim.human_teacher.HumanTeacherParams`) the human teacher
demonstrates instead, at the same points, demonstration ``k`` with seed ``seed + 1000 k``
(:func:`human_demo_seed`: its redraws, ``+1, +2, ...``, never meet the next demonstration's
draws) and its own speeds; a point where it gives no correct demonstration within its
redraws is refused like the scripted teacher's.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from tooluse._schema import check_arm
from tooluse._validate import as_int
from tooluse._validate import seen as _seen
from tooluse.demo import Demonstration
from tooluse.errors import DemonstrationError, ValidationError
from tooluse.frames import Pose

if TYPE_CHECKING:
    from tooluse.sim.human_teacher import HumanTeacherParams
    from tooluse.sim.toolspec import ToolSpec

#: (dx m, dy m for a right tool arm, yaw rad) of demonstrations 1, 2, ... from the seen P;
#: the later ones are spares for points the teacher refuses.
DEMO_OFFSETS: tuple[tuple[float, float, float], ...] = (
    (-0.10, 0.10, math.radians(15.0)),
    (-0.15, -0.05, math.radians(-15.0)),
    (-0.05, 0.15, math.radians(-10.0)),
    (-0.20, 0.05, math.radians(10.0)),
    (-0.10, 0.00, math.radians(-20.0)),
    (-0.05, -0.08, math.radians(20.0)),
    (-0.15, 0.20, math.radians(5.0)),
    (-0.20, -0.08, math.radians(-5.0)),
)
#: Demonstrations 1..PRIMARY use their own offset first; the offsets after it are spares.
PRIMARY = 4
#: Speed factors of demonstrations 1, 2, ... are uniform in this range.
SPEED_RANGE = (0.85, 1.15)
#: Most demonstrations of one tool (``n``; ``tooluse sim teach --demos``, ``tooluse
#: experiment --demos``): past the offsets (and their spares) the points repeat with other
#: seeds and speeds, and each one is a teacher's run of some seconds of simulation.
MAX_DEMOS = 50
#: Largest teacher seed (demonstration ``k`` uses ``seed + k``, which stays a 64-bit integer).
MAX_SEED = 2**63 - 1 - MAX_DEMOS


def check_demo_count(name: str, n: object) -> int:
    """``n`` as a count of demonstrations in ``[1, MAX_DEMOS]``, else a ValidationError."""
    return as_int(name, n, low=1, high=MAX_DEMOS,
                  fix="1 is the paper's setting; a few (3 to 5) cover the points")


def _check_teaching(tool_arm: object, seed: object, execution: object,
                    seen: object) -> None:
    """The teaching arguments shared by :func:`teach_one`, :func:`teach_many` and
    :func:`teach_many_to` (checked before anything is taught)."""
    from tooluse.sim.executor import EXECUTIONS

    check_arm("tool_arm", tool_arm)  # type: ignore[arg-type]
    as_int("seed", seed, low=0, high=MAX_SEED)
    if not isinstance(execution, str) or execution not in EXECUTIONS:
        raise ValidationError(f"execution must be one of {list(EXECUTIONS)}, got "
                              f"{_seen(execution)}")
    if seen is not None and not isinstance(seen, Pose):
        raise ValidationError(f"seen must be a tooluse.frames.Pose or None, got {_seen(seen)}")


def demo_action_point(seen: Pose, offset: tuple[float, float, float], tool_arm: str) -> Pose:
    """The seen P moved by ``offset`` (dy mirrored for a left tool arm), yawed about z."""
    dx, dy, yaw = offset
    sign = 1.0 if check_arm("tool_arm", tool_arm) == "right" else -1.0
    rot = Rotation.from_euler("z", sign * yaw) * Rotation.from_quat(seen.quaternion)
    return Pose(seen.position + np.array([dx, sign * dy, 0.0]), rot.as_quat())


def human_demo_seed(seed: int, k: int) -> int:
    """The human teacher's seed of demonstration ``k`` of a series with ``seed``."""
    return int(seed) + 1000 * int(k)


def teach_one(
    tool: str | ToolSpec,
    k: int,
    *,
    tool_arm: str = "right",
    seed: int = 0,
    execution: str = "aware",
    seen: Pose | None = None,
    teacher: HumanTeacherParams | None = None,
) -> Demonstration:
    """Demonstration ``k`` of the series (see the module doc); ``k = 0`` is
    ``teacher.teach(tool, seen, seed=seed)`` (``teacher``: the human teacher's parameters,
    None: the scripted teacher)."""
    from tooluse.sim import teacher as scripted

    as_int("demonstration index k", k, low=0, high=MAX_DEMOS - 1)
    _check_teaching(tool_arm, seed, execution, seen)
    from tooluse.sim.human_teacher import HumanTeacherParams

    if teacher is not None and not isinstance(teacher, HumanTeacherParams):
        raise ValidationError(f"teacher must be a HumanTeacherParams (tooluse.sim.human_teacher) "
                              f"or None for the scripted teacher, got {_seen(teacher)}")
    p0 = seen if seen is not None else scripted.seen_action_point(tool, tool_arm)

    def teach(p: Pose, s: int, speed: float = 1.0) -> Demonstration:
        if teacher is None:
            return scripted.teach(tool, p, tool_arm=tool_arm, seed=s, speed=speed,
                                  execution=execution)
        from tooluse.sim.human_teacher import human_teach

        return human_teach(tool, p, tool_arm=tool_arm, seed=human_demo_seed(seed, k),
                           params=teacher, execution=execution)

    if k == 0:
        return teach(p0, seed)
    rng = np.random.default_rng(seed + k)
    speed = float(rng.uniform(*SPEED_RANGE))
    refused = []
    for offset in _candidates(k):
        p = demo_action_point(p0, offset, tool_arm)
        try:
            demo = teach(p, seed + k, speed)
        except DemonstrationError as exc:
            refused.append(f"{np.round(p.position, 3).tolist()}: {exc}")
            continue
        monitor = demo.metadata.get("monitor") or {}
        if not monitor.get("success", True):
            refused.append(f"{np.round(p.position, 3).tolist()}: the teacher's run failed the "
                           f"monitor ({monitor.get('failure_reason')})")
            continue
        return demo.with_metadata(demo_index=k, refused_points=refused)
    raise DemonstrationError(
        f"demonstration {k} of {tool if isinstance(tool, str) else tool.name}: "
        "the teacher refused every candidate point: "
        + "; ".join(refused)
    )


def _candidates(k: int) -> list[tuple[float, float, float]]:
    """Offsets demonstration ``k >= 1`` tries, in order (see the module doc)."""
    spares = list(DEMO_OFFSETS[PRIMARY:])
    j = (k - 1) % len(spares)
    first = [DEMO_OFFSETS[k - 1]] if k <= PRIMARY else []
    rest = [o for o in DEMO_OFFSETS[:PRIMARY] if o not in first]
    return first + spares[j:] + spares[:j] + rest


def teach_many(
    tool: str | ToolSpec,
    n: int,
    *,
    tool_arm: str = "right",
    seed: int = 0,
    execution: str = "aware",
    seen: Pose | None = None,
    teacher: HumanTeacherParams | None = None,
) -> list[Demonstration]:
    """``n`` demonstrations of ``tool`` (see the module doc); the first is the paper's one.
    ``n`` is at most :data:`MAX_DEMOS`."""
    check_demo_count("n (demonstrations)", n)
    _check_teaching(tool_arm, seed, execution, seen)
    return [teach_one(tool, k, tool_arm=tool_arm, seed=seed, execution=execution, seen=seen,
                      teacher=teacher)
            for k in range(n)]


def demo_file(directory: str | os.PathLike[str], tool: str, k: int) -> Path:
    """``<dir>/<tool>.parquet`` for demonstration 0 (the one-demo layout), else
    ``<dir>/<tool>-<k>.parquet``."""
    return Path(directory) / (f"{tool}.parquet" if k == 0 else f"{tool}-{k}.parquet")


def teach_many_to(
    directory: str | os.PathLike[str],
    tool: str | ToolSpec,
    n: int,
    *,
    tool_arm: str = "right",
    seed: int = 0,
    execution: str = "aware",
    seen: Pose | None = None,
    teacher: HumanTeacherParams | None = None,
) -> list[Path]:
    """Teach ``n`` demonstrations of ``tool`` (a built-in name or a spec) into ``directory``
    (files of :func:`demo_file`); files that exist are kept (resume). Every argument is
    checked before the folder is made or anything is taught."""
    from tooluse._paths import input_path
    from tooluse._schema import TOOLS, check_tool

    check_demo_count("n (demonstrations)", n)
    _check_teaching(tool_arm, seed, execution, seen)
    name = getattr(tool, "name", None) if not isinstance(tool, str) else tool
    if not isinstance(name, str) or (not isinstance(tool, str)
                                     and not hasattr(tool, "grip_from_tool")):
        raise ValidationError(f"tool must be a tool name or a ToolSpec (load_tool_spec), got "
                              f"{_seen(tool)}")
    check_tool("tool", name)
    if isinstance(tool, str) and tool not in TOOLS:
        raise ValidationError(f"tool {tool!r} is not a built-in tool ({list(TOOLS)}); pass its "
                              "ToolSpec (load_tool_spec)")
    out = input_path(directory, "directory")
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k in range(n):
        path = demo_file(out, name, k)
        if not path.exists():
            teach_one(tool, k, tool_arm=tool_arm, seed=seed, execution=execution,
                      seen=seen, teacher=teacher).to_parquet(path)
        paths.append(path)
    return paths
