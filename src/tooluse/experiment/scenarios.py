"""What is run: the paper's 12 configurations, the extended study, and their seeds.

Every run is a :class:`RunSpec`: one tool, one method, one true action point P (where
the workpiece and its marker are), the perception noise that corrupts the P the planner
sees, the temporal scaling ``tau`` and an optional motion of P during execution. A run's
``key`` names it uniquely inside an experiment; its ``pair_key`` is the key without the
method, so both methods of a pair get the *same* seed, hence the same noise draw and the
same executor seed (the paired design).

Seeds: a run's random state is ``numpy.random.SeedSequence(master_seed, spawn_key=words)``
with ``words`` the first 4 x 32 bits of SHA-256(``pair_key``): independent of the run
order, of the number of workers and of the other runs in the experiment.

The configurations are fixed here, before any result is seen; they were chosen from the
reach of the arm holding the tool (see ``docs/experiment.md``), never from outcomes.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from tooluse._schema import TOOLS, check_arm
from tooluse._validate import MAX_DURATION_SCALE, MIN_DURATION_SCALE, as_float, as_int, seen
from tooluse.errors import ValidationError
from tooluse.frames import Pose

#: The method labels understood by ``ToolUseModel.learn(demo, method=...)``.
METHODS: tuple[str, ...] = ("dmp", "sequential-cartesian", "sequential-joint")
#: The paper's Sequential-MPs baseline: an end-to-end model per primitive (start and end
#: pose relative to the action point) executed by querying IK for the end pose and moving
#: in joint space (Sec. IV-D, Fig. 15 right).
PAPER_BASELINE = "sequential-joint"
PAPER_METHODS: tuple[str, str] = (PAPER_BASELINE, "dmp")

#: Paper grid: 3 rows (x, forward) x 4 columns (y, lateral) with 0.10 m spacing. Offsets are
#: from the seen action point, y given for a right tool arm (mirrored for a left one). Chosen
#: by reachability only (docs/experiment.md): every key pose of both arms (the goals both
#: methods share) is reachable by IK at all 12 points for all three tools. Beyond the seen
#: x (0.75 m) a row of four is not reachable, so the grid extends towards the robot; in y
#: the seen point is inside (one column outwards, two towards the mid-plane).
GRID_DX: tuple[float, ...] = (-0.20, -0.10, 0.0)
GRID_DY_RIGHT_ARM: tuple[float, ...] = (-0.10, 0.0, 0.10, 0.20)
#: Extended study: P sampled uniformly in the paper grid's rectangle widened by this margin
#: (m) on every side, yaw of P uniform in +-YAW_RANGE about the seen yaw.
EXTENDED_MARGIN = 0.05
YAW_RANGE = math.radians(30.0)

#: Most action points per tool of the extended study (``ExtendedDesign.n_points``,
#: ``tooluse experiment --points``); the default study has 40.
MAX_POINTS = 1000
#: Most noise levels and most temporal scalings of an extended design.
MAX_LEVELS = 20

#: Tools besides the built-in ones that runs may name: those an experiment was given a
#: tool spec for (:func:`tooluse.experiment.run_protocol` registers them).
_SPEC_TOOLS: set[str] = set()


def register_tool_names(names: Sequence[str]) -> None:
    """Let runs name these tools (an experiment holds a tool spec for each)."""
    from tooluse._schema import check_tool

    _SPEC_TOOLS.update(check_tool("tool spec name", n) for n in names)


#: Fallback seen action point when tooluse.sim.teacher is not available (fake trials).
_FALLBACK_SEEN = {"right": (0.70, -0.15, -0.05), "left": (0.70, 0.15, -0.05)}

#: How the planner learns P: ``truth`` (the true P), ``noise`` (the marker-noise model,
#: sigma per condition) or ``camera`` (the head camera's ArUco detection, see
#: :mod:`tooluse.experiment.perception`).
PERCEPTION_MODES: tuple[str, ...] = ("truth", "noise", "camera")


@dataclass(frozen=True)
class RunSpec:
    """One run of one method at one configuration (all lengths in m, angles in rad)."""

    protocol: str
    tool: str
    method: str
    config_id: str
    position: tuple[float, float, float]  #: true action point P (world = Baxter base)
    quaternion: tuple[float, float, float, float]  #: true P orientation, xyzw
    tool_arm: str = "right"
    condition: str = "nominal"
    region: str = "grid"  #: "seen", "grid", "interpolation" or "extrapolation"
    distance_from_seen: float = 0.0  #: horizontal distance of P from the seen P
    yaw_offset: float = 0.0  #: yaw of P relative to the seen P
    noise_position_sigma: float = 0.0  #: per-axis std of the marker position error
    noise_orientation_sigma: float = 0.0  #: per-axis std of the marker rotation error
    tau: float = 1.0  #: temporal scaling (>1 slower)
    move: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: displacement of P during the run
    master_seed: int = 0
    #: how the planner gets P: "truth", "noise" (the sigmas above) or "camera"; None
    #: (default) becomes "noise" when a sigma is set, else "truth"
    perception: str = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.tool not in TOOLS and self.tool not in _SPEC_TOOLS:
            known = [*TOOLS, *sorted(_SPEC_TOOLS)]
            raise ValidationError(f"RunSpec.tool must be one of {known} (or a tool the "
                                  f"experiment has a tool spec for), got {self.tool!r}")
        if self.method not in METHODS:
            raise ValidationError(
                f"RunSpec.method must be one of {list(METHODS)}, got {self.method!r}"
            )
        check_arm("RunSpec.tool_arm", self.tool_arm)
        if not self.tau > 0:
            raise ValidationError(f"RunSpec.tau must be > 0, got {self.tau!r}")
        if self.noise_position_sigma < 0 or self.noise_orientation_sigma < 0:
            raise ValidationError(
                "RunSpec noise sigmas must be >= 0, got "
                f"{self.noise_position_sigma!r}, {self.noise_orientation_sigma!r}"
            )
        if self.perception is None:
            noisy = self.noise_position_sigma > 0 or self.noise_orientation_sigma > 0
            object.__setattr__(self, "perception", "noise" if noisy else "truth")
        if self.perception not in PERCEPTION_MODES:
            raise ValidationError(
                f"RunSpec.perception must be one of {list(PERCEPTION_MODES)}, got "
                f"{self.perception!r}"
            )
        if self.perception != "noise" and (
            self.noise_position_sigma > 0 or self.noise_orientation_sigma > 0
        ):
            raise ValidationError(
                f"RunSpec with perception={self.perception!r} must have zero noise sigmas, got "
                f"{self.noise_position_sigma!r}, {self.noise_orientation_sigma!r}; use "
                "perception='noise' for the marker-noise model"
            )
        for name in ("protocol", "config_id", "condition"):
            value = getattr(self, name)
            if not value or "/" in value or "__" in value:
                raise ValidationError(
                    f"RunSpec.{name} must be a non-empty name without '/' or '__', "
                    f"got {value!r}"
                )

    @property
    def pair_key(self) -> str:
        """The run's key without the method: both methods of a pair share it (and a seed)."""
        return f"{self.protocol}/{self.tool}/{self.condition}/{self.config_id}"

    @property
    def key(self) -> str:
        return f"{self.pair_key}/{self.method}"

    @property
    def action_point(self) -> Pose:
        """The true action point P."""
        return Pose(np.array(self.position), np.array(self.quaternion))

    @property
    def moving(self) -> bool:
        return any(v != 0.0 for v in self.move)

    def seed_sequence(self) -> np.random.SeedSequence:
        return run_seed_sequence(self.master_seed, self.pair_key)

    def perceived_action_point(self) -> Pose:
        """P as the AR marker reports it: the true P with this run's noise draw.

        The unit draw depends only on (protocol, tool, config_id), not on the method or the
        condition: both methods see the same perceived P, and the noise levels of one
        configuration are scaled copies of one draw (common random numbers). Position
        noise: N(0, sigma_p^2) per axis; orientation noise: a rotation vector
        N(0, sigma_r^2) per axis applied in the marker frame.

        For ``perception == "truth"`` this is the true P; for ``"camera"`` P comes from the
        rendered image, which needs the scene: see
        :func:`tooluse.experiment.perception.perceive_run`.
        """
        if self.perception == "camera":
            raise ValidationError(
                f"run {self.key!r} perceives P with the camera; call "
                "tooluse.experiment.perception.perceive_run(spec, scene) instead"
            )
        if self.perception == "truth":
            return self.action_point
        noise_key = f"{self.protocol}/{self.tool}/{self.config_id}/marker-noise"
        rng = np.random.default_rng(run_seed_sequence(self.master_seed, noise_key))
        dp = rng.normal(0.0, 1.0, 3) * self.noise_position_sigma
        dr = rng.normal(0.0, 1.0, 3) * self.noise_orientation_sigma
        true = self.action_point
        rot = true.rotation * Rotation.from_rotvec(dr)
        return Pose(true.position + dp, rot.as_quat())

    def perception_seed_sequence(self) -> np.random.SeedSequence:
        """Seeds the camera's image noise; shared by both methods of a pair."""
        return run_seed_sequence(self.master_seed, f"{self.pair_key}/camera")

    def executor_seed(self) -> int:
        """The seed handed to the executor (shared by both methods of a pair)."""
        return int(self.seed_sequence().generate_state(1, dtype=np.uint32)[0])

    def to_row(self) -> dict[str, Any]:
        """Flat columns for the results table."""
        row: dict[str, Any] = {"key": self.key, "pair_key": self.pair_key}
        for name, value in asdict(self).items():
            if name == "position":
                row.update(zip(("x", "y", "z"), (float(v) for v in value), strict=True))
            elif name == "quaternion":
                row.update(zip(("qx", "qy", "qz", "qw"), (float(v) for v in value), strict=True))
            elif name == "move":
                row.update(
                    zip(("move_x", "move_y", "move_z"), (float(v) for v in value), strict=True)
                )
            else:
                row[name] = value
        return row

    @classmethod
    def from_row(cls, row: dict[str, Any]) -> RunSpec:
        kwargs = {
            name: row[name]
            for name in (
                "protocol", "tool", "method", "config_id", "tool_arm", "condition", "region",
                "distance_from_seen", "yaw_offset", "noise_position_sigma",
                "noise_orientation_sigma", "tau", "master_seed",
            )
        }
        # rows written before the perception column: inferred from the sigmas
        kwargs["perception"] = row.get("perception") or None
        return cls(
            position=(row["x"], row["y"], row["z"]),
            quaternion=(row["qx"], row["qy"], row["qz"], row["qw"]),
            move=(row["move_x"], row["move_y"], row["move_z"]),
            **kwargs,
        )


