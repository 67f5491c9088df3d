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

import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from scipy.spatial.transform import Rotation

from tooluse._schema import check_arm, check_tool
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
_BUTTON_RGBA = (0.9, 0.9, 0.1, 1.0)
_PART_RGBA = (0.35, 0.35, 0.38, 1.0)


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
            raise ValidationError(f"tool spec {source}: {where} must be a table, got {data!r}")
        self.data = data
        self.where = where
        self.source = source
        self.used: set[str] = set()

    def path(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, what: str, value: Any) -> ValidationError:
        return ValidationError(
            f"tool spec {self.source}: {self.path(key)} must be {what}, got {value!r}"
        )

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                raise ValidationError(
                    f"tool spec {self.source}: {self.path(key)} is missing; add it "
                    "(docs/tools.md lists every field)"
                )
            return default
        return self.data[key]

    def number(
        self, key: str, default: Any = ..., *, low: float | None = None,
        high: float | None = None, positive: bool = False, nonnegative: bool = False,
    ) -> float:
        v = self.raw(key, default)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(key, "a finite number", v)
        v = float(v)
        if positive and v <= 0:
            raise self.fail(key, "positive", v)
        if nonnegative and v < 0:
            raise self.fail(key, ">= 0", v)
        if low is not None and v < low:
            raise self.fail(key, f">= {low}", v)
        if high is not None and v > high:
            raise self.fail(key, f"<= {high}", v)
        return v

    def vector(self, key: str, n: int, default: Any = ..., *, positive: bool = False,
               unit: bool = False, nonnegative: bool = False) -> tuple[float, ...]:
        v = self.raw(key, default)
        ok = isinstance(v, list | tuple) and len(v) == n and all(
            not isinstance(x, bool) and isinstance(x, int | float) and math.isfinite(x)
            for x in v
        )
        if not ok:
            raise self.fail(key, f"a list of {n} finite numbers", v)
        out = tuple(float(x) for x in v)
        if positive and min(out) <= 0:
            raise self.fail(key, "all positive", v)
        if nonnegative and min(out) < 0:
            raise self.fail(key, "all >= 0", v)
        if unit and abs(float(np.linalg.norm(out)) - 1.0) > 1e-6:
            raise self.fail(key, "a unit vector (length 1)", v)
        return out

    def text(self, key: str, default: Any = ..., choices: Sequence[str] | None = None) -> str:
        v = self.raw(key, default)
        if not isinstance(v, str) or (choices is not None and v not in choices):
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
            raise ValidationError(
                f"tool spec {self.source}: unknown field(s) {unknown} in "
                f"{self.where or 'the top level'}; check the spelling (docs/tools.md lists "
                "every field)"
            )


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
        raise ValidationError(
            f"tool spec {r.source}: {r.where} needs an orientation: quat = [x, y, z, w] or "
            f"two or three of {list(names)}"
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
    pos = r.vector("position", 3) if with_position else (0.0, 0.0, 0.0)
    return Pose(np.asarray(pos, dtype=np.float64), rot.as_quat())


def _part(r: _Reader, index: int, base: Path | None, need_mass: bool) -> GeomPart:
    name = r.text("name")
    if not name or not all(c.isalnum() or c in "_-" for c in name):
        raise r.fail("name", "letters, digits, '_' or '-'", name)
    kind = r.text("shape", choices=SHAPES)
    position = r.vector("position", 3, (0.0, 0.0, 0.0))
    quat = _IDENTITY_WXYZ
    if r.has("quat") and r.has("axis"):
        raise r.fail("axis", "given without quat (one orientation only)", r.data["axis"])
    if r.has("quat"):
        quat = _quat_wxyz(r)
    elif r.has("axis"):  # the part's z axis (a cylinder's or capsule's length) along this
        a = np.asarray(r.vector("axis", 3, unit=True))
        quat = _wxyz_from_rotation(_z_to(a))
    rgba = r.vector("rgba", 4, _PART_RGBA)
    if not all(0.0 <= c <= 1.0 for c in rgba):
        raise r.fail("rgba", "4 numbers in [0, 1]", list(rgba))
    mesh = None
    scale = (1.0, 1.0, 1.0)
    if kind == "mesh":
        collision = r.flag("collision", False)
        if collision:
            raise r.fail("collision", "false for a mesh (meshes are visual only; describe "
                         "the collision shape with primitives)", collision)
        file = r.text("mesh")
        path = Path(file)
        if not path.is_absolute() and base is not None:
            path = base / path
        if not path.is_file():
            raise r.fail("mesh", "an existing mesh file (.stl or .obj, relative to the spec "
                         "file)", file)
        if path.suffix.lower() not in (".stl", ".obj", ".msh"):
            raise r.fail("mesh", "an .stl, .obj or .msh file", file)
        mesh = str(path.resolve())
        scale = r.vector("scale", 3, (1.0, 1.0, 1.0), positive=True)  # type: ignore[assignment]
        size: tuple[float, ...] = ()
        mass = 0.0
        r.raw("mass", None)
    else:
        collision = r.flag("collision", True)
        size = r.vector("size", _SIZE_LEN[kind], positive=True)
        if collision:
            mass = r.number("mass", ... if need_mass else 0.0, nonnegative=True)
        else:
            mass = 0.0
            r.raw("mass", None)
    r.finish()
    return GeomPart(name, kind, size, position, quat, mass, rgba,  # type: ignore[arg-type]
                    collision, mesh, scale)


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
    if not isinstance(doc, Mapping):
        raise ValidationError(f"tool spec {source} must be a table of fields, got {doc!r}")
    kind = doc.get("kind")
    if kind != TOOL_SPEC_KIND:
        raise SchemaVersionError(
            f"tool spec {source}: kind must be {TOOL_SPEC_KIND!r}, got {kind!r}; a tool spec "
            f"file starts with kind = {TOOL_SPEC_KIND!r} and schema_version = "
            f"{TOOL_SPEC_SCHEMA_VERSION}"
        )
    version = doc.get("schema_version")
    if version != TOOL_SPEC_SCHEMA_VERSION:
        raise SchemaVersionError(
            f"tool spec {source} has schema_version {version!r}; this tooluse reads tool specs "
            f"of schema_version {TOOL_SPEC_SCHEMA_VERSION}: upgrade tooluse or rewrite the spec"
        )
    top = _Reader(doc, "", source)
    top.raw("kind")
    top.raw("schema_version")
    base = Path(base_dir) if base_dir is not None else None
    name = top.raw("name")
    check_tool(f"tool spec {source}: name", name)
    description = top.text("description", "")
    press_mode = top.text("press_mode", choices=("close", "open"))

    inertial_r = top.table("inertial", None)
    inertial = None
    if inertial_r is not None:
        quat = _quat_wxyz(inertial_r) if inertial_r.has("quat") else _IDENTITY_WXYZ
        inertial = Inertial(
            mass=inertial_r.number("mass", positive=True),
            position=inertial_r.vector("position", 3),  # type: ignore[arg-type]
            diaginertia=inertial_r.vector("diaginertia", 3, positive=True),  # type: ignore[arg-type]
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
    parts = tuple(
        _part(_Reader(p, f"parts[{i}]", source), i, base, inertial is None)
        for i, p in enumerate(raw_parts)
    )
    names = [p.name for p in parts]
    dup = sorted({n for n in names if names.count(n) > 1})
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
        license_items = tuple(sorted((k, str(v)) for k, v in lic.data.items())) if lic else ()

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
        rest_position=b.vector("position", 3),  # type: ignore[arg-type]
        normal=normal,  # type: ignore[arg-type]
        tangent=tangent,  # type: ignore[arg-type]
        half_size=b.vector("half_size", 3, positive=True),  # type: ignore[arg-type]
        mass=b.number("mass", positive=True),
        stiffness=b.number("stiffness", positive=True),
        damping=b.number("damping", nonnegative=True),
        springref=b.number("springref", 0.0),
        rgba=b.vector("rgba", 4, _BUTTON_RGBA),  # type: ignore[arg-type]
    )
    travel = b.number("travel", positive=True)
    press_threshold = b.number("press_threshold", positive=True)
    release_threshold = b.number("release_threshold", positive=True)
    if not release_threshold < press_threshold <= travel:
        raise ValidationError(
            f"tool spec {source}: button needs release_threshold < press_threshold <= travel, "
            f"got {release_threshold} / {press_threshold} / {travel}"
        )
    b.finish()

    pr = top.table("press")
    assert pr is not None
    approach_distance = pr.number("approach_distance", APPROACH_DISTANCE, positive=True)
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
    hover = use_r.number("hover_height", nonnegative=True)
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
                    f"tool spec {source}: monitor.{key} is not a monitor tolerance; use one of "
                    f"{sorted(known)}"
                )
            items.append((key, mon.number(key)))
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
        length = top.number("length", positive=True)
    else:
        length = _overall_length(parts)
    top.finish()
    return ToolSpec(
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
    )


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


