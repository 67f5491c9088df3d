"""A simulated tool as data: :class:`ToolSpec` and its spec file (TOML or JSON).

A tool spec file describes everything the simulator, the scripted teacher and the success
monitor need to know about one hand tool (docs/tools.md has the worked example; the JSON
schema is ``tool-spec.schema.json`` beside the built-in specs):

* ``kind = "tool-spec"``, ``schema_version = 1``, ``name`` (a lower-case slug);
* ``[[parts]]``: the tool body as primitives (``box``, ``cylinder``, ``capsule``,
  ``sphere``) with their masses, and optionally visual-only meshes (``mesh``, with a
  ``[license]``); or an ``[inertial]`` table for the body's mass and inertia;
* ``[tip]``: the tip site (its z axis out of the working tip);
* ``[grasp]``: the holding arm's grip site in the tool frame (``grip_from_tool`` is its
  inverse);
* ``[button]``: the spring-loaded cap (rest position, normal, tangent, half sizes, mass,
  spring and damping, travel and the press/release thresholds);
* ``[press]``: the button arm's grip site at the press, and its approach (backed off
  ``approach_distance`` along the grip site's -z, or an explicit ``[approach]`` pose);
* ``press_mode``: ``close`` (close an open gripper) or ``open`` (open a closed one);
* ``[use]``: the tool's orientation in the action point's frame P in use, and the tip's
  ``hover_height`` above P (the tip's axis must point along P's -z);
* ``[monitor]``: optional overrides of the success monitor's tolerances
  (:class:`tooluse.sim.monitor.Tolerances`).

Poses are for the default roles (the right arm holds the tool); :meth:`ToolSpec.for_arm`
mirrors them for a left tool arm. A frame (``[tip]``, ``[grasp]``, ``[press]``,
``[approach]``) has ``position`` and its orientation as either ``quat`` (xyzw) or two or
three of ``x_axis``, ``y_axis``, ``z_axis`` (the frame's axes in the tool frame). This
module needs no MuJoCo; :mod:`tooluse.sim.tools` builds the MuJoCo body.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy.spatial.transform import Rotation

from tooluse import _textfile
from tooluse._schema import check_arm, check_tool
from tooluse._validate import seen
from tooluse.errors import FileFormatError, SchemaVersionError, ValidationError
from tooluse.frames import FloatArray, Pose

PressMode = Literal["close", "open"]
Shape = Literal["box", "cylinder", "capsule", "sphere", "mesh"]

#: The ``kind`` and ``schema_version`` of a tool spec file this tooluse reads.
TOOL_SPEC_KIND = "tool-spec"
TOOL_SPEC_SCHEMA_VERSION = 1
#: Distance (m) of the approach via point from the press pose, backed off along the button
#: arm's approach axis (the grip site's -z), on the button's pressing side (the default).
APPROACH_DISTANCE = 0.08
SHAPES: tuple[str, ...] = ("box", "cylinder", "capsule", "sphere", "mesh")
#: number of ``size`` values per shape
_SIZE_LEN = {"box": 3, "cylinder": 2, "capsule": 2, "sphere": 1}
_IDENTITY_WXYZ = (1.0, 0.0, 0.0, 0.0)

# -- the physical range of every number of a spec (docs/tools.md, "Limits") -------------------
#: Most parts a spec may have (checked before any part is read).
MAX_PARTS = 64
#: Longest part name (characters).
MAX_PART_NAME = 64
#: Range of a part's size (half sizes, radius, half length) and the button's half sizes (m).
SIZE_RANGE: tuple[float, float] = (1e-4, 1.0)
#: Largest distance (m) of any position (parts, frames, button, centre of mass) from the
#: tool origin.
MAX_POSITION = 1.0
#: Largest overall ``length`` (m).
MAX_LENGTH = 4.0
#: Largest mass (kg) of a part, the [inertial] body or the button; a button, an [inertial]
#: body and the whole tool weigh at least MIN_MASS.
MAX_MASS = 50.0
MIN_MASS = 1e-6
#: Range of the [inertial] principal moments (kg m^2).
INERTIA_RANGE: tuple[float, float] = (1e-12, 10.0)
#: Largest button spring stiffness (N/m) and damping (N s/m).
MAX_STIFFNESS = 1e6
MAX_DAMPING = 1e5
#: Largest button travel, press and release thresholds and |springref| (m).
MAX_TRAVEL = 0.1
#: Largest approach distance and hover height (m).
MAX_DISTANCE = 1.0
#: Range of a mesh's scale factors.
SCALE_RANGE: tuple[float, float] = (1e-6, 1e3)
#: Largest |value| of a [monitor] tolerance (m or rad).
MAX_TOLERANCE = math.pi
_BUTTON_RGBA = (0.9, 0.9, 0.1, 1.0)
_PART_RGBA = (0.35, 0.35, 0.38, 1.0)

_FRAME_KEYS = frozenset({"position", "quat", "x_axis", "y_axis", "z_axis"})
#: Every key a table of a spec may have (by table; ``parts`` for each ``[[parts]]`` table):
#: an unknown key near one of these is named as a likely typo.
KNOWN_KEYS: dict[str, frozenset[str]] = {
    "": frozenset({"kind", "schema_version", "name", "description", "length", "press_mode",
                   "shadows_builtin", "parts", "inertial", "license", "tip", "grasp",
                   "button", "press", "approach", "use", "monitor"}),
    "parts": frozenset({"name", "shape", "size", "position", "quat", "axis", "mass", "rgba",
                        "collision", "mesh", "scale"}),
    "inertial": frozenset({"mass", "position", "diaginertia", "quat"}),
    "tip": _FRAME_KEYS,
    "grasp": _FRAME_KEYS,
    "approach": _FRAME_KEYS,
    "press": _FRAME_KEYS | {"approach_distance"},
    "use": frozenset({"quat", "x_axis", "y_axis", "z_axis", "hover_height"}),
    "button": frozenset({"position", "normal", "tangent", "half_size", "mass", "stiffness",
                         "damping", "springref", "travel", "press_threshold",
                         "release_threshold", "rgba"}),
}


#: Unknown keys of a table looked at as typos of a missing one.
_MAX_TYPO_CANDIDATES = 20


def _table_kind(where: str) -> str:
    return "parts" if where.startswith("parts[") else where


def _unknown_keys(data: Mapping[str, Any], where: str, extra: set[str] = frozenset()) -> list[str]:  # type: ignore[assignment]
    known = KNOWN_KEYS.get(_table_kind(where))
    if known is None:
        return []
    out = []
    for k in data:  # the first few only: a table of a million keys is not searched
        if isinstance(k, str) and k not in known and k not in extra:
            out.append(k)
            if len(out) >= _MAX_TYPO_CANDIDATES:
                break
    return sorted(out)


def _did_you_mean(key: str, where: str) -> str | None:
    """The known key of table ``where`` that ``key`` is most likely a typo of."""
    import difflib

    known = KNOWN_KEYS.get(_table_kind(where))
    if not known or len(key) > 2 * max(len(k) for k in known):
        return None
    near = difflib.get_close_matches(key, sorted(known), n=1, cutoff=0.7)
    return near[0] if near else None


def _show_key(key: str) -> str:
    return repr(key[:40])


@dataclass(frozen=True)
class GeomPart:
    """One piece of a tool's body, in the tool frame.

    ``kind``: ``box`` (``size`` = half sizes), ``cylinder`` or ``capsule`` (radius, half
    length along the part's z), ``sphere`` (radius), or ``mesh`` (visual only: ``mesh`` is
    the file, ``scale`` its scale). ``collision=False`` makes a part visual only (no
    contacts, no mass).
    """

    name: str
    kind: Shape
    size: tuple[float, ...]
    position: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    mass: float
    rgba: tuple[float, float, float, float]
    collision: bool = True
    mesh: str | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class ButtonSpec:
    """A box-shaped button cap on a slide joint.

    ``rest_position`` is the cap centre at rest (tool frame), ``normal`` the cap's outward
    normal (the button is pushed in along ``-normal``), ``half_size`` the cap half sizes
    (along two tangent directions and along the normal).
    """

    rest_position: tuple[float, float, float]
    normal: tuple[float, float, float]
    tangent: tuple[float, float, float]
    half_size: tuple[float, float, float]
    mass: float
    stiffness: float  #: N/m
    damping: float  #: N s/m
    springref: float  #: m; spring rest position (0: the cap rests at its outer stop)
    rgba: tuple[float, float, float, float] = _BUTTON_RGBA


@dataclass(frozen=True)
class Inertial:
    """Explicit mass properties of the tool body (without its button)."""

    mass: float  #: kg
    position: tuple[float, float, float]  #: m, centre of mass in the tool frame
    diaginertia: tuple[float, float, float]  #: kg m^2, principal moments
    quat_wxyz: tuple[float, float, float, float] = _IDENTITY_WXYZ  #: principal axes


@dataclass(frozen=True)
class ToolSpec:
    """Geometry, mass and use of one tool (poses for the holding arm ``arm``)."""

    name: str
    mass: float  #: kg, total (body + button)
    length: float  #: m, overall length
    press_mode: PressMode  #: gripper action of the button arm that presses
    grip_from_tool: Pose  #: tool body frame in the holding arm's grip-site frame
    tool_from_tip: Pose  #: tip site in the tool frame (z = working direction)
    tool_from_press: Pose  #: button arm's grip site at the press, tool frame
    tool_from_approach: Pose  #: via point before the press, on the pressing side
    action_from_tool: Pose  #: the tool in use, in the action point's frame
    hover_height: float  #: m, tip height above P in use (along P's z)
    button_travel: float  #: m, travel limit of the slide joint
    press_threshold: float  #: m, travel at which a press registers
    release_threshold: float  #: m, travel below which the button counts as released
    parts: tuple[GeomPart, ...]
    button: ButtonSpec
    #: the holding arm these poses are for (``for_arm`` mirrors them)
    arm: str = "right"
    approach_distance: float = APPROACH_DISTANCE  #: m (informative when [approach] given)
    #: the monitor's tolerances for this tool, as overrides of Tolerances' defaults
    tolerances: tuple[tuple[str, float], ...] = ()
    inertial: Inertial | None = None
    description: str = ""
    #: where the spec came from (a file path, or "builtin:<name>")
    source: str = ""
    #: licence of the meshes (``spdx``, ``author``, ``source``, ...), empty without meshes
    license: tuple[tuple[str, str], ...] = ()
    #: the spec says ``shadows_builtin = true``: it may take a built-in tool's name and
    #: describe another tool (:func:`tooluse.sim.tools.check_not_builtin`)
    shadows_builtin: bool = False
    #: the parsed document the spec was read from (what models and plans embed)
    document: Mapping[str, Any] | None = field(default=None, repr=False, compare=False)
    #: the right-arm spec this one was mirrored from (None: this is it)
    _right: ToolSpec | None = field(default=None, repr=False, compare=False)

    @property
    def tool_from_grasp(self) -> Pose:
        return self.grip_from_tool.inverse()

    @property
    def press_direction(self) -> FloatArray:
        """Unit vector (tool frame) along which the button is pushed in."""
        return -np.asarray(self.button.normal, dtype=np.float64)

    @property
    def collision_parts(self) -> tuple[GeomPart, ...]:
        return tuple(p for p in self.parts if p.collision)

    def for_arm(self, tool_arm: str) -> ToolSpec:
        """This spec for the given holding arm.

        For ``tool_arm="left"`` the tool in use, the press pose and the approach are
        mirrored through P's x-z plane (the button then faces the right arm, which still
        approaches along +x of P); the grasp is unchanged (the gripper is symmetric).
        """
        check_arm("tool_arm", tool_arm)
        if tool_arm == self.arm:
            return self
        right = self._right if self._right is not None else self
        if tool_arm == "right":
            return right
        return replace(
            right,
            arm="left",
            tool_from_press=mirror_pose(right.tool_from_press, gripper=True),
            tool_from_approach=mirror_pose(right.tool_from_approach, gripper=True),
            action_from_tool=mirror_pose(right.action_from_tool),
            _right=right,
        )

    def monitor_tolerances(self) -> Any:
        """The monitor's :class:`~tooluse.sim.monitor.Tolerances` for this tool."""
        from tooluse.sim.monitor import Tolerances

        return Tolerances(**dict(self.tolerances))

    def radius_about_button(self) -> float:
        """Radius (m) of the smallest sphere about the button's rest position that holds
        every collision part's bounding box (the tool's extent seen from the press)."""
        button = np.asarray(self.button.rest_position, dtype=np.float64)
        far = 0.0
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        for part in self.collision_parts:
            half = _half_extent(part)
            w, x, y, z = part.quat_wxyz
            corners = Rotation.from_quat([x, y, z, w]).apply(signs * half) + np.asarray(
                part.position
            )
            far = max(far, float(np.max(np.linalg.norm(corners - button, axis=1))))
        return far