def run_seed_sequence(master_seed: int, key: str) -> np.random.SeedSequence:
    """``SeedSequence`` for ``key`` under ``master_seed`` (stable across Python runs)."""
    if master_seed < 0:
        raise ValidationError(f"master_seed must be >= 0, got {master_seed!r}")
    digest = hashlib.sha256(key.encode("utf-8")).digest()
    words = tuple(int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4))
    return np.random.SeedSequence(master_seed, spawn_key=words)


def seen_action_point(tool: str, tool_arm: str = "right") -> Pose:
    """The action point of the demonstration: the teacher's, or a fixed fallback."""
    teacher = _optional_module("tooluse.sim.teacher")
    if teacher is not None and hasattr(teacher, "seen_action_point"):
        try:
            return teacher.seen_action_point(tool, tool_arm=tool_arm)
        except TypeError:
            return teacher.seen_action_point(tool)
    return Pose(np.array(_FALLBACK_SEEN[check_arm("tool_arm", tool_arm)]), np.array([0, 0, 0, 1.0]))


def _optional_module(name: str) -> Any:
    """``name`` imported, or None when it (or something it needs) is not installed/built."""
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError:
        return None


@dataclass(frozen=True)
class Configuration:
    """One placement of the action point, before methods and conditions are crossed."""

    config_id: str
    pose: Pose
    region: str
    distance_from_seen: float
    yaw_offset: float


