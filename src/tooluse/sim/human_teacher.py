"""A human-like kinesthetic teacher: how a person moves Baxter's arms in zero-gravity mode.

The scripted teacher (:mod:`tooluse.sim.teacher`) demonstrates every tool the same way:
minimum-jerk pieces through fixed via points, the cuff pressed exactly when an arm starts
and stops, every demonstration from neutral with the nominal grasp. This teacher follows the
same script (the same key poses, :func:`~tooluse.sim.teacher.use_poses`; the same plan
steps and labels; the same execution path,
:func:`~tooluse.sim.teacher.run_teaching_script` and
:func:`~tooluse.sim.teacher.episode_to_demonstration`) but draws, per demonstration and
seed, what people do (docs/teacher.md gives the model and where each range comes from):

* **velocity profiles** that are skewed bell shapes (a beta-function profile whose peak
  falls before mid-movement, Plamondon 1995), of variable sharpness, sometimes the sum of two
  overlapping submovements (two speed peaks, Meyer et al. 1988), with durations varying
  about +-40 % for the same motion;
* **target errors**: the end of a piece over- or undershoots its goal by 5-25 mm along the
  motion, followed by a corrective submovement (Meyer et al. 1988; Fitts 1954); the last
  centimetres into the use and press poses only undershoot, so the tool never dips into the
  workpiece and the fingers never push into the tool;
* **pauses** mid-motion (0.2-1.5 s) and **detours** (the path bulges a few cm off the
  straight route, never downwards);
* **tremor** (band-limited 8-12 Hz noise on the active arm, Elble & Koller 1990) and a
  slow **drift** (a few mm) of an arm at rest, gone once the hand takes it again;
* the **cuff** pressed as people press it (Akgun et al. 2012): on up to 1 s before the arm
  moves, sometimes only up to 0.3 s after it started, off late while the arm is already
  still; now and then a second short **correction** activation of the same arm (the person
  put the arm 1-2 cm off, switched off, and nudges it to where it was meant to be);
* the **press** held 0.3-2 s, sometimes **twice** where once was meant (the gripper closes,
  opens for ~0.2 s, closes again; the tacker's inverse pattern);
* **start poses** a few cm and up to 15 deg from neutral (the simulated arms start there:
  IK to the start pose) and a **grasp** a few mm and up to 5 deg (about the grip site's
  approach axis) off the spec's (the simulated tool is held that way; the person aims the
  *tip*, so the grip pose at use differs). Replay and execution keep the nominal grasp.

Every mechanism has a rate (probability per demonstration, activation or motion piece) and
a size, fields of :class:`HumanTeacherParams` (presets :data:`LEVELS`, or a TOML file:
:func:`load_teacher_config`). :func:`human_script` draws one demonstration as a
:class:`HumanScript` (the plan, S1/S2 and the :class:`HumanIntent`: what was meant and what
deviated); :func:`script_demonstration` turns it into a
:class:`~tooluse.demo.Demonstration` without simulation (a segmentation study over
thousands of demonstrations); :func:`human_teach_run` executes it on the simulated Baxter,
judged by the monitor and the careful person's clearances, redrawing a failed draw with the
next seed (``seed + 1``, ``seed + 2``, ... up to ``params.max_redraws`` times).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.special import betainc

from tooluse._schema import ARMS, check_arm, other_arm
from tooluse.demo import ArmRecording, Demonstration
from tooluse.errors import DemonstrationError, FileFormatError, ToolUseError, ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.plan import ArmPlan, Plan
from tooluse.sim.teacher import (
    MIN_PIECE,
    RATE,
    TeachingScript,
    ToolLike,
    _ScriptSteps,
    _Track,
    _tremor,
    use_poses,
)
from tooluse.sim.tools import resolve_tool
from tooluse.sim.toolspec import ToolSpec

SOURCE = "tooluse.sim.human_teacher"
#: the intended segment labels of every tool's demonstration (the scripted structure)
INTENDED_LABELS = ("mp0", "mp1.before", "mp1.during", "mp1.after", "mp2")
#: the presets of :class:`HumanTeacherParams`
LEVELS = ("low", "typical", "high")
#: how large a teacher config file may be (bytes), read before parsing
MAX_CONFIG_BYTES = 64 * 1024
#: fixed shape constants of the mechanisms (not rates or sizes, so not in the config):
SUBMOVEMENT_SHARE = (0.1, 0.3)  #: share of a piece's way the second submovement covers
SUBMOVEMENT_FIRST = (0.55, 0.75)  #: duration of the first submovement (share of the piece)
SUBMOVEMENT_OVERLAP = (0.05, 0.15)  #: the second starts this share before the first ends
PAUSE_AT = (0.3, 0.7)  #: where in a piece (share of its samples) a pause falls
CORRECTIVE_DURATION = (0.3, 0.6)  #: s, the corrective submovement after a target error
CORRECTION_GAP = (0.3, 1.0)  #: s, from switching off to the correction activation
MIN_PAUSED_PIECE = 40  #: samples: shorter pieces get neither a pause nor two submovements


# ----------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class ParamInfo:
    """What a parameter means: its unit, its allowed bounds and where its range comes from."""

    kind: str  #: "range" (a (low, high) pair), "rate" (probability), "value" or "count"
    lo: float  #: smallest allowed value (for a range: of each end)
    hi: float  #: largest allowed value
    unit: str
    doc: str
    min_width: float = 0.0  #: for a range: the least high - low


#: Every parameter of :class:`HumanTeacherParams`: unit, the bounds a config may set and
#: the source of the typical range (the references are listed in docs/teacher.md).
PARAMETERS: dict[str, ParamInfo] = {
    "speed": ParamInfo("range", 0.02, 0.6, "m/s",
                       "mean hand speed of a free piece; guided arm motions of 0.1-0.25 m/s "
                       "in kinesthetic teaching (Akgun et al. 2012), as the scripted teacher"),
    "slow_speed": ParamInfo("range", 0.01, 0.2, "m/s",
                            "mean speed of the last centimetres into the use or press pose: "
                            "a precise end slows the motion (Fitts 1954)"),
    "turn_rate": ParamInfo("range", 0.1, 3.0, "rad/s", "mean turning rate of the hand"),
    "duration_spread": ParamInfo("value", 0.0, 0.6, "1",
                                 "a piece's duration is multiplied by U(1 - d, 1 + d): "
                                 "repeated reaches vary by tens of percent (the brief's +-40 %)"),
    "peak_time": ParamInfo("range", 0.2, 0.8, "1",
                           "time of peak speed as a fraction of the piece; human reaches "
                           "peak early, 0.35-0.5 (asymmetric, lognormal-like profiles, "
                           "Plamondon 1995; minimum jerk: 0.5)"),
    "sharpness": ParamInfo("range", 4.5, 20.0, "1",
                           "a + b of the beta-function speed profile: larger is a narrower "
                           "peak (minimum jerk is a + b = 6); varies the peak speed"),
    "submovement_rate": ParamInfo("rate", 0.0, 1.0, "1/piece",
                                  "probability a piece is two overlapping submovements (two "
                                  "speed peaks; Meyer et al. 1988 find them in a large share "
                                  "of aimed movements)"),
    "target_error_rate": ParamInfo("rate", 0.0, 1.0, "1/piece",
                                   "probability a piece ends off its goal and a corrective "
                                   "submovement follows (Meyer et al. 1988)"),
    "target_error": ParamInfo("range", 0.0, 0.04, "m",
                              "size of that over-/undershoot along the motion (5-25 mm: the "
                              "end-point scatter of fast reaches, Fitts 1954; Meyer et al. 1988)"),
    "pause_rate": ParamInfo("rate", 0.0, 1.0, "1/piece",
                            "probability of a pause mid-motion (teachers stop to look, Akgun "
                            "et al. 2012)"),
    "pause": ParamInfo("range", 0.0, 3.0, "s", "length of a pause (0.2-1.5 s)"),
    "detour_rate": ParamInfo("rate", 0.0, 1.0, "1/piece",
                             "probability a free piece bulges off the straight route"),
    "detour": ParamInfo("range", 0.0, 0.1, "m",
                        "largest distance of the bulging path from the straight route (a few "
                        "cm: hand paths are only roughly straight, Flash & Hogan 1985)"),
    "dwell": ParamInfo("range", 0.0, 3.0, "s", "pause at a via point or at the end of a motion"),
    "idle": ParamInfo("range", 0.05, 5.0, "s", "both arms idle (start, between MPs, end)"),
    "tremor_rms": ParamInfo("value", 0.0, 0.002, "m",
                            "per-axis RMS of the active hand's tremor (physiological tremor is "
                            "sub-millimetre; Elble & Koller 1990), as the scripted teacher"),
    "tremor_band": ParamInfo("range", 1.0, 20.0, "Hz",
                             "tremor band: physiological tremor 8-12 Hz (Elble & Koller 1990); "
                             "at least 0.5 Hz wide", min_width=0.5),
    "drift": ParamInfo("range", 0.0, 0.01, "m",
                       "slow drift of an arm at rest over one stretch (imperfect gravity "
                       "compensation in zero-gravity mode: a few mm)"),
    "cuff_lead": ParamInfo("range", 0.0, 2.0, "s",
                           "cuff pressed this long before the arm moves (up to 1 s)"),
    "late_on_rate": ParamInfo("rate", 0.0, 1.0, "1/activation",
                              "probability the cuff is pressed only after the arm started"),
    "late_on": ParamInfo("range", 0.0, 0.5, "s",
                         "how long after the start of the motion (up to 0.3 s)"),
    "cuff_lag": ParamInfo("range", 0.0, 2.0, "s",
                          "cuff released this long after the arm is still (released late)"),
    "correction_rate": ParamInfo("rate", 0.0, 1.0, "1/activation",
                                 "probability the person corrects the pose after switching "
                                 "off: a second short activation (Akgun et al. 2012: "
                                 "teachers revise key poses)"),
    "correction": ParamInfo("range", 0.0, 0.04, "m",
                            "how far the pose was off and is nudged (1-2 cm)"),
    "correction_duration": ParamInfo("range", 0.3, 4.0, "s",
                                     "length of the correction activation (~1 s)"),
    "press_hold": ParamInfo("range", 0.1, 5.0, "s",
                            "time the gripper holds the button (0.3-2 s)"),
    "double_press_rate": ParamInfo("rate", 0.0, 1.0, "1/press",
                                   "probability of two presses where one was meant (the tool "
                                   "did not seem to react)"),
    "double_press_gap": ParamInfo("range", 0.05, 1.0, "s",
                                  "the gripper lets go this long between the presses (~0.2 s)"),
    "start_offset": ParamInfo("range", 0.0, 0.1, "m",
                              "start pose distance from neutral (several cm)"),
    "start_rotation": ParamInfo("range", 0.0, 0.35, "rad",
                                "start pose rotation from neutral (up to 15 deg = 0.26 rad)"),
    "rest_offset": ParamInfo("range", 0.0, 0.02, "m",
                             "where the person puts an arm back at the end, from neutral "
                             "(inside the monitor's 3 cm)"),
    "rest_rotation": ParamInfo("range", 0.0, 0.1, "rad",
                               "and turned from neutral (inside the monitor's 10 deg)"),
    "grasp_offset": ParamInfo("range", 0.0, 0.01, "m",
                              "the tool held off the spec's grasp, in the grip site's frame "
                              "(a few mm)"),
    "grasp_rotation": ParamInfo("range", 0.0, 0.15, "rad",
                                "and turned about the grip site's approach axis (up to 5 deg "
                                "= 0.087 rad)"),
    "max_redraws": ParamInfo("count", 0, 100, "1",
                             "draws after the first a simulated demonstration may take "
                             "before it is refused"),
}


@dataclass(frozen=True)
class HumanTeacherParams:
    """Every parameter of the human teacher (units and sources: :data:`PARAMETERS`).

    A ``(low, high)`` pair is a uniform range drawn per occurrence; a ``*_rate`` is a
    probability per demonstration piece, activation or press. The defaults are the
    ``typical`` preset (:func:`preset`).
    """

    level: str = "typical"  #: the preset this set was made from ("custom" when changed)
    speed: tuple[float, float] = (0.13, 0.19)
    slow_speed: tuple[float, float] = (0.04, 0.07)
    turn_rate: tuple[float, float] = (0.7, 1.1)
    duration_spread: float = 0.4
    peak_time: tuple[float, float] = (0.35, 0.5)
    sharpness: tuple[float, float] = (6.0, 9.0)
    submovement_rate: float = 0.2
    target_error_rate: float = 0.2
    target_error: tuple[float, float] = (0.005, 0.02)
    pause_rate: float = 0.08
    pause: tuple[float, float] = (0.2, 1.0)
    detour_rate: float = 0.3
    detour: tuple[float, float] = (0.015, 0.04)
    dwell: tuple[float, float] = (0.15, 0.5)
    idle: tuple[float, float] = (0.4, 1.0)
    tremor_rms: float = 0.0003
    tremor_band: tuple[float, float] = (8.0, 12.0)
    drift: tuple[float, float] = (0.0, 0.003)
    cuff_lead: tuple[float, float] = (0.1, 1.0)
    late_on_rate: float = 0.15
    late_on: tuple[float, float] = (0.05, 0.3)
    cuff_lag: tuple[float, float] = (0.1, 0.8)
    correction_rate: float = 0.06
    correction: tuple[float, float] = (0.01, 0.02)
    correction_duration: tuple[float, float] = (0.8, 1.2)
    press_hold: tuple[float, float] = (0.3, 2.0)
    double_press_rate: float = 0.05
    double_press_gap: tuple[float, float] = (0.15, 0.25)
    start_offset: tuple[float, float] = (0.0, 0.05)
    start_rotation: tuple[float, float] = (0.0, 0.2)
    rest_offset: tuple[float, float] = (0.0, 0.008)
    rest_rotation: tuple[float, float] = (0.0, 0.03)
    grasp_offset: tuple[float, float] = (0.0, 0.003)
    grasp_rotation: tuple[float, float] = (0.0, 0.06)
    max_redraws: int = 20

    def __post_init__(self) -> None:
        if not isinstance(self.level, str) or self.level not in (*LEVELS, "custom"):
            raise ValidationError(
                f"teacher level must be one of {[*LEVELS, 'custom']}, got {self.level!r}")
        for name, info in PARAMETERS.items():
            value = getattr(self, name)
            _check_value(name, value, info, "HumanTeacherParams")
            if info.kind == "range":
                object.__setattr__(self, name, (float(value[0]), float(value[1])))
            elif info.kind == "count":
                object.__setattr__(self, name, int(value))
            else:
                object.__setattr__(self, name, float(value))

    def to_dict(self) -> dict[str, Any]:
        """The parameters as plain JSON values (pairs as lists)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> HumanTeacherParams:
        """The inverse of :meth:`to_dict` (every field given; validated)."""
        if not isinstance(data, Mapping):
            raise ValidationError(f"teacher parameters must be a mapping, got {_short(data)}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(str(k) for k in data if k not in known)
        if unknown:
            raise ValidationError(f"teacher parameters: unknown keys {unknown}")
        kwargs: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                                  for k, v in data.items()}
        return cls(**kwargs)

    def digest(self) -> str:
        """8 hex digits naming this parameter set (its canonical JSON, level left out)."""
        d = self.to_dict()
        d.pop("level")
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:8]

    def label(self) -> str:
        """``typical`` (a preset as it is) or ``custom-<digest>``: the results folder's
        teacher suffix."""
        if self.level in LEVELS and preset(self.level) == self:
            return self.level
        return f"custom-{self.digest()}"