def _half_extent(part: GeomPart) -> FloatArray:
    """Half sizes of a part's bounding box in its own frame."""
    if part.kind == "box":
        return np.asarray(part.size[:3], dtype=np.float64)
    if part.kind == "cylinder":  # radius, half length along its z
        return np.array([part.size[0], part.size[0], part.size[1]], dtype=np.float64)
    if part.kind == "capsule":
        r, h = part.size[0], part.size[1]
        return np.array([r, r, h + r], dtype=np.float64)
    if part.kind == "sphere":
        return np.full(3, part.size[0], dtype=np.float64)
    raise ValidationError(f"part {part.name!r} ({part.kind}) has no primitive extent")


_MIRROR = np.diag([1.0, -1.0, 1.0])


def mirror_pose(pose: Pose, gripper: bool = False) -> Pose:
    """Mirror a frame through its parent's x-z plane (y -> -y), kept right-handed.

    A tool frame maps to ``S R S`` (x and z mirrored, y flipped; the tools are symmetric
    about their x-z plane). A grip-site frame (``gripper=True``) is further turned by 180
    degrees about its z axis, which is how Baxter's left and right arms mirror each other
    (joint angles mirrored: x and y flipped, z mirrored).
    """
    r = _MIRROR @ pose.rotation.as_matrix() @ _MIRROR
    if gripper:
        r = r @ np.diag([-1.0, -1.0, 1.0])
    return Pose(_MIRROR @ pose.position, Rotation.from_matrix(r).as_quat())