def _lateral_sign(tool_arm: str) -> float:
    return 1.0 if check_arm("tool_arm", tool_arm) == "right" else -1.0


def grid_offsets(tool_arm: str = "right") -> list[tuple[float, float]]:
    """The 12 (dx, dy) offsets of the paper grid from the seen P, row-major."""
    sign = _lateral_sign(tool_arm)
    return [(dx, sign * dy) for dx in GRID_DX for dy in GRID_DY_RIGHT_ARM]


def paper_configurations(seen: Pose, tool_arm: str = "right") -> list[Configuration]:
    """The 12 configurations (Fig. 14): a 3 x 4 grid on the table, the seen one inside.

    Every configuration keeps the seen P's height and orientation; ids are ``c00``..``c11``
    row-major (rows: x from near to far; columns: y as in :data:`GRID_DY_RIGHT_ARM`).
    """
    configs = []
    for i, (dx, dy) in enumerate(grid_offsets(tool_arm)):
        pos = seen.position + np.array([dx, dy, 0.0])
        configs.append(
            Configuration(
                config_id=f"c{i:02d}",
                pose=Pose(pos, seen.quaternion.copy()),
                region="seen" if dx == 0.0 and dy == 0.0 else "grid",
                distance_from_seen=float(math.hypot(dx, dy)),
                yaw_offset=0.0,
            )
        )
    return configs