def _check_value(name: str, value: Any, info: ParamInfo, where: str) -> None:
    what = f"{where}.{name}"
    if info.kind == "range":
        ok = (isinstance(value, tuple | list) and len(value) == 2
              and all(_is_number(v) for v in value))
        if not ok:
            raise ValidationError(
                f"{what} must be a pair [low, high] of numbers in [{info.lo}, {info.hi}] "
                f"{info.unit}, got {_short(value)}")
        lo, hi = float(value[0]), float(value[1])
        if not (info.lo <= lo <= hi <= info.hi):
            raise ValidationError(
                f"{what} must be [low, high] with {info.lo} <= low <= high <= {info.hi} "
                f"{info.unit}, got {_short(value)}")
        if hi - lo < info.min_width:
            raise ValidationError(
                f"{what} must be at least {info.min_width} {info.unit} wide (high - low), got "
                f"{_short(value)}")
        return
    if info.kind == "count":
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or not (
                info.lo <= value <= info.hi):
            raise ValidationError(
                f"{what} must be an integer in [{info.lo:g}, {info.hi:g}], got {_short(value)}")
        return
    if not _is_number(value) or not (info.lo <= float(value) <= info.hi):
        raise ValidationError(
            f"{what} must be a number in [{info.lo}, {info.hi}] {info.unit}, got "
            f"{_short(value)}")