def read_tool_spec_document(path: str | Path) -> dict[str, Any]:
    """The parsed document of a spec file (``.toml`` or ``.json``)."""
    p = Path(path)
    if not p.is_file():
        raise ValidationError(f"tool spec file {str(p)!r} does not exist; pass a .toml or "
                              ".json tool spec (docs/tools.md)")
    suffix = p.suffix.lower()
    try:
        if suffix == ".toml":
            with p.open("rb") as f:
                return tomllib.load(f)
        if suffix == ".json":
            doc = json.loads(p.read_text(encoding="utf-8"))
            if not isinstance(doc, dict):
                raise FileFormatError(f"tool spec {str(p)!r} must hold a JSON object")
            return doc
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"tool spec {str(p)!r} is not valid {suffix[1:].upper()}: "
                              f"{exc}") from exc
    raise ValidationError(f"tool spec file {str(p)!r} must end in .toml or .json")


def load_tool_spec(path: str | Path) -> ToolSpec:
    """Read and validate a tool spec file (``.toml`` or ``.json``); no MuJoCo is needed
    (:func:`tooluse.sim.tool_check.check_tool` compiles and presses it)."""
    p = Path(path)
    return parse_tool_spec(read_tool_spec_document(p), str(p), p.parent)


def schema_path() -> Path:
    """The JSON schema of tool spec files (``tool-spec.schema.json``)."""
    return Path(__file__).with_name("tool_specs") / "tool-spec.schema.json"


__all__ = [
    "APPROACH_DISTANCE",
    "SHAPES",
    "TOOL_SPEC_KIND",
    "TOOL_SPEC_SCHEMA_VERSION",
    "ButtonSpec",
    "GeomPart",
    "Inertial",
    "PressMode",
    "ToolSpec",
    "load_tool_spec",
    "mirror_pose",
    "parse_tool_spec",
    "read_tool_spec_document",
    "schema_path",
]