# --------------------------------------------------------------------------- parsing
class _Reader:
    """Typed access to one table of the document, with errors that name the field."""

    def __init__(self, data: Mapping[str, Any], where: str, source: str) -> None:
        if not isinstance(data, Mapping):
            raise ValidationError(f"tool spec {source}: {where or 'the document'} must be a "
                                  f"table, got {seen(data)}")
        bad = [k for k in data if not isinstance(k, str)]
        if bad:
            raise ValidationError(f"tool spec {source}: {where or 'the top level'} has a key "
                                  f"that is not a string: {seen(bad[0])}")
        self.data = data
        self.where = where
        self.source = source
        self.used: set[str] = set()

    def path(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, what: str, value: Any) -> ValidationError:
        return ValidationError(
            f"tool spec {self.source}: {self.path(key)} must be {what}, got {seen(value)}"
        )

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                typo = [k for k in _unknown_keys(self.data, self.where)
                        if _did_you_mean(k, self.where) == key]
                if typo:
                    raise ValidationError(
                        f"tool spec {self.source}: unknown key {_show_key(typo[0])} in "
                        f"{self.where or 'the top level'} (did you mean {key!r}?); "
                        f"{self.path(key)} is missing"
                    )
                raise ValidationError(
                    f"tool spec {self.source}: {self.path(key)} is missing; add it "
                    "(docs/tools.md lists every field)"
                )
            return default
        return self.data[key]

    def _value(self, key: str, v: Any, *, low: float | None, high: float | None,
               positive: bool, nonnegative: bool, unit: str) -> float:
        """``v`` as a float checked against the range (``key`` names it in errors)."""
        x = _finite(v)
        if x is None:
            raise self.fail(key, "a finite number", v)
        u = f" {unit}" if unit else ""
        if positive or nonnegative:
            what = "positive" if positive else ">= 0"
            what += f" and at most {high:g}{u}" if high is not None else ""
        elif low is not None and high is not None:
            what = f"between {low:g}{u if low else ''} and {high:g}{u}"
        elif high is not None:
            what = f"at most {high:g}{u}"
        elif low is not None:
            what = f"at least {low:g}{u}"
        else:
            return x
        if ((positive and x <= 0) or (nonnegative and x < 0)
                or (low is not None and x < low) or (high is not None and x > high)):
            if unit == "m" and high is not None and x > high and x / 1000.0 <= high:
                what += (f" (lengths are in metres: {x:g} mm is {x / 1000.0:g} m; write "
                         f"{x / 1000.0:g})")
            raise self.fail(key, what, x)
        return x

    def number(
        self, key: str, default: Any = ..., *, low: float | None = None,
        high: float | None = None, positive: bool = False, nonnegative: bool = False,
        unit: str = "",
    ) -> float:
        v = self.raw(key, default)
        return self._value(key, v, low=low, high=high, positive=positive,
                           nonnegative=nonnegative, unit=unit)

    def vector(self, key: str, n: int, default: Any = ..., *, positive: bool = False,
               unit: bool = False, nonnegative: bool = False, low: float | None = None,
               high: float | None = None, units: str = "",
               max_norm: float | None = None) -> tuple[float, ...]:
        v = self.raw(key, default)
        if not isinstance(v, list | tuple) or len(v) != n:
            raise self.fail(key, f"a list of {n} finite numbers", v)
        out = tuple(
            self._value(f"{key}[{i}]", x, low=low, high=high, positive=positive,
                        nonnegative=nonnegative, unit=units)
            for i, x in enumerate(v)
        )
        if unit and abs(math.hypot(*out) - 1.0) > 1e-6:
            raise self.fail(key, "a unit vector (length 1)", list(out))
        if max_norm is not None and math.hypot(*out) > max_norm:
            raise self.fail(key, f"within {max_norm:g} m of the tool origin (length at most "
                            f"{max_norm:g})", list(out))
        return out

    def position(self, key: str = "position", default: Any = ...) -> tuple[float, ...]:
        """A position in the tool frame: 3 numbers within MAX_POSITION of the origin."""
        return self.vector(key, 3, default, low=-MAX_POSITION, high=MAX_POSITION, units="m",
                           max_norm=MAX_POSITION)

    def text(self, key: str, default: Any = ..., choices: Sequence[str] | None = None) -> str:
        v = self.raw(key, default)
        if not isinstance(v, str) or (choices is not None and v not in choices):
            if choices is not None and isinstance(v, str):
                v = v[:40]
            what = f"one of {list(choices)}" if choices is not None else "a string"
            raise self.fail(key, what, v)
        return v

    def flag(self, key: str, default: bool) -> bool:
        v = self.raw(key, default)
        if not isinstance(v, bool):
            raise self.fail(key, "true or false", v)
        return v

    def table(self, key: str, default: Any = ...) -> _Reader | None:
        v = self.raw(key, default)
        if v is None:
            return None
        return _Reader(v, self.path(key), self.source)

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            shown = [k[:40] for k in unknown[:5]] + (["..."] if len(unknown) > 5 else [])
            near = [(k, _did_you_mean(k, self.where)) for k in unknown[:5]]
            hint = "; ".join(f"did you mean {m!r} for {_show_key(k)}?" for k, m in near if m)
            raise ValidationError(
                f"tool spec {self.source}: unknown field(s) {shown} in "
                f"{self.where or 'the top level'}; "
                + (f"{hint} " if hint else "")
                + "check the spelling (docs/tools.md lists every field)"
            )