def _is_number(v: Any) -> bool:
    return (not isinstance(v, bool) and isinstance(v, int | float | np.integer | np.floating)
            and math.isfinite(float(v)))


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


_PRESETS: dict[str, dict[str, Any]] = {
    "low": {
        "speed": (0.14, 0.18), "duration_spread": 0.2, "peak_time": (0.4, 0.5),
        "sharpness": (6.0, 7.5), "submovement_rate": 0.08, "target_error_rate": 0.08,
        "target_error": (0.005, 0.012), "pause_rate": 0.03, "pause": (0.2, 0.5),
        "detour_rate": 0.15, "detour": (0.01, 0.025), "drift": (0.0, 0.0015),
        "cuff_lead": (0.1, 0.5), "late_on_rate": 0.05, "late_on": (0.05, 0.15),
        "cuff_lag": (0.1, 0.4), "correction_rate": 0.02, "press_hold": (0.5, 1.2),
        "double_press_rate": 0.01, "start_offset": (0.0, 0.02),
        "start_rotation": (0.0, 0.08), "rest_offset": (0.0, 0.004),
        "grasp_offset": (0.0, 0.0015), "grasp_rotation": (0.0, 0.03),
    },
    "typical": {},
    "high": {
        "speed": (0.12, 0.22), "duration_spread": 0.45, "peak_time": (0.3, 0.5),
        "sharpness": (5.5, 11.0), "submovement_rate": 0.35, "target_error_rate": 0.35,
        "target_error": (0.01, 0.025), "pause_rate": 0.15, "pause": (0.2, 1.5),
        "detour_rate": 0.45, "detour": (0.02, 0.06), "tremor_rms": 0.0006,
        "drift": (0.0, 0.005), "cuff_lead": (0.0, 1.0), "late_on_rate": 0.3,
        "late_on": (0.05, 0.3), "cuff_lag": (0.1, 1.2), "correction_rate": 0.12,
        "press_hold": (0.3, 2.0), "double_press_rate": 0.1, "start_offset": (0.02, 0.07),
        "start_rotation": (0.05, 0.26), "rest_offset": (0.0, 0.012),
        "grasp_offset": (0.001, 0.005), "grasp_rotation": (0.02, 0.087),
    },
}


def preset(level: str) -> HumanTeacherParams:
    """The parameters of preset ``level`` (``low``, ``typical`` or ``high``)."""
    if not isinstance(level, str) or level not in LEVELS:
        raise ValidationError(f"teacher level must be one of {list(LEVELS)}, got {level!r}")
    return HumanTeacherParams(level=level, **_PRESETS[level])


def params_from_mapping(data: Mapping[str, Any], what: str = "teacher config"
                        ) -> HumanTeacherParams:
    """Parameters from a mapping (a parsed TOML file): an optional ``level`` key names the
    preset the other keys override (default ``typical``); unknown keys, wrong types and
    values out of range are one-line :class:`ValidationError`s naming the key."""
    if not isinstance(data, Mapping):
        raise ValidationError(f"{what} must be a table of parameters, got {_short(data)}")
    known = {f.name for f in fields(HumanTeacherParams)}
    for key in data:
        if not isinstance(key, str) or key not in known:
            raise ValidationError(
                f"{what}: unknown key {_short(key)}; the keys are level and "
                f"{', '.join(sorted(PARAMETERS))}")
    level = data.get("level", "typical")
    if not isinstance(level, str) or level not in LEVELS:
        raise ValidationError(f"{what}: level must be one of {list(LEVELS)}, got {_short(level)}")
    base = preset(level)
    changes: dict[str, Any] = {}
    for key, value in data.items():
        if key == "level":
            continue
        info = PARAMETERS[key]
        _check_value(key, value, info, what)
        if info.kind == "range":
            changes[key] = (float(value[0]), float(value[1]))
        elif info.kind == "count":
            changes[key] = int(value)
        else:
            changes[key] = float(value)
    out = dataclasses.replace(base, **changes)
    if out != base:
        out = dataclasses.replace(out, level="custom")
    return out