def grid_hull(seen: Pose, tool_arm: str = "right") -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) of the paper grid: its convex hull is this rectangle."""
    offsets = np.array(grid_offsets(tool_arm))
    x = seen.position[0] + offsets[:, 0]
    y = seen.position[1] + offsets[:, 1]
    return float(x.min()), float(x.max()), float(y.min()), float(y.max())


def sample_configurations(
    seen: Pose,
    n: int,
    rng: np.random.Generator,
    tool_arm: str = "right",
    *,
    margin: float = EXTENDED_MARGIN,
    yaw_range: float = YAW_RANGE,
    accept: Callable[[Pose], bool] | None = None,
    max_tries: int = 100,
) -> list[Configuration]:
    """``n`` random action points around the seen one, labelled by the grid's hull.

    Positions are uniform in the grid rectangle widened by ``margin`` on each side (same
    height as the seen P), yaw uniform in ``+-yaw_range``. ``region`` is "interpolation"
    when the position lies inside the convex hull of the paper grid, else "extrapolation".
    ``accept`` (optional) rejects placements (e.g. a method-neutral reachability test);
    rejection never looks at any method's outcome.
    """
    if n < 0:
        raise ValidationError(f"n must be >= 0, got {n!r}")
    x0, x1, y0, y1 = grid_hull(seen, tool_arm)
    configs: list[Configuration] = []
    tries = 0
    while len(configs) < n:
        tries += 1
        if tries > max_tries * max(n, 1):
            raise ValidationError(
                f"only {len(configs)} of {n} sampled action points were accepted after "
                f"{tries - 1} tries; widen the workspace or relax the accept test"
            )
        x = rng.uniform(x0 - margin, x1 + margin)
        y = rng.uniform(y0 - margin, y1 + margin)
        yaw = rng.uniform(-yaw_range, yaw_range)
        rot = Rotation.from_euler("z", yaw) * seen.rotation
        pose = Pose(np.array([x, y, seen.position[2]]), rot.as_quat())
        if accept is not None and not accept(pose):
            continue
        inside = x0 - 1e-9 <= x <= x1 + 1e-9 and y0 - 1e-9 <= y <= y1 + 1e-9
        configs.append(
            Configuration(
                config_id=f"p{len(configs):03d}",
                pose=pose,
                region="interpolation" if inside else "extrapolation",
                distance_from_seen=float(
                    math.hypot(x - seen.position[0], y - seen.position[1])
                ),
                yaw_offset=float(yaw),
            )
        )
    return configs


def _spec(
    protocol: str,
    tool: str,
    method: str,
    config: Configuration,
    tool_arm: str,
    master_seed: int,
    **extra: Any,
) -> RunSpec:
    return RunSpec(
        protocol=protocol,
        tool=tool,
        method=method,
        config_id=config.config_id,
        position=tuple(float(v) for v in config.pose.position),  # type: ignore[arg-type]
        quaternion=tuple(float(v) for v in config.pose.quaternion),  # type: ignore[arg-type]
        tool_arm=tool_arm,
        region=config.region,
        distance_from_seen=config.distance_from_seen,
        yaw_offset=config.yaw_offset,
        master_seed=master_seed,
        **extra,
    )


def check_perception(perception: str) -> str:
    if perception not in PERCEPTION_MODES:
        raise ValidationError(
            f"perception must be one of {list(PERCEPTION_MODES)}, got {perception!r}"
        )
    return perception


def paper_protocol(
    tools: Sequence[str] = TOOLS,
    methods: Sequence[str] = PAPER_METHODS,
    *,
    tool_arm: str = "right",
    master_seed: int = 0,
    configs: Iterable[str] | None = None,
    seen: Callable[[str, str], Pose] = seen_action_point,
    perception: str = "truth",
    noise_levels: Sequence[tuple[float, float]] | None = None,
) -> list[RunSpec]:
    """Sec. IV-D: every tool, every method, the 12 grid configurations (tau 1).

    ``configs`` restricts to some configuration ids (the reduced protocol of the tests).
    ``perception``: ``truth`` (the paper: the planner gets the true P) and ``camera`` run
    one condition, ``nominal``, so their runs share keys and seeds (a camera experiment
    is paired with a truth one run for run); ``noise`` runs every configuration at each
    of the extended design's marker-noise levels (``noise_levels``, default
    ``ExtendedDesign().noise_levels``), as conditions ``noise-<p>mm-<r>deg``.
    """
    check_perception(perception)
    wanted = None if configs is None else set(configs)
    conditions: list[tuple[str, dict[str, Any]]] = [("nominal", {})]
    if perception == "noise":
        levels = ExtendedDesign().noise_levels if noise_levels is None else noise_levels
        conditions = [
            (noise_condition(sp, sr), {"noise_position_sigma": sp, "noise_orientation_sigma": sr})
            for sp, sr in levels
        ]
    specs = []
    for tool in tools:
        for config in paper_configurations(seen(tool, tool_arm), tool_arm):
            if wanted is not None and config.config_id not in wanted:
                continue
            for condition, extra in conditions:
                for method in methods:
                    specs.append(
                        _spec("paper", tool, method, config, tool_arm, master_seed,
                              condition=condition, perception=perception, **extra)
                    )
    return specs


@dataclass(frozen=True)
class ExtendedDesign:
    """Size and factors of the extended study (defaults: the documented default study)."""

    n_points: int = 40
    #: (position sigma m, orientation sigma rad) levels. The first level (no noise: the
    #: nominal condition) runs on every point, the others on the first ``n_noise_points``.
    noise_levels: tuple[tuple[float, float], ...] = (
        (0.0, 0.0),
        (0.002, math.radians(1.0)),
        (0.005, math.radians(2.0)),
    )
    n_noise_points: int = 40
    #: temporal scalings other than 1, each on the first ``n_tau_points`` points, no noise.
    taus: tuple[float, ...] = (0.5, 2.0)
    n_tau_points: int = 12
    #: moving action point: displacement (m) in a random horizontal direction, on the first
    #: ``n_moving_points`` points, no noise. 0 points disables it.
    move_distance: float = 0.03
    n_moving_points: int = 20
    margin: float = EXTENDED_MARGIN
    yaw_range: float = YAW_RANGE

    def __post_init__(self) -> None:
        as_int("ExtendedDesign.n_points", self.n_points, low=1, high=MAX_POINTS,
               fix="the default study has 40 points per tool")
        for name in ("n_noise_points", "n_tau_points", "n_moving_points"):
            as_int(f"ExtendedDesign.{name}", getattr(self, name))
        _check_pairs("ExtendedDesign.noise_levels", self.noise_levels,
                     ((0.0, 0.1, "m"), (0.0, math.pi, "rad")))
        if not isinstance(self.taus, tuple | list) or len(self.taus) > MAX_LEVELS:
            raise ValidationError(f"ExtendedDesign.taus must be a tuple of at most {MAX_LEVELS} "
                                  f"temporal scalings, got {seen(self.taus)}")
        for i, tau in enumerate(self.taus):
            as_float(f"ExtendedDesign.taus[{i}]", tau, low=MIN_DURATION_SCALE,
                     high=MAX_DURATION_SCALE, fix="1 is the demonstrated speed, 2 twice as slow")
        as_float("ExtendedDesign.move_distance", self.move_distance, low=0.0, high=0.5, unit="m")
        as_float("ExtendedDesign.margin", self.margin, low=0.0, high=0.5, unit="m")
        as_float("ExtendedDesign.yaw_range", self.yaw_range, low=0.0, high=math.pi, unit="rad")
        subsets = (self.n_noise_points, self.n_tau_points, self.n_moving_points)
        if max(subsets) > self.n_points or min(subsets) < 0:
            raise ValidationError(
                "ExtendedDesign.n_noise_points, n_tau_points and n_moving_points must be in "
                f"0..n_points, got {subsets} with n_points={self.n_points}"
            )

    def nominal_only(self) -> ExtendedDesign:
        """The same points with the nominal condition only (no noise, tau 1, P still)."""
        return replace(self, noise_levels=(self.noise_levels[0],), taus=(), n_tau_points=0,
                       n_moving_points=0)

    def scaled(self, n_points: int) -> ExtendedDesign:
        """The same design with ``n_points`` points (the subsets scaled alike)."""
        as_int("n_points", n_points, low=1, high=MAX_POINTS,
               fix="the default study has 40 points per tool")
        f = n_points / self.n_points
        return replace(
            self,
            n_points=n_points,
            n_noise_points=round(f * self.n_noise_points),
            n_tau_points=round(f * self.n_tau_points),
            n_moving_points=round(f * self.n_moving_points),
        )


def _check_pairs(name: str, value: object,
                 ranges: tuple[tuple[float, float, str], tuple[float, float, str]]) -> None:
    """``value``: 1 to :data:`MAX_LEVELS` (a, b) pairs, each number in its range."""
    if not isinstance(value, tuple | list) or not 1 <= len(value) <= MAX_LEVELS:
        raise ValidationError(f"{name} must be a tuple of 1 to {MAX_LEVELS} (position sigma m, "
                              f"orientation sigma rad) pairs, got {seen(value)}")
    for i, pair in enumerate(value):
        if not isinstance(pair, tuple | list) or len(pair) != 2:
            raise ValidationError(f"{name}[{i}] must be a (position sigma m, orientation "
                                  f"sigma rad) pair, got {seen(pair)}")
        for x, (low, high, unit) in zip(pair, ranges, strict=True):
            as_float(f"{name}[{i}]", x, low=low, high=high, unit=unit)


def config_ids(protocol: str, design: ExtendedDesign | None = None) -> tuple[str, ...]:
    """The configuration ids of ``protocol``: ``c00``..``c11`` (the paper grid) or
    ``p000``.. (one per action point of the extended ``design``)."""
    if protocol == "paper":
        return tuple(f"c{i:02d}" for i in range(len(GRID_DX) * len(GRID_DY_RIGHT_ARM)))
    return tuple(f"p{i:03d}" for i in range((design or ExtendedDesign()).n_points))


def check_configs(
    configs: object, protocol: str, design: ExtendedDesign | None = None
) -> tuple[str, ...] | None:
    """``configs`` (None: all) as a tuple of configuration ids of ``protocol``; an unknown
    id, a repeated one or an empty selection is a ValidationError listing the valid ids."""
    if configs is None:
        return None
    valid = config_ids(protocol, design)
    listed = (f"{valid[0]}..{valid[-1]}" if len(valid) > 12 else ", ".join(valid))
    if isinstance(configs, str | bytes | Mapping) or not isinstance(configs, Iterable):
        raise ValidationError(f"configs must be a list of configuration ids ({listed}) or "
                              f"None, got {seen(configs)}")
    chosen = list(itertools.islice(configs, len(valid) + 1))
    if not chosen:
        raise ValidationError(f"configs selects no configuration; pass some of {listed} "
                              "(or None for all)")
    known = set(valid)
    picked: list[str] = []
    for c in chosen:
        if not isinstance(c, str) or c not in known:
            raise ValidationError(f"configs names the unknown configuration {seen(c)}; the "
                                  f"{protocol} protocol's are {listed}")
        if c in picked:
            raise ValidationError(f"configs names the configuration {c!r} twice")
        picked.append(c)
    return tuple(picked)


def noise_condition(sigma_p: float, sigma_r: float) -> str:
    return f"noise-{sigma_p * 1000:g}mm-{math.degrees(sigma_r):g}deg"


def extended_protocol(
    tools: Sequence[str] = TOOLS,
    methods: Sequence[str] = PAPER_METHODS,
    *,
    design: ExtendedDesign | None = None,
    tool_arm: str = "right",
    master_seed: int = 0,
    seen: Callable[[str, str], Pose] = seen_action_point,
    accept: Callable[[str, Pose], bool] | None = None,
    moving_supported: bool = True,
    perception: str = "noise",
) -> list[RunSpec]:
    """The powered study: random P (with yaw), marker noise, tau and a moving P.

    Conditions (each crossed with both methods on identical seeds): ``noise-0mm-0deg`` (the
    nominal condition) on all points, the other ``noise-<p>mm-<r>deg`` levels on the first
    ``n_noise_points``, ``tau-<t>`` on the first ``n_tau_points``, ``moving-<d>cm`` on the
    first ``n_moving_points`` (skipped when ``moving_supported`` is False).

    ``perception``: ``noise`` (default) is the design above; ``truth`` keeps only the
    nominal noise level (sigma 0, the planner gets the true P); ``camera`` replaces the
    noise levels by one condition ``camera`` on every point (P detected in the head
    camera's image). The tau and moving conditions use the same perception (for
    ``noise``: none, sigma 0).
    """
    check_perception(perception)
    design = design or ExtendedDesign()
    specs: list[RunSpec] = []
    for tool in tools:
        rng = np.random.default_rng(run_seed_sequence(master_seed, f"extended/points/{tool}"))
        tool_accept = None if accept is None else (lambda p, t=tool: accept(t, p))
        configs = sample_configurations(
            seen(tool, tool_arm),
            design.n_points,
            rng,
            tool_arm,
            margin=design.margin,
            yaw_range=design.yaw_range,
            accept=tool_accept,
        )
        directions = rng.uniform(0.0, 2 * math.pi, len(configs))
        for i, config in enumerate(configs):
            conditions: list[tuple[str, dict[str, Any]]] = []
            if perception == "camera":
                conditions.append(("camera", {}))
            for level, (sp, sr) in enumerate(design.noise_levels):
                if perception == "camera" or (perception == "truth" and (sp > 0 or sr > 0)):
                    continue
                if level > 0 and i >= design.n_noise_points:
                    continue
                conditions.append(
                    (
                        noise_condition(sp, sr),
                        {"noise_position_sigma": sp, "noise_orientation_sigma": sr},
                    )
                )
            if i < design.n_tau_points:
                conditions.extend((f"tau-{t:g}", {"tau": t}) for t in design.taus)
            if moving_supported and design.move_distance > 0 and i < design.n_moving_points:
                d = design.move_distance
                move = (d * math.cos(directions[i]), d * math.sin(directions[i]), 0.0)
                conditions.append((f"moving-{d * 100:g}cm", {"move": move}))
            for condition, extra in conditions:
                for method in methods:
                    specs.append(
                        _spec(
                            "extended", tool, method, config, tool_arm, master_seed,
                            condition=condition, perception=perception, **extra,
                        )
                    )
    return specs


__all__ = [
    "GRID_DX",
    "GRID_DY_RIGHT_ARM",
    "MAX_POINTS",
    "METHODS",
    "PAPER_BASELINE",
    "PAPER_METHODS",
    "PERCEPTION_MODES",
    "Configuration",
    "ExtendedDesign",
    "RunSpec",
    "check_configs",
    "check_perception",
    "config_ids",
    "extended_protocol",
    "grid_hull",
    "grid_offsets",
    "noise_condition",
    "paper_configurations",
    "paper_protocol",
    "run_seed_sequence",
    "sample_configurations",
    "seen_action_point",
]