def _finite(v: Any) -> float | None:
    """``v`` as a finite float, or None (not a number, a bool, NaN/inf, too large)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return None
    try:
        x = float(v)
    except OverflowError:  # an integer beyond float's range
        return None
    return x if math.isfinite(x) else None


def _quat_wxyz(r: _Reader, key: str = "quat") -> tuple[float, float, float, float]:
    x, y, z, w = r.vector(key, 4)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if abs(n - 1.0) > 1e-3:
        raise r.fail(key, "a unit quaternion [x, y, z, w]", [x, y, z, w])
    if abs(n - 1.0) > 1e-12:
        x, y, z, w = x / n, y / n, z / n, w / n
    return (w, x, y, z)


def _rotation_columns(r: _Reader) -> Rotation:
    """The frame's orientation from ``quat`` or its axes (two or three of them)."""
    names = ("x_axis", "y_axis", "z_axis")
    given = [n for n in names if r.has(n)]
    if r.has("quat"):
        if given:
            raise r.fail("quat", f"given without {given} (one orientation only)",
                         r.data["quat"])
        w, x, y, z = _quat_wxyz(r)
        return Rotation.from_quat([x, y, z, w])
    if len(given) < 2:
        typos = [(k, _did_you_mean(k, r.where)) for k in _unknown_keys(r.data, r.where)]
        typos = [(k, m) for k, m in typos if m in ("quat", *names)]
        hint = "".join(f"; unknown key {_show_key(k)} in {r.where} (did you mean {m!r}?)"
                       for k, m in typos[:2])
        raise ValidationError(
            f"tool spec {r.source}: {r.where} needs an orientation: quat = [x, y, z, w] or "
            f"two or three of {list(names)}{hint}"
        )
    axes: dict[str, FloatArray] = {
        n: np.asarray(r.vector(n, 3, unit=True), dtype=np.float64) for n in given
    }
    if len(given) == 2:
        if "z_axis" not in axes:
            axes["z_axis"] = np.cross(axes["x_axis"], axes["y_axis"])
        elif "y_axis" not in axes:
            axes["y_axis"] = np.cross(axes["z_axis"], axes["x_axis"])
        else:
            axes["x_axis"] = np.cross(axes["y_axis"], axes["z_axis"])
    m = np.column_stack([axes[n] for n in names])
    if np.max(np.abs(m.T @ m - np.eye(3))) > 1e-6 or np.linalg.det(m) <= 0:
        raise ValidationError(
            f"tool spec {r.source}: the axes of {r.where} must be orthonormal and "
            f"right-handed (z = x cross y), got {m.T.round(6).tolist()}"
        )
    return Rotation.from_matrix(m)


def _frame(r: _Reader, *, with_position: bool = True) -> Pose:
    rot = _rotation_columns(r)
    for n in ("quat", "x_axis", "y_axis", "z_axis"):
        r.used.add(n)
    pos = r.position() if with_position else (0.0, 0.0, 0.0)
    return Pose(np.asarray(pos, dtype=np.float64), rot.as_quat())