def load_teacher_config(path: str | os.PathLike[str]) -> HumanTeacherParams:
    """:class:`HumanTeacherParams` from a TOML file (``--teacher-config``; docs/teacher.md).

    The file is flat: ``level = "high"`` (optional, the preset to start from) and any
    parameters, e.g. ``target_error_rate = 0.5`` or ``pause = [0.2, 1.5]``.
    """
    import tomllib

    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise FileFormatError(f"teacher config {str(p)!r} cannot be read ({exc.strerror or exc}); "
                              "pass an existing TOML file") from exc
    if not p.is_file():
        raise FileFormatError(f"teacher config {str(p)!r} is not a file; pass a TOML file")
    if size > MAX_CONFIG_BYTES:
        raise FileFormatError(f"teacher config {str(p)!r} is {size} bytes, more than "
                              f"{MAX_CONFIG_BYTES}; a teacher config is a few lines")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise FileFormatError(f"teacher config {str(p)!r} cannot be read ({exc.strerror or exc})"
                              ) from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileFormatError(f"teacher config {str(p)!r} is not UTF-8 text (byte {exc.start}); "
                              "save it as UTF-8 TOML") from exc
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError, ValueError) as exc:
        msg = " ".join(str(exc).split())[:120]
        raise FileFormatError(f"teacher config {str(p)!r} is not valid TOML ({msg})") from exc
    return params_from_mapping(data, f"teacher config {str(p)!r}")


def resolve_teacher_params(level: str | None = None,
                           config: str | os.PathLike[str] | None = None) -> HumanTeacherParams:
    """The parameters of ``--level`` or ``--teacher-config`` (not both; neither: typical)."""
    if level is not None and config is not None:
        raise ValidationError("pass --level or --teacher-config, not both (the file may set "
                              "level = \"...\" itself)")
    if config is not None:
        return load_teacher_config(config)
    return preset("typical" if level is None else level)


# ------------------------------------------------------------------- what was meant / given
@dataclass(frozen=True)
class HumanIntent:
    """What the person meant and what each mechanism did in one demonstration.

    ``activations``: every cuff activation in time order, ``{"arm", "role": "primitive" |
    "correction", "primitive": index into :data:`INTENDED_LABELS`' MPs (0 mp0, 1 mp1, 2 mp2),
    "on", "off", "motion_start", "motion_end"}`` (s). ``events``: every deviation drawn,
    ``{"kind", "arm", "time", ...size}``, kinds ``submovement``, ``overshoot``,
    ``undershoot``, ``pause``, ``detour``, ``late_on``, ``correction``, ``double_press``,
    ``drift``. A study counts deviations of a segmentation from these.
    """

    intended_labels: tuple[str, ...]
    presses_meant: int
    presses_given: int
    activations: tuple[dict[str, Any], ...]
    events: tuple[dict[str, Any], ...]
    start_offsets: Mapping[str, tuple[float, float]]  #: arm -> (m, rad) from neutral
    grasp_offset: tuple[float, float]  #: (m, rad) from the spec's grasp
    seed: int
    #: how many times each mechanism's rate was drawn (its chances), for rate statistics
    opportunities: Mapping[str, int] = field(default_factory=dict)

    @property
    def corrections(self) -> int:
        return sum(1 for a in self.activations if a["role"] == "correction")

    def to_dict(self) -> dict[str, Any]:
        return {
            "intended_labels": list(self.intended_labels),
            "presses_meant": self.presses_meant,
            "presses_given": self.presses_given,
            "corrections": self.corrections,
            "activations": [dict(a) for a in self.activations],
            "events": [dict(e) for e in self.events],
            "start_offsets": {a: list(v) for a, v in self.start_offsets.items()},
            "grasp_offset": list(self.grasp_offset),
            "seed": self.seed,
            "opportunities": dict(self.opportunities),
        }


@dataclass(frozen=True)
class HumanScript:
    """One drawn human demonstration: the teaching script and everything drawn for it."""

    script: TeachingScript
    intent: HumanIntent
    start_poses: Mapping[str, Pose]  #: arm -> grip-site pose where the arms start
    grasp_offset: Pose  #: held grasp = grasp_offset @ spec.grip_from_tool (grip-site frame)
    spec: ToolSpec  #: the spec as held (the grasp offset applied)
    params: HumanTeacherParams
    seed: int


# ------------------------------------------------------------------------- the generator
def _profile(u: FloatArray, peak: float, sharp: float) -> tuple[FloatArray, FloatArray]:
    """A skewed bell: the beta(a, b) CDF and its density on u in [0, 1]; the speed peaks at
    ``peak`` (the mode (a - 1)/(a + b - 2)) with a + b = ``sharp``."""
    a = 1.0 + (sharp - 2.0) * peak
    b = 1.0 + (sharp - 2.0) * (1.0 - peak)
    u = np.clip(u, 0.0, 1.0)
    s = betainc(a, b, u)
    log_beta = math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b)
    with np.errstate(divide="ignore", invalid="ignore"):
        ds = np.exp((a - 1) * np.log(np.maximum(u, 1e-300)) + (b - 1)
                    * np.log(np.maximum(1 - u, 1e-300)) - log_beta)
    ds = np.where((u <= 0) | (u >= 1), 0.0, ds)
    return np.asarray(s), np.asarray(ds)


def _perpendicular(rng: np.random.Generator, d: FloatArray) -> FloatArray:
    """A random unit vector perpendicular to ``d``, never pointing down (a person lifts the
    hand around things, not into the table)."""
    d = d / max(float(np.linalg.norm(d)), 1e-12)
    for _ in range(8):
        v = rng.standard_normal(3)
        v -= v.dot(d) * d
        n = float(np.linalg.norm(v))
        if n > 1e-6:
            v /= n
            return v if v[2] >= 0 else -v
    return np.array([0.0, 0.0, 1.0])


class _HumanTrack(_Track):
    """One arm's samples (the scripted teacher's track) with human time laws and paths."""

    def follow(self, goal: Pose, s: FloatArray, ds: FloatArray, bulge: FloatArray) -> None:
        """Follow ``s`` (progress per sample, 0 -> 1) and ``ds`` (its time derivative, 1/s)
        along the path start -> goal bulged by ``bulge * sin(pi s)``."""
        p0, q0 = self.pos[-1].copy(), Rotation.from_quat(self.quat[-1].copy())
        dp = goal.position - p0
        rotvec = (goal.rotation * q0.inv()).as_rotvec()
        for k in range(len(s)):
            sk = float(s[k])
            self.pos.append(p0 + sk * dp + math.sin(math.pi * sk) * bulge)
            self.quat.append((Rotation.from_rotvec(sk * rotvec) * q0).as_quat())
            self.vel.append(float(ds[k]) * (dp + math.pi * math.cos(math.pi * sk) * bulge))
            self.omega.append(float(ds[k]) * rotvec)
            self.grip.append(self.grip[-1])
        self.pos[-1] = goal.position.copy()
        self.quat[-1] = goal.quaternion.copy()


def _offset_pose(rng: np.random.Generator, pose: Pose, dist: tuple[float, float],
                 angle: tuple[float, float]) -> tuple[Pose, float, float]:
    """``pose`` moved by a random direction at a distance in ``dist`` and turned about a
    random axis by an angle in ``angle``; with the distance and angle drawn."""
    d = float(rng.uniform(*dist))
    a = float(rng.uniform(*angle))
    u = rng.standard_normal(3)
    u /= max(float(np.linalg.norm(u)), 1e-12)
    w = rng.standard_normal(3)
    w /= max(float(np.linalg.norm(w)), 1e-12)
    rot = Rotation.from_rotvec(a * w) * pose.rotation
    return Pose(pose.position + d * u, rot.as_quat()), d, a