def _part(r: _Reader, index: int, base: Path | None, need_mass: bool) -> GeomPart:
    name = r.text("name")
    if (not name or len(name) > MAX_PART_NAME
            or not all(c.isascii() and (c.isalnum() or c in "_-") for c in name)):
        raise r.fail("name", f"1 to {MAX_PART_NAME} letters, digits, '_' or '-'", name[:40])
    kind = r.text("shape", choices=SHAPES)
    position = r.position("position", (0.0, 0.0, 0.0))
    quat = _IDENTITY_WXYZ
    if r.has("quat") and r.has("axis"):
        raise r.fail("axis", "given without quat (one orientation only)", r.data["axis"])
    if r.has("quat"):
        quat = _quat_wxyz(r)
    elif r.has("axis"):  # the part's z axis (a cylinder's or capsule's length) along this
        a = np.asarray(r.vector("axis", 3, unit=True))
        quat = _wxyz_from_rotation(_z_to(a))
    rgba = r.vector("rgba", 4, _PART_RGBA, low=0.0, high=1.0)
    mesh = None
    scale = (1.0, 1.0, 1.0)
    if kind == "mesh":
        collision = r.flag("collision", False)
        if collision:
            raise r.fail("collision", "false for a mesh (meshes are visual only; describe "
                         "the collision shape with primitives)", collision)
        file = r.text("mesh")
        if not file or "\0" in file or len(file) > 4096:
            raise r.fail("mesh", "an existing mesh file (.stl or .obj, relative to the spec "
                         "file)", file[:60])
        path = Path(file)
        if not path.is_absolute() and base is not None:
            path = base / path
        try:
            found = path.is_file()
        except (OSError, ValueError):
            found = False
        if not found:
            raise r.fail("mesh", "an existing mesh file (.stl or .obj, relative to the spec "
                         "file)", file[:60])
        if path.suffix.lower() not in (".stl", ".obj", ".msh"):
            raise r.fail("mesh", "an .stl, .obj or .msh file", file[:60])
        mesh = str(path.resolve())
        scale = r.vector("scale", 3, (1.0, 1.0, 1.0),  # type: ignore[assignment]
                         low=SCALE_RANGE[0], high=SCALE_RANGE[1])
        size: tuple[float, ...] = ()
        mass = 0.0
        r.raw("mass", None)
    else:
        collision = r.flag("collision", True)
        size = r.vector("size", _SIZE_LEN[kind], low=SIZE_RANGE[0], high=SIZE_RANGE[1],
                        units="m")
        if collision:
            mass = r.number("mass", ... if need_mass else 0.0, low=0.0, high=MAX_MASS,
                            unit="kg")
        else:
            mass = 0.0
            r.raw("mass", None)
    r.finish()
    return GeomPart(name, kind, size, position, quat, mass, rgba,  # type: ignore[arg-type]
                    collision, mesh, scale)


def _part_label(part: Any, index: int) -> str:
    """How errors name a part: by its own name (``parts['bit']``) when it has a plain one,
    else by its index (``parts[3]``)."""
    name = part.get("name") if isinstance(part, Mapping) else None
    if (isinstance(name, str) and 0 < len(name) <= MAX_PART_NAME
            and all(c.isascii() and (c.isalnum() or c in "_-") for c in name)):
        return f"parts[{name!r}]"
    return f"parts[{index}]"


def _z_to(a: FloatArray) -> Rotation:
    """The shortest rotation that takes z onto the unit vector ``a``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ a)
    if c < -1.0 + 1e-12:
        return Rotation.from_rotvec([np.pi, 0.0, 0.0])
    axis = np.cross(z, a)
    return Rotation.from_quat([*axis, 1.0 + c])  # normalised by Rotation


def _wxyz_from_rotation(rot: Rotation) -> tuple[float, float, float, float]:
    x, y, z, w = (float(v) for v in rot.as_quat())
    return (w, x, y, z)


def parse_tool_spec(doc: Mapping[str, Any], source: str = "<tool spec>",
                    base_dir: str | Path | None = None) -> ToolSpec:
    """A :class:`ToolSpec` from a parsed spec document (the contents of a spec file).

    ``source`` names the document in errors; ``base_dir`` is where relative mesh paths
    start (the spec file's folder). Every error names the field and what would fix it.
    """
    if not isinstance(source, str):
        raise ValidationError(f"source must be a string naming the spec, got "
                              f"{type(source).__name__}")
    source = source[:200]
    if not isinstance(doc, Mapping):
        raise ValidationError(f"tool spec {source} must be a table of fields, got {seen(doc)}")
    if base_dir is not None and not isinstance(base_dir, str | os.PathLike):
        raise ValidationError(f"base_dir must be a folder (str or os.PathLike) or None, got "
                              f"{type(base_dir).__name__}")
    kind = doc.get("kind")
    if kind != TOOL_SPEC_KIND:
        raise SchemaVersionError(
            f"tool spec {source}: kind must be {TOOL_SPEC_KIND!r}, got {seen(kind)}; a tool spec "
            f"file starts with kind = {TOOL_SPEC_KIND!r} and schema_version = "
            f"{TOOL_SPEC_SCHEMA_VERSION}"
        )
    version = doc.get("schema_version")
    if isinstance(version, bool) or version != TOOL_SPEC_SCHEMA_VERSION:
        raise SchemaVersionError(
            f"tool spec {source} has schema_version {seen(version)}; this tooluse reads tool specs "
            f"of schema_version {TOOL_SPEC_SCHEMA_VERSION}: upgrade tooluse or rewrite the spec"
        )
    top = _Reader(doc, "", source)
    top.raw("kind")
    top.raw("schema_version")
    base = Path(os.fsdecode(base_dir)) if base_dir is not None else None
    name = top.raw("name")
    check_tool(f"tool spec {source}: name", name)
    description = top.text("description", "")
    shadows_builtin = top.flag("shadows_builtin", False)
    press_mode = top.text("press_mode", choices=("close", "open"))

    inertial_r = top.table("inertial", None)
    inertial = None
    if inertial_r is not None:
        quat = _quat_wxyz(inertial_r) if inertial_r.has("quat") else _IDENTITY_WXYZ
        inertial = Inertial(
            mass=inertial_r.number("mass", low=MIN_MASS, high=MAX_MASS, unit="kg"),
            position=inertial_r.position(),  # type: ignore[arg-type]
            diaginertia=inertial_r.vector(  # type: ignore[arg-type]
                "diaginertia", 3, low=INERTIA_RANGE[0], high=INERTIA_RANGE[1],
                units="kg m^2"),
            quat_wxyz=quat,
        )
        d = inertial.diaginertia
        if d[0] + d[1] < d[2] or d[1] + d[2] < d[0] or d[0] + d[2] < d[1]:
            raise inertial_r.fail("diaginertia", "physical (each moment at most the sum of "
                                  "the other two)", list(d))
        inertial_r.finish()

    raw_parts = top.raw("parts")
    if not isinstance(raw_parts, list) or not raw_parts:
        raise top.fail("parts", "a non-empty list of [[parts]] tables", raw_parts)
    if len(raw_parts) > MAX_PARTS:  # before any part is read
        raise ValidationError(
            f"tool spec {source}: parts has {len(raw_parts)} entries, more than the "
            f"{MAX_PARTS} a tool may have; describe the tool with fewer, larger primitives"
        )
    parts = tuple(
        _part(_Reader(p, _part_label(p, i), source), i, base, inertial is None)
        for i, p in enumerate(raw_parts)
    )
    names = [p.name for p in parts]
    dup = sorted(n for n, k in Counter(names).items() if k > 1)
    if dup:
        raise ValidationError(f"tool spec {source}: part names {dup} appear twice; name each "
                              "part once")
    if "button_cap" in names:
        raise ValidationError(f"tool spec {source}: 'button_cap' is the button's own name; "
                              "rename that part")
    if not any(p.collision for p in parts):
        raise ValidationError(f"tool spec {source}: parts has no collision part; describe the "
                              "tool's shape with at least one box, cylinder, capsule or sphere")
    if any(p.kind == "mesh" for p in parts):
        lic = top.table("license", None)
        if lic is None:
            raise ValidationError(
                f"tool spec {source}: the spec uses meshes, so it needs a [license] table "
                "(spdx = licence identifier, author, source) for them"
            )
        entries = {k: lic.text(k) for k in lic.data}
        if not entries.get("spdx"):
            raise lic.fail("spdx", "the meshes' licence identifier (e.g. 'CC-BY-4.0')",
                           entries.get("spdx"))
        license_items = tuple(sorted(entries.items()))
    else:
        lic = top.table("license", None)
        license_items = tuple(sorted((k, _license_text(lic, k)) for k in lic.data)) if lic \
            else ()

    tip_r = top.table("tip")
    assert tip_r is not None
    tool_from_tip = _frame(tip_r)
    tip_r.finish()
    grasp_r = top.table("grasp")
    assert grasp_r is not None
    tool_from_grasp = _frame(grasp_r)
    grasp_r.finish()

    b = top.table("button")
    assert b is not None
    normal = b.vector("normal", 3, unit=True)
    tangent = b.vector("tangent", 3, unit=True)
    if abs(float(np.dot(normal, tangent))) > 1e-6:
        raise b.fail("tangent", "perpendicular to button.normal", list(tangent))
    button = ButtonSpec(
        rest_position=b.position(),  # type: ignore[arg-type]
        normal=normal,  # type: ignore[arg-type]
        tangent=tangent,  # type: ignore[arg-type]
        half_size=b.vector("half_size", 3, low=SIZE_RANGE[0],  # type: ignore[arg-type]
                           high=SIZE_RANGE[1], units="m"),
        mass=b.number("mass", low=MIN_MASS, high=MAX_MASS, unit="kg"),
        stiffness=b.number("stiffness", positive=True, high=MAX_STIFFNESS, unit="N/m"),
        damping=b.number("damping", low=0.0, high=MAX_DAMPING, unit="N s/m"),
        springref=b.number("springref", 0.0, low=-MAX_TRAVEL, high=MAX_TRAVEL, unit="m"),
        rgba=b.vector("rgba", 4, _BUTTON_RGBA, low=0.0, high=1.0),  # type: ignore[arg-type]
    )
    travel = b.number("travel", positive=True, high=MAX_TRAVEL, unit="m")
    press_threshold = b.number("press_threshold", positive=True, high=MAX_TRAVEL, unit="m")
    release_threshold = b.number("release_threshold", positive=True, high=MAX_TRAVEL, unit="m")
    if not release_threshold < press_threshold <= travel:
        raise ValidationError(
            f"tool spec {source}: button needs release_threshold < press_threshold <= travel, "
            f"got {release_threshold} / {press_threshold} / {travel}"
        )
    b.finish()

    pr = top.table("press")
    assert pr is not None
    approach_distance = pr.number("approach_distance", APPROACH_DISTANCE, positive=True,
                                  high=MAX_DISTANCE, unit="m")
    tool_from_press = _frame(pr)
    pr.finish()
    ap = top.table("approach", None)
    if ap is not None:
        tool_from_approach = _frame(ap)
        ap.finish()
    else:
        back = Pose(np.array([0.0, 0.0, -approach_distance]), np.array([0.0, 0.0, 0.0, 1.0]))
        tool_from_approach = tool_from_press @ back

    use_r = top.table("use")
    assert use_r is not None
    hover = use_r.number("hover_height", low=0.0, high=MAX_DISTANCE, unit="m")
    use_rot = _frame(use_r, with_position=False)
    use_r.finish()
    # in use (right tool arm): tip ``hover`` above P, its axis along -z of P
    tip_in_action = use_rot.apply(tool_from_tip.position.copy())
    action_from_tool = Pose(np.array([0.0, 0.0, hover]) - tip_in_action, use_rot.quaternion)
    tip_axis = (action_from_tool.rotation * tool_from_tip.rotation).apply([0.0, 0.0, 1.0])

    mon = top.table("monitor", None)
    tolerances: tuple[tuple[str, float], ...] = ()
    if mon is not None:
        from tooluse.sim.monitor import Tolerances

        known = Tolerances.__dataclass_fields__
        items = []
        for key in mon.data:
            if key not in known:
                raise ValidationError(
                    f"tool spec {source}: monitor.{key[:40]} is not a monitor tolerance; use one "
                    f"of {sorted(known)}"
                )
            items.append((key, mon.number(key, low=-MAX_TOLERANCE, high=MAX_TOLERANCE)))
        tolerances = tuple(items)
        try:
            tol = Tolerances(**dict(tolerances))
        except ValidationError as exc:
            raise ValidationError(f"tool spec {source}: monitor: {exc}") from exc
    else:
        from tooluse.sim.monitor import Tolerances

        tol = Tolerances()
    tilt = float(np.arccos(np.clip(-tip_axis[2], -1.0, 1.0)))
    if tilt > tol.tip_tilt:
        raise ValidationError(
            f"tool spec {source}: in use the tip points {np.degrees(tilt):.1f} deg away from "
            f"P's -z (the monitor allows {np.degrees(tol.tip_tilt):.1f}); turn use so that the "
            "tip's z axis (tip.z_axis) points down along P's -z"
        )

    mass_body = inertial.mass if inertial is not None else sum(p.mass for p in parts)
    if mass_body <= 0:
        raise ValidationError(f"tool spec {source}: the tool has no mass; give the parts a "
                              "mass (kg) or add an [inertial] table")
    if top.has("length"):
        length = top.number("length", positive=True, high=MAX_LENGTH, unit="m")
    else:
        length = _overall_length(parts)
    top.finish()
    spec = ToolSpec(
        name=name,
        mass=float(mass_body + button.mass),
        length=length,
        press_mode=press_mode,  # type: ignore[arg-type]
        grip_from_tool=tool_from_grasp.inverse(),
        tool_from_tip=tool_from_tip,
        tool_from_press=tool_from_press,
        tool_from_approach=tool_from_approach,
        action_from_tool=action_from_tool,
        hover_height=hover,
        button_travel=travel,
        press_threshold=press_threshold,
        release_threshold=release_threshold,
        parts=parts,
        button=button,
        approach_distance=approach_distance,
        tolerances=tolerances,
        inertial=inertial,
        description=description,
        source=source,
        license=license_items,
        shadows_builtin=shadows_builtin,
        document=_plain_document(doc),
    )
    _check_derived(spec)
    return spec


def _license_text(lic: _Reader, key: str) -> str:
    """A [license] entry as text (a string, or a plain number or true/false)."""
    v = lic.raw(key)
    if isinstance(v, str):
        return v
    if isinstance(v, bool) or (isinstance(v, int) and abs(v) < 10**18) or (
            isinstance(v, float) and math.isfinite(v)):
        return str(v)
    raise lic.fail(key, "a string", v)


def _check_derived(spec: ToolSpec) -> None:
    """The quantities derived from the spec's numbers are finite and physical (a bug if not:
    the ranges of the numbers bound them)."""
    derived = {
        "mass": spec.mass, "length": spec.length,
        "the extent about the button": spec.radius_about_button(),
        "the grasp": spec.grip_from_tool, "the tip": spec.tool_from_tip,
        "the press": spec.tool_from_press, "the approach": spec.tool_from_approach,
        "the use pose": spec.action_from_tool,
    }
    for what, v in derived.items():
        values = (np.concatenate([v.position, v.quaternion]) if isinstance(v, Pose)
                  else np.asarray([v], dtype=np.float64))
        if not np.all(np.isfinite(values)):
            raise ValidationError(f"tool spec {spec.source}: {what} comes out as "
                                  f"{seen(values)}; check the spec's sizes and positions")
    if not spec.mass > 0 or not spec.length > 0:
        raise ValidationError(f"tool spec {spec.source}: the tool's mass ({spec.mass}) and "
                              f"length ({spec.length}) must be positive")


def _overall_length(parts: Sequence[GeomPart]) -> float:
    """The largest side of the collision parts' bounding box in the tool frame."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    for p in parts:
        if not p.collision:
            continue
        w, x, y, z = p.quat_wxyz
        c = Rotation.from_quat([x, y, z, w]).apply(signs * _half_extent(p)) + np.asarray(
            p.position)
        lo, hi = np.minimum(lo, c.min(axis=0)), np.maximum(hi, c.max(axis=0))
    return float(np.max(hi - lo))