class _Person:
    """The seeded draws of one demonstration (one generator, drawn in script order)."""

    def __init__(self, rng: np.random.Generator, params: HumanTeacherParams) -> None:
        self.rng = rng
        self.p = params
        self.chances: dict[str, int] = {}

    def u(self, bounds: tuple[float, float]) -> float:
        return float(self.rng.uniform(*bounds))

    def n(self, bounds: tuple[float, float]) -> int:
        return max(1, round(self.u(bounds) * RATE))

    def chance(self, rate: float, kind: str = "") -> bool:
        if kind:
            self.chances[kind] = self.chances.get(kind, 0) + 1
        return bool(self.rng.random() < rate)

    def duration(self, a: Pose, b: Pose, slow: bool) -> float:
        dist, angle = a.distance_to(b)
        v = self.u(self.p.slow_speed if slow else self.p.speed)
        w = self.u(self.p.turn_rate)
        spread = self.p.duration_spread
        factor = self.u((1.0 - spread, 1.0 + spread))
        return max(MIN_PIECE, dist / v, angle / w) * factor

    def time_law(self, n: int) -> tuple[FloatArray, FloatArray, dict[str, Any] | None]:
        """Progress s and ds/dt on n samples: one skewed bell, or two overlapping
        submovements (the second covers 10-30 % of the way)."""
        u = np.arange(1, n + 1) / n
        T = n / RATE
        peak = self.u(self.p.peak_time)
        sharp = self.u(self.p.sharpness)
        if n >= MIN_PAUSED_PIECE and self.chance(self.p.submovement_rate, "submovement"):
            share = self.u(SUBMOVEMENT_SHARE)
            w1 = self.u(SUBMOVEMENT_FIRST)
            start2 = w1 - self.u(SUBMOVEMENT_OVERLAP)
            s1, d1 = _profile(u / w1, peak, sharp)
            u2 = (u - start2) / (1.0 - start2)
            s2, d2 = _profile(u2, 0.5, 6.0)
            s = (1 - share) * s1 + share * s2
            ds = ((1 - share) * d1 / w1 + share * d2 / (1.0 - start2)) / T
            return s, ds, {"share": share, "second_start": start2}
        s, ds = _profile(u, peak, sharp)
        return s, ds / T, None