def read_tool_spec_document(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The parsed document of a spec file (``.toml`` or ``.json``, UTF-8, at most
    :data:`tooluse._textfile.MAX_TEXT_BYTES`, nested at most
    :data:`tooluse._textfile.MAX_NESTING` deep): a FileFormatError naming the file (and the
    line) for anything that does not parse."""
    p = _textfile.check_path(path, "tool spec file")
    if not _textfile.exists(p):
        try:
            what = ("is a folder" if p.is_dir() else
                    "is not a regular file" if p.exists() else "does not exist")
        except (OSError, ValueError):  # a name too long, ...
            what = "does not exist"
        raise ValidationError(f"tool spec file {str(p)!r} {what}; pass a .toml or .json tool "
                              "spec (docs/tools.md)")
    suffix = p.suffix.lower()
    if suffix == ".toml":
        return _textfile.read_toml(p, "tool spec")
    if suffix == ".json":
        doc = _textfile.read_json(p, "tool spec")
        if not isinstance(doc, dict):
            raise FileFormatError(f"tool spec {str(p)!r} must hold a JSON object, got "
                                  f"{type(doc).__name__}")
        return doc
    raise ValidationError(f"tool spec file {str(p)!r} must end in .toml or .json")


def load_tool_spec(path: str | os.PathLike[str]) -> ToolSpec:
    """Read and validate a tool spec file (``.toml`` or ``.json``); no MuJoCo is needed
    (:func:`tooluse.sim.tool_check.check_tool` compiles and presses it). Every number is
    checked against its physical range (docs/tools.md, "Limits")."""
    p = _textfile.check_path(path, "tool spec file")
    return parse_tool_spec(read_tool_spec_document(p), str(p), p.parent)


def _fingerprint(value: Any) -> Any:
    """Everything a spec says, as plain comparable values (its ``source`` left out)."""
    if isinstance(value, Pose):
        return ("pose", tuple(value.position.tolist()), tuple(value.quaternion.tolist()))
    if isinstance(value, ToolSpec | GeomPart | ButtonSpec | Inertial):
        return tuple((f, _fingerprint(getattr(value, f))) for f in value.__dataclass_fields__
                     if f not in ("source", "_right", "document", "shadows_builtin"))
    if isinstance(value, tuple | list):
        return tuple(_fingerprint(v) for v in value)
    return value


def same_tool(a: ToolSpec, b: ToolSpec) -> bool:
    """Whether two specs describe the same tool: the same name and the same numbers (where
    they were read from does not count)."""
    return _fingerprint(a) == _fingerprint(b)


def distinct_tool_specs(specs: Sequence[Any], what: str = "tool_specs") -> dict[str, ToolSpec]:
    """The specs by name; two *different* specs of one name are a ValidationError (the
    same spec given twice, e.g. from two copies of one file, is kept once)."""
    if isinstance(specs, str | bytes | Mapping) or not isinstance(specs, Sequence):
        raise ValidationError(f"{what} must be a list of tool specs (load_tool_spec), got "
                              f"{type(specs).__name__}")
    out: dict[str, ToolSpec] = {}
    for spec in specs:
        if not isinstance(spec, ToolSpec):
            raise ValidationError(f"{what} must hold tool specs (load_tool_spec), got "
                                  f"{type(spec).__name__}")
        seen_before = out.get(spec.name)
        if seen_before is not None and not same_tool(seen_before, spec):
            raise ValidationError(
                f"{what}: two different specs name the tool {spec.name!r} "
                f"({seen_before.source or '?'} and {spec.source or '?'}); give each tool its "
                "own name (name = ... in its spec file)"
            )
        out.setdefault(spec.name, spec)
    return out


#: Largest spec document (JSON bytes) that models and plans embed; a larger one is recorded
#: by name, digest and source only.
MAX_EMBEDDED_SPEC = 256 * 1024


def _plain_document(doc: Mapping[str, Any]) -> dict[str, Any] | None:
    """``doc`` as plain JSON data (TOML dates and the like as text), or None when it is
    larger than :data:`MAX_EMBEDDED_SPEC`."""
    import json

    try:
        text = json.dumps(doc, sort_keys=True, default=str, allow_nan=False)
    except (TypeError, ValueError, RecursionError):
        return None
    if len(text) > MAX_EMBEDDED_SPEC:
        return None
    out = json.loads(text)
    return out if isinstance(out, dict) else None


def tool_spec_digest(spec: ToolSpec) -> str:
    """A content digest (sha256, hex) of what ``spec`` describes, for its right tool arm:
    two specs have one digest when :func:`same_tool` holds (comments, key order and where
    the file lies do not count; a mesh counts by its file's name)."""
    import hashlib
    import json

    if not isinstance(spec, ToolSpec):
        raise ValidationError(f"spec must be a ToolSpec, got {type(spec).__name__}")
    right = spec.for_arm("right")
    # a mesh by its file's name: the spec's folder may move (meshes are visual only)
    right = replace(right, parts=tuple(
        replace(p, mesh=Path(p.mesh).name) if p.mesh else p for p in right.parts))
    text = json.dumps(_fingerprint(right), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def tool_spec_record(spec: ToolSpec) -> dict[str, Any]:
    """What a demonstration, model and plan record of the spec they were made with: its
    ``name``, content ``digest`` (:func:`tool_spec_digest`), ``source`` (a file path or
    ``builtin:<name>``) and the spec ``document`` itself (None when too large)."""
    return {"name": spec.name, "digest": tool_spec_digest(spec), "source": spec.source,
            "document": spec.document}


def schema_path() -> Path:
    """The JSON schema of tool spec files (``tool-spec.schema.json``)."""
    return Path(__file__).with_name("tool_specs") / "tool-spec.schema.json"


__all__ = [
    "APPROACH_DISTANCE",
    "MAX_PARTS",
    "SHAPES",
    "TOOL_SPEC_KIND",
    "TOOL_SPEC_SCHEMA_VERSION",
    "ButtonSpec",
    "GeomPart",
    "Inertial",
    "PressMode",
    "ToolSpec",
    "distinct_tool_specs",
    "load_tool_spec",
    "mirror_pose",
    "parse_tool_spec",
    "read_tool_spec_document",
    "same_tool",
    "schema_path",
    "tool_spec_digest",
    "tool_spec_record",
]