def human_script(
    tool: ToolLike,
    action_point: Pose,
    neutral: Mapping[str, Pose],
    *,
    tool_arm: str = "right",
    seed: int = 0,
    params: HumanTeacherParams | None = None,
) -> HumanScript:
    """Draw one human demonstration of ``tool`` at ``action_point`` (no simulation).

    ``neutral``: each arm's grip-site pose at rest (``Scene.neutral_pose`` or
    :func:`~tooluse.sim.scene.neutral_grip_pose`). Deterministic for a given ``seed`` and
    ``params`` (default: the ``typical`` preset).
    """
    check_arm("tool_arm", tool_arm)
    params = preset("typical") if params is None else params
    if not isinstance(params, HumanTeacherParams):
        raise ValidationError(f"params must be HumanTeacherParams, got {type(params).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValidationError(f"seed must be an integer >= 0, got {_short(seed)}")
    if not isinstance(action_point, Pose):
        raise ValidationError(f"action_point must be a tooluse.frames.Pose, got "
                              f"{_short(action_point)}")
    for arm in ARMS:
        if arm not in neutral:
            raise ValidationError(f"neutral is missing the {arm!r} arm's pose")
    spec0 = resolve_tool(tool, tool_arm)
    rng = np.random.default_rng(int(seed))
    person = _Person(rng, params)
    button_arm = other_arm(tool_arm)
    events: list[dict[str, Any]] = []

    # the demonstration's own start poses and grasp
    starts: dict[str, Pose] = {}
    start_offsets: dict[str, tuple[float, float]] = {}
    for arm in ARMS:
        starts[arm], d, a = _offset_pose(rng, neutral[arm], params.start_offset,
                                         params.start_rotation)
        start_offsets[arm] = (d, a)
    g_d = person.u(params.grasp_offset)
    g_a = person.u(params.grasp_rotation) * (1.0 if rng.random() < 0.5 else -1.0)
    g_dir = rng.standard_normal(3)
    g_dir /= max(float(np.linalg.norm(g_dir)), 1e-12)
    grasp = Pose(g_d * g_dir, Rotation.from_rotvec([0.0, 0.0, g_a]).as_quat())
    spec = dataclasses.replace(spec0, grip_from_tool=grasp @ spec0.grip_from_tool)
    keys = use_poses(spec, action_point, tool_arm)
    rests = {arm: _offset_pose(rng, neutral[arm], params.rest_offset, params.rest_rotation)[0]
             for arm in ARMS}

    rest_open = 1.0 if spec.press_mode == "close" else 0.0
    tracks = {tool_arm: _HumanTrack(starts[tool_arm], 0.0),
              button_arm: _HumanTrack(starts[button_arm], rest_open)}
    spans: list[tuple[str, int, int]] = []  # activations (arm, on, off)
    motion_spans: list[tuple[str, int, int]] = []  # the active arm's own motion (tremor)
    activations: list[dict[str, Any]] = []
    script_steps = _ScriptSteps(tracks, tool_arm)
    steps, now, idle, step = script_steps.steps, script_steps.now, script_steps.idle, \
        script_steps.step
    up = action_point.rotation.apply([0.0, 0.0, 1.0])

    def piece(arm: str, goal: Pose, slow: bool, label: str, segment: int,
              allow_detour: bool = True) -> None:
        """One motion piece to ``goal``: a human time law, maybe a pause, a detour and an
        over-/undershoot with its corrective submovement (its own plan step)."""
        tr = tracks[arm]
        n0 = len(tr)
        start = tr.pose
        err_goal = goal
        miss = None
        dist = float(np.linalg.norm(goal.position - start.position))
        if dist > 0.03 and person.chance(params.target_error_rate, "target_error"):
            size = person.u(params.target_error)
            along = (goal.position - start.position) / dist
            kind = "undershoot" if slow else "overshoot"
            if slow:
                size = min(size, 0.6 * dist)  # stop short, never past the goal
            sign = -1.0 if slow else 1.0
            err_goal = Pose(goal.position + sign * size * along, goal.quaternion)
            miss = {"kind": kind, "size": size}
        n = max(1, round(person.duration(start, err_goal, slow) * RATE))
        bulge = np.zeros(3)
        if (allow_detour and not slow and dist > 0.06
                and person.chance(params.detour_rate, "detour")):
            bulge = person.u(params.detour) * _perpendicular(
                rng, err_goal.position - start.position)
            events.append({"kind": "detour", "arm": arm, "time": now() / RATE,
                           "size": float(np.linalg.norm(bulge))})
        s, ds, sub = person.time_law(n)
        if sub is not None:
            events.append({"kind": "submovement", "arm": arm, "time": now() / RATE, **sub})
        pause_at = None
        if n >= MIN_PAUSED_PIECE and person.chance(params.pause_rate, "pause"):
            pause_at = round(person.u(PAUSE_AT) * n)
            pause_n = person.n(params.pause)
            events.append({"kind": "pause", "arm": arm, "time": (now() + pause_at) / RATE,
                           "duration": pause_n / RATE})
        if pause_at is None:
            tr.follow(err_goal, s, ds, bulge)
        else:
            # the time law stops where the hand pauses and resumes from rest
            s_p = float(s[pause_at - 1])
            first_s, first_ds = _profile(np.arange(1, pause_at + 1) / pause_at, 0.5, 6.0)
            first_ds = first_ds / (pause_at / RATE)
            rest_n = n - pause_at
            second_s, second_ds = _profile(np.arange(1, rest_n + 1) / rest_n, 0.45, 6.5)
            second_ds = second_ds / (rest_n / RATE)
            s_all = np.concatenate([s_p * first_s, np.full(pause_n, s_p),
                                    s_p + (1 - s_p) * second_s])
            ds_all = np.concatenate([s_p * first_ds, np.zeros(pause_n),
                                     (1 - s_p) * second_ds])
            tr.follow(err_goal, s_all, ds_all, bulge)
        tracks[other_arm(arm)].hold(len(tr) - n0)
        step(arm, "motion", label, n0 - 1, len(tr) - 1, segment)
        if miss is not None:
            events.append({**miss, "arm": arm, "time": now() / RATE})
            n1 = len(tr)
            m = max(round(0.3 * RATE), round(person.u(CORRECTIVE_DURATION) * RATE))
            cs, cds = _profile(np.arange(1, m + 1) / m, 0.45, 7.0)
            tr.follow(goal, cs, cds / (m / RATE), np.zeros(3))
            tracks[other_arm(arm)].hold(len(tr) - n1)
            step(arm, "motion", label + "c", n1 - 1, len(tr) - 1, segment)

    def activation(arm: str, primitive: int, body: Any, final: Pose, mp_label: str,
                   segment: int, keep_up: bool) -> None:
        """One activation (cuff on, the motions of ``body``, cuff off) and maybe the
        person's correction of its end pose ``final`` after it."""
        corrected = person.chance(params.correction_rate, "correction")
        off_by = None
        if corrected:
            size = person.u(params.correction)
            v = rng.standard_normal(3)
            v /= max(float(np.linalg.norm(v)), 1e-12)
            if keep_up and v.dot(up) < 0:
                v -= 2 * v.dot(up) * up  # the tool's pose is off upwards or sideways
            off_by = size * v
        late = person.chance(params.late_on_rate, "late_on")
        on = now()
        if not late:
            idle(person.n(params.cuff_lead))
        m0 = now()
        body(None if off_by is None else Pose(final.position + off_by, final.quaternion))
        m1 = now()
        if late:
            delay = min(person.n(params.late_on), max(1, (m1 - m0) // 2))
            on = m0 + delay
            events.append({"kind": "late_on", "arm": arm, "time": on / RATE,
                           "delay": delay / RATE})
        idle(person.n(params.cuff_lag))
        off = now()
        spans.append((arm, on, off))
        motion_spans.append((arm, on, off))
        activations.append({"arm": arm, "role": "primitive", "primitive": primitive,
                            "on": on / RATE, "off": off / RATE, "motion_start": m0 / RATE,
                            "motion_end": m1 / RATE})
        if off_by is None:
            return
        idle(person.n(CORRECTION_GAP))
        total = person.u(params.correction_duration)
        on2 = now()
        lead = max(1, round(0.15 * total * RATE))
        idle(lead)
        m2 = now()
        n = max(round(0.3 * RATE), round(0.6 * total * RATE))
        cs, cds = _profile(np.arange(1, n + 1) / n, 0.45, 7.0)
        tr = tracks[arm]
        n1 = len(tr)
        tr.follow(final, cs, cds / (n / RATE), np.zeros(3))
        tracks[other_arm(arm)].hold(len(tr) - n1)
        step(arm, "motion", f"{mp_label}.fix", n1 - 1, len(tr) - 1, segment)
        m3 = now()
        idle(max(1, round(total * RATE) - (m3 - on2)))
        off2 = now()
        spans.append((arm, on2, off2))
        motion_spans.append((arm, on2, off2))
        activations.append({"arm": arm, "role": "correction", "primitive": primitive,
                            "on": on2 / RATE, "off": off2 / RATE, "motion_start": m2 / RATE,
                            "motion_end": m3 / RATE})
        events.append({"kind": "correction", "arm": arm, "time": on2 / RATE,
                       "size": float(np.linalg.norm(off_by)), "primitive": primitive})

    def pieces(arm: str, label: str, segment: int, goals: list[tuple[Pose, bool]],
               last: Pose | None) -> None:
        for k, (goal, slow) in enumerate(goals):
            target = last if (last is not None and k == len(goals) - 1) else goal
            piece(arm, target, slow, f"{label}/{k + 1}", segment)
            if k < len(goals) - 1:
                idle(person.n(params.dwell))

    idle(person.n(params.idle))
    # MP1: the tool arm brings the tool over P
    activation(tool_arm, 0, lambda last: pieces(
        tool_arm, "mp0", 0, [(keys["tool_above"], False), (keys["tool_use"], True)], last),
        keys["tool_use"], "mp0", 0, keep_up=True)
    idle(person.n(params.idle))

    # MP2: the button arm presses the button (once or, by mistake, twice)
    double = person.chance(params.double_press_rate, "double_press")
    presses = 2 if double else 1

    def press_body(last: Pose | None) -> None:
        pieces(button_arm, "mp1.before", 1, [(keys["retreat"], False),
                                             (keys["approach"], False), (keys["press"], True)],
               None)
        idle(person.n(params.dwell))
        i0 = now()
        tracks[button_arm].set_gripper(1.0 - rest_open)
        idle(person.n(params.press_hold))
        if double:
            tracks[button_arm].set_gripper(rest_open)
            gap = person.n(params.double_press_gap)
            idle(gap)
            events.append({"kind": "double_press", "arm": button_arm, "time": now() / RATE,
                           "gap": gap / RATE})
            tracks[button_arm].set_gripper(1.0 - rest_open)
            idle(person.n(params.press_hold))
        tracks[button_arm].set_gripper(rest_open)
        step(button_arm, "hold", "mp1.during", i0, now(), 2)
        idle(person.n(params.dwell))
        pieces(button_arm, "mp1.after", 3, [(keys["approach"], True), (keys["retreat"], False),
                                            (rests[button_arm], False)], last)

    activation(button_arm, 1, press_body, rests[button_arm], "mp1", 3, keep_up=False)
    idle(person.n(params.idle))

    # MP3: the tool arm returns to its rest
    activation(tool_arm, 2, lambda last: pieces(
        tool_arm, "mp2", 4, [(keys["tool_above"], False), (rests[tool_arm], False)], last),
        rests[tool_arm], "mp2", 4, keep_up=False)
    idle(person.n(params.idle))

    m = len(tracks[tool_arm])
    times = np.arange(m) / RATE
    arms: dict[str, ArmPlan] = {}
    for arm in ARMS:
        tr = tracks[arm]
        pos = np.asarray(tr.pos)
        vel = np.asarray(tr.vel)
        # drift of the arm at rest: over each stretch between its activations the arm
        # creeps by a few mm; the hand takes it back during its next motion
        own = sorted((a, b) for sa, a, b in spans if sa == arm)
        edges = [0] + [x for a, b in own for x in (a, b)] + [m - 1]
        for j in range(0, len(edges) - 1, 2):
            a, b = edges[j], edges[j + 1]
            if b - a < 20:
                continue
            size = person.u(params.drift)
            if size <= 0:
                continue
            dvec = rng.standard_normal(3)
            dvec /= max(float(np.linalg.norm(dvec)), 1e-12)
            if arm == tool_arm and dvec.dot(up) < 0:
                dvec -= 2 * dvec.dot(up) * up  # the tool never sinks towards the workpiece
            ramp = np.zeros(m)
            x = np.linspace(0.0, 1.0, b - a + 1)
            ramp[a:b + 1] = x * x * (3 - 2 * x)
            nxt = next(((c0, c1) for c0, c1 in own if c0 >= b), None)
            if nxt is not None:
                c0, c1 = nxt
                y = np.linspace(0.0, 1.0, c1 - c0 + 1)
                ramp[c0:c1 + 1] = 1.0 - y * y * (3 - 2 * y)
                ramp[b:c0] = 1.0
            else:
                ramp[b:] = 1.0
            shift = ramp[:, None] * (size * dvec)[None, :]
            pos += shift
            vel += np.gradient(shift, 1.0 / RATE, axis=0)
            events.append({"kind": "drift", "arm": arm, "time": a / RATE, "size": size})
        for span_arm, a, b in motion_spans:
            if span_arm != arm or params.tremor_rms <= 0:
                continue
            window = np.sin(np.linspace(0.0, np.pi, b - a + 1)) ** 2
            shake = _tremor(rng, b - a + 1, params.tremor_rms,
                            params.tremor_band) * window[:, None]
            pos[a:b + 1] += shake
            vel[a:b + 1] += np.gradient(shake, 1.0 / RATE, axis=0)
        arms[arm] = ArmPlan(
            positions=pos,
            quaternions=np.asarray(tr.quat),
            linear_velocities=vel,
            angular_velocities=np.asarray(tr.omega),
            gripper_command=np.asarray(tr.grip),
        )
    act = {arm: np.zeros(m, dtype=bool) for arm in ARMS}
    for arm, a, b in spans:
        act[arm][a:b + 1] = True
    plan = Plan(
        times=times,
        arms=arms,
        steps=tuple(sorted(steps, key=lambda st: st.t_start)),
        action_point=action_point,
        tool=spec.name,
        tool_arm=tool_arm,
        method="teacher",
        metadata={"source": SOURCE, "teacher": "human", "level": params.level,
                  "seed": int(seed)},
    )
    activations.sort(key=lambda a: a["on"])
    intent = HumanIntent(
        intended_labels=INTENDED_LABELS, presses_meant=1, presses_given=presses,
        activations=tuple(activations), events=tuple(sorted(events, key=lambda e: e["time"])),
        start_offsets=start_offsets, grasp_offset=(g_d, abs(g_a)), seed=int(seed),
        opportunities=dict(person.chances),
    )
    script = TeachingScript(plan=plan, activation=act, key_poses=keys)
    return HumanScript(script=script, intent=intent, start_poses=starts, grasp_offset=grasp,
                       spec=spec, params=params, seed=int(seed))


# ------------------------------------------------------------------- demonstrations
def _neutral_poses() -> dict[str, Pose]:
    from tooluse.sim.scene import neutral_grip_pose

    return {arm: neutral_grip_pose(arm) for arm in ARMS}


def _metadata(hs: HumanScript, *, draw_seed: int, seed: int, redraws: int,
              reasons: list[str], simulated: bool) -> dict[str, Any]:
    return {
        "teacher": "human",
        "human_teacher": {
            "level": hs.params.level,
            "label": hs.params.label(),
            "params": hs.params.to_dict(),
            "seed": int(seed),
            "draw_seed": int(draw_seed),
            "redraws": int(redraws),
            "redraw_reasons": list(reasons),
            "simulated": simulated,
            "intent": hs.intent.to_dict(),
            "grasp_offset": {"position": hs.grasp_offset.position.tolist(),
                             "quaternion": hs.grasp_offset.quaternion.tolist()},
        },
        "teacher_seed": int(draw_seed),
        "teacher_steps": [s.to_dict() for s in hs.script.plan.steps],
    }


def script_demonstration(hs: HumanScript) -> Demonstration:
    """The :class:`~tooluse.demo.Demonstration` of a drawn script without simulation: the
    script's grip-site poses, gripper commands (the measured opening follows them as a
    first-order lag of 0.05 s), S1/S2 and P; no joint states. ``metadata["human_teacher"]``
    holds the parameters and the :class:`HumanIntent`."""
    plan = hs.script.plan
    times = np.asarray(plan.times, dtype=np.float64)
    alpha = 1.0 - math.exp(-1.0 / (RATE * 0.05))
    arms = {}
    for arm in ARMS:
        ap = plan.arms[arm]
        cmd = np.asarray(ap.gripper_command, dtype=np.float64)
        opening = np.empty_like(cmd)
        opening[0] = cmd[0]
        for k in range(1, len(cmd)):
            opening[k] = opening[k - 1] + alpha * (cmd[k] - opening[k - 1])
        arms[arm] = ArmRecording(positions=np.asarray(ap.positions),
                                 quaternions=np.asarray(ap.quaternions), gripper=opening,
                                 gripper_command=cmd, activation=hs.script.activation[arm])
    ap_pose = plan.action_point
    assert ap_pose is not None
    return Demonstration(
        times=times, arms=arms, action_point_positions=ap_pose.position.copy(),
        action_point_quaternions=ap_pose.quaternion.copy(), tool=plan.tool,
        tool_arm=plan.tool_arm, source=SOURCE + ".script",
        metadata=_metadata(hs, draw_seed=hs.seed, seed=hs.seed, redraws=0, reasons=[],
                           simulated=False),
    )


def human_script_demonstration(
    tool: ToolLike, action_point: Pose, *, tool_arm: str = "right", seed: int = 0,
    params: HumanTeacherParams | None = None,
) -> Demonstration:
    """:func:`human_script` at neutral poses, then :func:`script_demonstration`: one human
    demonstration in milliseconds (no simulation, no redraw)."""
    return script_demonstration(human_script(tool, action_point, _neutral_poses(),
                                             tool_arm=tool_arm, seed=seed, params=params))


@dataclass(frozen=True)
class HumanTeachingResult:
    """Everything one simulated human teaching run produced (the accepted draw)."""

    demonstration: Demonstration
    episode: Any  #: tooluse.sim.episode.Episode
    outcome: Any  #: tooluse.sim.monitor.Outcome
    human: HumanScript
    redraws: int
    redraw_reasons: tuple[str, ...] = field(default=())


def draw_seed(seed: int, k: int) -> int:
    """The seed of draw ``k`` (0 = the first) of a demonstration with ``seed``: ``seed + k``."""
    return int(seed) + int(k)


def start_joints(start_poses: Mapping[str, Pose]) -> dict[str, FloatArray] | None:
    """Joint angles (IK from neutral) putting each arm's grip site at its start pose, or
    None when one does not converge."""
    from tooluse.sim.ik import ArmIK

    out = {}
    for arm in ARMS:
        res = ArmIK(arm).solve_robust(start_poses[arm])
        if not res.converged:
            return None
        out[arm] = np.asarray(res.q, dtype=np.float64)
    return out


def human_teach_run(
    tool: ToolLike,
    action_point: Pose,
    *,
    tool_arm: str = "right",
    seed: int = 0,
    params: HumanTeacherParams | None = None,
    execution: str = "aware",
    keep_failed: bool = False,
) -> HumanTeachingResult:
    """A human demonstration of ``tool`` at ``action_point`` on the simulated Baxter.

    Draw ``k`` (``seed + k``, :func:`draw_seed`) is executed from its start poses with its
    grasp (:func:`~tooluse.sim.teacher.run_teaching_script`); it is kept when the monitor
    judges the teacher's run a success and the careful person's clearances
    (:data:`~tooluse.sim.teacher.HUMAN_CLEARANCE`) hold, else the next draw is tried, up to
    ``params.max_redraws`` redraws; then :class:`~tooluse.errors.DemonstrationError`. The
    number of redraws and why are in ``metadata["human_teacher"]``. With ``keep_failed``
    the last draw that ran is returned instead of raising (its monitor verdict or broken
    clearances say why it failed; no draw ran at all: still DemonstrationError). The
    demonstration records the spec it was made with (``metadata["tool_spec"]``).
    """
    from tooluse.sim.scene import build_scene
    from tooluse.sim.teacher import clearance_violations, run_teaching_script

    params = preset("typical") if params is None else params
    spec0 = resolve_tool(tool, tool_arm)
    neutral = _neutral_poses()
    reasons: list[str] = []
    last: tuple[Any, ...] | None = None
    for k in range(params.max_redraws + 1):
        s = draw_seed(seed, k)
        hs = human_script(spec0, action_point, neutral, tool_arm=tool_arm, seed=s,
                          params=params)
        q0 = start_joints(hs.start_poses)
        if q0 is None:
            reasons.append(f"seed {s}: a start pose is out of reach")
            continue
        scene = build_scene(spec0, tool_arm, action_point, initial_q=q0,
                            grasp_offset=hs.grasp_offset)
        try:
            episode, outcome, clearances, used = run_teaching_script(
                scene, hs.spec, hs.script, seed=s, execution=execution)
        except ToolUseError as exc:  # a key pose out of reach from this start, say
            reasons.append(f"seed {s}: {' '.join(str(exc).split())[:200]}")
            continue
        broken = clearance_violations(clearances)
        failed = None
        if not outcome.success:
            failed = f"seed {s}: the monitor: {outcome.failure_reason}"
        elif broken and used == "aware":
            failed = f"seed {s}: clearance: {broken[0]}"
        if failed is None:
            return _human_result(hs, s, seed, k, reasons, episode, outcome, clearances, used,
                                 broken, spec0)
        reasons.append(failed)
        last = (hs, s, k, episode, outcome, clearances, used, broken)
    if keep_failed and last is not None:  # the last draw that ran, failed as it is
        hs, s, k, episode, outcome, clearances, used, broken = last
        return _human_result(hs, s, seed, k, reasons, episode, outcome, clearances, used,
                             broken, spec0)
    raise DemonstrationError(
        f"the human teacher ({params.label()}) gave no correct demonstration of {spec0.name} "
        f"at P = {np.round(action_point.position, 3).tolist()} in {params.max_redraws + 1} "
        f"draws (seeds {seed}..{draw_seed(seed, params.max_redraws)}): "
        + "; ".join(reasons[-3:]) + ". Teach it at another action point or with a lower level"
    )


def _human_result(hs: HumanScript, draw: int, seed: int, k: int, reasons: list[str],
                  episode: Any, outcome: Any, clearances: Any, used: str, broken: list[str],
                  spec: ToolSpec) -> HumanTeachingResult:
    """The result of draw ``k`` (seed ``draw``) with its metadata."""
    from tooluse.sim.teacher import HUMAN_CLEARANCE, episode_to_demonstration
    from tooluse.sim.toolspec import tool_spec_record

    meta = _metadata(hs, draw_seed=draw, seed=seed, redraws=k, reasons=reasons, simulated=True)
    meta.update({
        "monitor": outcome.to_dict(),
        "teacher_execution": used,
        "release_clearance": spec.radius_about_button(),
        "clearances": clearances,
        "human_clearance": {"kept": not broken, "violations": broken,
                            "required": dict(HUMAN_CLEARANCE)},
        "tool_spec": tool_spec_record(spec),
    })
    demo = episode_to_demonstration(episode, hs.script, meta, source=SOURCE)
    return HumanTeachingResult(demo, episode, outcome, hs, k, tuple(reasons))


def human_teach(
    tool: ToolLike,
    action_point: Pose,
    *,
    tool_arm: str = "right",
    seed: int = 0,
    params: HumanTeacherParams | None = None,
    execution: str = "aware",
    keep_failed: bool = False,
) -> Demonstration:
    """The demonstration of :func:`human_teach_run`."""
    return human_teach_run(tool, action_point, tool_arm=tool_arm, seed=seed, params=params,
                           execution=execution, keep_failed=keep_failed).demonstration


def intent_of(demo: Demonstration) -> HumanIntent | None:
    """The :class:`HumanIntent` stored in a human demonstration's metadata (None: not one)."""
    meta = (demo.metadata or {}).get("human_teacher") if isinstance(demo.metadata, dict) else None
    if not isinstance(meta, dict) or "intent" not in meta:
        return None
    d = meta["intent"]
    return HumanIntent(
        intended_labels=tuple(d["intended_labels"]), presses_meant=int(d["presses_meant"]),
        presses_given=int(d["presses_given"]), activations=tuple(d["activations"]),
        events=tuple(d["events"]),
        start_offsets={a: (float(v[0]), float(v[1])) for a, v in d["start_offsets"].items()},
        grasp_offset=(float(d["grasp_offset"][0]), float(d["grasp_offset"][1])),
        seed=int(d["seed"]), opportunities=dict(d.get("opportunities", {})),
    )


__all__ = [
    "INTENDED_LABELS",
    "LEVELS",
    "PARAMETERS",
    "HumanIntent",
    "HumanScript",
    "HumanTeacherParams",
    "HumanTeachingResult",
    "ParamInfo",
    "draw_seed",
    "human_script",
    "human_script_demonstration",
    "human_teach",
    "human_teach_run",
    "intent_of",
    "load_teacher_config",
    "params_from_mapping",
    "preset",
    "resolve_teacher_params",
    "script_demonstration",
    "start_joints",
]
