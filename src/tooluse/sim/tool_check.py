"""Check a tool spec before teaching with it: compile it, press it, picture it.

:func:`check_tool` compiles the tool into a MuJoCo model with two free-floating Rethink
grippers (no robot, no gravity): one holding the tool at its grasp, the other brought in
along the approach to the press pose, where it presses (closes or opens, as the spec
says) and lets go. It reports the button's travel during and after the press and the
contacts on the way in; :func:`render_tool` draws the tool beside the holding gripper at
its grasp and the pressing gripper at the press pose (PNG). ``tooluse sim tool check``
runs both.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from tooluse._atomic import atomic_path
from tooluse.errors import SimulationError, ValidationError
from tooluse.frames import Pose
from tooluse.sim.robot import GRIPPER_XML, finger_positions
from tooluse.sim.tools import TOOL_SPECS, add_tool, resolve_tool
from tooluse.sim.toolspec import GeomPart, ToolSpec

#: s of physics for each phase of the press check (approach, press, release)
PHASE_TIME = 0.6

# -- the gripper (the Rethink electric gripper of tooluse.sim.robot, measured in its model) --
#: m, the gap between the finger pads' inner faces closed (opening 0) and open (opening 1);
#: the grip site lies midway between them
PAD_GAP_CLOSED = 0.014
PAD_GAP_OPEN = 0.079
#: m, a finger pad's width (across the closing axis) and length (along the fingers); the
#: pads reach 10 mm past the grip site along its z
PAD_WIDTH = 0.007
PAD_LENGTH = 0.033

# -- what tooluse sim tool check asks of a spec beyond its validation (docs/tools.md) ------
#: m, how far the grip site at the grasp may lie from the nearest collision part: the closed
#: pads (7 mm each side of it) must close on the tool
GRASP_SURFACE_DISTANCE = 0.010
#: m, how far the grip site at the press may lie from the nearest collision part or the
#: button: within half the open pad gap, so that the fingers reach the tool
PRESS_SURFACE_DISTANCE = PAD_GAP_OPEN / 2
#: m, how far the tip may lie from the nearest collision part (it is a point of the tool)
TIP_SURFACE_DISTANCE = 0.010
#: m, the two grippers at the press (holding gripper at the grasp, pressing one at the press
#: pose): the teacher's margin between them near the press (collision.MARGINS["arm_press"]);
#: at the approach via point, the careful teacher's clearance between the arms
#: (teacher.HUMAN_CLEARANCE["arm"])
GRIPPER_PRESS_CLEARANCE = 0.010
GRIPPER_APPROACH_CLEARANCE = 0.030
#: kg, Baxter's rated payload per arm (a heavier tool is a problem)
PAYLOAD = 2.2
#: m, the plausible range of a hand tool's part: a side (full size) longer than this, or a
#: part thinner than the lower bound, is warned about (the validation's hard limits are
#: toolspec.SIZE_RANGE, on half sizes)
PLAUSIBLE_PART: tuple[float, float] = (0.001, 1.0)


@dataclass
class _Bench:
    model: mujoco.MjModel
    data: mujoco.MjData
    hand_from_grip: Pose
    tool_geoms: frozenset[int]


@dataclass(frozen=True)
class ToolCheck:
    """What :func:`check_tool` measured (SI units)."""

    name: str
    mass: float  #: kg, of the compiled tool (body + button)
    radius: float  #: m, the tool's extent about its button
    tip_tilt: float  #: rad, the tip axis in use from P's -z
    max_travel: float  #: m, largest button travel while the gripper pressed
    final_travel: float  #: m, travel after the gripper let go
    approach_contacts: int  #: largest number of gripper-tool contacts on the way in
    problems: tuple[str, ...] = field(default_factory=tuple)
    #: what looks implausible but may be meant (sizes outside a hand tool's range)
    warnings: tuple[str, ...] = field(default_factory=tuple)
    #: m, the grasp, press and tip from the nearest collision part (negative: inside)
    surface: dict[str, float] = field(default_factory=dict)
    #: m, the two grippers' clearance at the press pose and at the approach via point
    gripper_clearance: dict[str, float] = field(default_factory=dict)
    #: the IK's best (m, rad) errors for the use pose (tool arm) and the press and approach
    #: (button arm) at the seen action point
    reach: dict[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "mass": self.mass, "radius": self.radius,
                "tip_tilt": self.tip_tilt, "max_travel": self.max_travel,
                "final_travel": self.final_travel, "approach_contacts": self.approach_contacts,
                "ok": self.ok, "problems": list(self.problems), "warnings": list(self.warnings),
                "surface": dict(self.surface),
                "gripper_clearance": dict(self.gripper_clearance),
                "reach": {k: list(v) for k, v in self.reach.items()}}


def _wxyz(q: Any) -> list[float]:
    return [float(q[3]), float(q[0]), float(q[1]), float(q[2])]


def _add_gripper(spec: mujoco.MjSpec, name: str) -> None:
    hand = spec.worldbody.add_body(name=name, mocap=True)
    gripper = mujoco.MjSpec.from_file(str(GRIPPER_XML))
    for mesh in gripper.meshes:
        mesh.file = str((GRIPPER_XML.parent / (gripper.meshdir or "") / mesh.file).resolve())
    gripper.meshdir = ""
    for sensor in list(gripper.sensors):
        gripper.delete(sensor)
    for site in list(gripper.sites):  # as in the robot: only the grip site, hidden
        if site.name in ("grip_site_cylinder", "ee_x", "ee_y", "ee_z"):
            gripper.delete(site)
        else:
            site.group = 4
    hand.add_frame().attach_body(gripper.body("gripper_base"), f"{name}/", "")
    for f in ("l", "r"):
        spec.actuator(f"{name}/gripper_{f}_finger_joint").ctrlrange = spec.joint(
            f"{name}/{f}_finger_joint"
        ).range


def _bench(tool: ToolSpec, with_holder: bool) -> _Bench:
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = 0.002
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.visual.headlight.ambient = [0.45, 0.45, 0.45]
    spec.visual.rgba.fog = [0.9, 0.9, 0.92, 1.0]
    spec.worldbody.add_light(name="light", pos=[0.0, 0.0, 1.5], dir=[0.0, 0.0, -1.0])
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.85, 0.87, 0.90],
                     rgb2=[0.55, 0.58, 0.62], width=64, height=64)
    add_tool(spec, spec.worldbody, tool, Pose.identity())  # fixed in the world
    _add_gripper(spec, "press")
    if with_holder:
        _add_gripper(spec, "hold")
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SimulationError(f"tool spec {tool.source or tool.name}: the tool does not "
                              f"compile in MuJoCo: {exc}") from exc
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    sid = model.site("press/grip_site").id
    grip = Pose(data.site_xpos[sid].copy(), _quat_of(data.site_xmat[sid]))
    hand = model.body("press").id
    hand_from_grip = Pose(data.xpos[hand].copy(), np.array([0.0, 0.0, 0.0, 1.0])).inverse() @ grip
    tool_geoms = frozenset(g for g in range(model.ngeom)
                           if model.geom(g).name.startswith("tool/"))
    return _Bench(model, data, hand_from_grip, tool_geoms)


def _quat_of(xmat: Any) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(xmat, dtype=np.float64))
    return np.roll(q, -1)


def _place(b: _Bench, mocap: int, grip: Pose) -> None:
    h = grip @ b.hand_from_grip.inverse()
    b.data.mocap_pos[mocap] = h.position
    b.data.mocap_quat[mocap] = _wxyz(h.quaternion)


def _set_fingers(b: _Bench, name: str, opening: float, qpos: bool = False) -> None:
    target = finger_positions(opening)
    for f, v in zip(("l", "r"), target, strict=True):
        b.data.ctrl[b.model.actuator(f"{name}/gripper_{f}_finger_joint").id] = v
        if qpos:
            b.data.qpos[b.model.joint(f"{name}/{f}_finger_joint").qposadr[0]] = v


@contextlib.contextmanager
def _quiet_mujoco(caught: list[str]) -> Iterator[None]:
    """MuJoCo's warnings collected in ``caught`` instead of printed (and logged to
    MUJOCO_LOG.TXT in the working folder) while the press check runs."""
    before = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(caught.append)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(before)


def check_tool(tool: str | ToolSpec) -> ToolCheck:
    """Compile ``tool`` and press its button with a free gripper (see the module doc).

    A spec whose press simulation diverges (MuJoCo's unstable-acceleration warning, or a
    non-finite travel) is a :class:`~tooluse.errors.SimulationError`, not a result."""
    spec = resolve_tool(tool)
    caught: list[str] = []
    with _quiet_mujoco(caught):
        return _check_tool(spec, caught)


def _check_tool(spec: ToolSpec, caught: list[str]) -> ToolCheck:
    b = _bench(spec, with_holder=False)
    m, d = b.model, b.data
    mass = float(m.body_subtreemass[m.body("tool/body").id])
    press, approach = spec.tool_from_press, spec.tool_from_approach
    start = 1.0 if spec.press_mode == "close" else 0.0
    _set_fingers(b, "press", start, qpos=True)
    button = int(m.jnt_qposadr[m.joint("tool/button").id])
    steps = round(PHASE_TIME / m.opt.timestep)
    contacts = 0
    for k in range(steps):
        s = k / steps
        s = 10 * s**3 - 15 * s**4 + 6 * s**5
        pos = approach.position + (press.position - approach.position) * s
        _place(b, 0, Pose(pos, press.quaternion))
        mujoco.mj_step(m, d)
        contacts = max(contacts, sum(
            1 for c in d.contact[: d.ncon]
            if (c.geom1 in b.tool_geoms) != (c.geom2 in b.tool_geoms)
        ))
    _set_fingers(b, "press", 1.0 - start)
    pressed = 0.0
    for _ in range(steps):
        mujoco.mj_step(m, d)
        pressed = max(pressed, float(d.qpos[button]))
    _set_fingers(b, "press", start)
    for _ in range(steps):
        mujoco.mj_step(m, d)
    final = float(d.qpos[button])
    unstable = int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
    if unstable or caught or not (np.isfinite(pressed) and np.isfinite(final)):
        said = " ".join(caught[0].split())[:100] if caught else f"{unstable} unstable steps"
        raise SimulationError(
            f"tool spec {spec.source or spec.name}: the press check's simulation went "
            f"unstable (MuJoCo: {said}); the spec's masses, sizes, stiffness and damping "
            "are out of proportion: check them"
        )
    tip_axis = (spec.action_from_tool.rotation * spec.tool_from_tip.rotation).apply([0, 0, 1.0])
    tilt = float(np.arccos(np.clip(-tip_axis[2], -1.0, 1.0)))
    problems = []
    if pressed < spec.press_threshold:
        problems.append(
            f"the gripper at the press pose pushed the button only {pressed * 1000:.1f} mm "
            f"(press_threshold {spec.press_threshold * 1000:.1f} mm): move press.position so "
            "that the fingers close (or open) along the button's normal onto the cap"
        )
    if final >= spec.release_threshold:
        problems.append(
            f"the button stayed {final * 1000:.1f} mm in after the gripper let go "
            f"(release_threshold {spec.release_threshold * 1000:.1f} mm): the fingers rest on "
            "the cap (move press.position back from the button) or its spring is too weak "
            "(raise button.stiffness, lower button.damping)"
        )
    if contacts:
        problems.append(
            f"the pressing gripper touches the tool on its way in ({contacts} contacts): "
            "change the approach (press.z_axis, approach_distance) or the press pose"
        )
    warnings = size_warnings(spec)
    surface = surface_distances(spec)
    problems += _surface_problems(spec, surface)
    clearance = gripper_clearances(spec)
    problems += _clearance_problems(clearance)
    if spec.mass > PAYLOAD:
        heavy = max(spec.parts, key=lambda part: part.mass)
        where = ("[inertial].mass" if spec.inertial is not None else
                 f"parts[{heavy.name!r}].mass ({heavy.mass:g} kg) and the other parts' mass")
        problems.append(
            f"the tool weighs {spec.mass:.2f} kg, more than Baxter's rated payload of "
            f"{PAYLOAD} kg: lighten it ({where}; masses are in kg)"
        )
    reach = reach_errors(spec)
    problems += _reach_problems(spec, reach)
    return ToolCheck(spec.name, mass, spec.radius_about_button(), tilt, pressed, final,
                     contacts, tuple(problems), tuple(warnings), surface, clearance, reach)


def _part_distance(part: GeomPart, point: Any) -> float:
    """Signed distance (m) of ``point`` (tool frame) from a primitive part's surface
    (negative inside)."""
    from scipy.spatial.transform import Rotation

    w, x, y, z = part.quat_wxyz
    q = Rotation.from_quat([x, y, z, w]).inv().apply(
        np.asarray(point, dtype=np.float64) - np.asarray(part.position, dtype=np.float64))
    if part.kind == "box":
        d = np.abs(q) - np.asarray(part.size, dtype=np.float64)
        return float(np.linalg.norm(np.maximum(d, 0.0)) + min(float(d.max()), 0.0))
    if part.kind == "sphere":
        return float(np.linalg.norm(q) - part.size[0])
    r, h = part.size[0], part.size[1]
    if part.kind == "capsule":
        return float(np.linalg.norm(q - [0.0, 0.0, float(np.clip(q[2], -h, h))]) - r)
    dr, dz = float(np.hypot(q[0], q[1])) - r, abs(float(q[2])) - h  # cylinder
    return float(np.hypot(max(dr, 0.0), max(dz, 0.0)) + min(max(dr, dz), 0.0))


def _button_part(spec: ToolSpec) -> GeomPart:
    """The button cap at rest as a box part (its half sizes along tangent, normal x
    tangent, normal)."""
    from scipy.spatial.transform import Rotation

    b = spec.button
    n, t = np.asarray(b.normal, dtype=np.float64), np.asarray(b.tangent, dtype=np.float64)
    x, y, z, w = Rotation.from_matrix(np.column_stack([t, np.cross(n, t), n])).as_quat()
    return GeomPart("button_cap", "box", tuple(b.half_size), b.rest_position,
                    (float(w), float(x), float(y), float(z)), b.mass, b.rgba)


def surface_distances(spec: ToolSpec) -> dict[str, float]:
    """How far (m) the grasp's and the press's grip sites and the tip lie from the nearest
    collision part (the press: or the button cap); negative: inside one."""
    parts = spec.collision_parts
    out = {
        "grasp": min(_part_distance(p, spec.tool_from_grasp.position) for p in parts),
        "tip": min(_part_distance(p, spec.tool_from_tip.position) for p in parts),
        "press": min(_part_distance(p, spec.tool_from_press.position)
                     for p in (*parts, _button_part(spec))),
    }
    return {k: float(v) for k, v in out.items()}


def _surface_problems(spec: ToolSpec, surface: dict[str, float]) -> list[str]:
    out = []
    if surface["grasp"] > GRASP_SURFACE_DISTANCE:
        out.append(
            f"the grasp is {_length(surface['grasp'])} off the tool (the nearest collision "
            f"part): the closed fingers close on nothing; move grasp.position onto the part "
            f"the hand holds (within {GRASP_SURFACE_DISTANCE * 1000:.0f} mm of it; the grip "
            "site lies between the finger pads)"
        )
    if surface["press"] > PRESS_SURFACE_DISTANCE:
        out.append(
            f"the press pose is {_length(surface['press'])} off the tool and its button: the "
            f"fingers (at most {PAD_GAP_OPEN * 1000:.0f} mm apart open) do not reach it; move "
            f"press.position within {PRESS_SURFACE_DISTANCE * 1000:.0f} mm of the button"
        )
    if surface["tip"] > TIP_SURFACE_DISTANCE:
        out.append(
            f"the tip is {_length(surface['tip'])} off the tool (the nearest collision part): "
            "the monitor measures the tool's working point there; move tip.position onto the "
            f"working end of the tool (within {TIP_SURFACE_DISTANCE * 1000:.0f} mm of a part)"
        )
    return out


def _length(x: float) -> str:
    """A length in plausible units: mm below 1 m, m above."""
    return f"{x * 1000:.0f} mm" if abs(x) < 1.0 else f"{x:.2f} m"


def size_warnings(spec: ToolSpec) -> list[str]:
    """Sizes outside a hand tool's plausible range (:data:`PLAUSIBLE_PART`), one line each,
    naming the field."""
    from tooluse.sim.toolspec import _half_extent

    lo, hi = PLAUSIBLE_PART
    out = []
    for part in spec.collision_parts:
        full = 2.0 * _half_extent(part)
        if float(full.max()) > hi:
            out.append(
                f"parts[{part.name!r}] is {float(full.max()):.2f} m long, more than a hand "
                f"tool's {hi:g} m: parts[{part.name!r}].size holds half sizes (a box) or radius "
                "and half length, in metres (20 mm is 0.020)"
            )
        if float(full.min()) < lo:
            out.append(
                f"parts[{part.name!r}] is {float(full.min()) * 1000:.2f} mm thin, less than "
                f"{lo * 1000:g} mm: parts[{part.name!r}].size holds half sizes in metres (2 mm "
                "is 0.001 as a half size)"
            )
    full = 2.0 * np.asarray(spec.button.half_size)
    if float(full.min()) < lo or float(full.max()) > 0.2:
        out.append(
            f"the button cap is {[round(float(v) * 1000, 1) for v in full]} mm: "
            "button.half_size holds half sizes in metres (a 16 mm cap is 0.008)"
        )
    if spec.length > hi:
        out.append(f"the tool is {spec.length:.2f} m long, more than a hand tool's {hi:g} m: "
                   "sizes and positions are in metres")
    return out


def _collision_geoms(m: mujoco.MjModel, prefix: str) -> list[int]:
    return [g for g in range(m.ngeom)
            if m.geom(g).name.startswith(prefix) and m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH
            and (m.geom_contype[g] or m.geom_conaffinity[g])]


def gripper_clearances(spec: ToolSpec) -> dict[str, float]:
    """The smallest distance (m) between the holding gripper (at the grasp, closed) and the
    pressing gripper at the press pose (fingers open and closed) and at the approach via
    point (fingers as the press starts them), over their collision geoms."""
    b = _bench(spec, with_holder=True)
    m, d = b.model, b.data
    press_geoms, hold_geoms = _collision_geoms(m, "press/"), _collision_geoms(m, "hold/")
    _place(b, 1, spec.tool_from_grasp)
    _set_fingers(b, "hold", 0.0, qpos=True)
    start = 1.0 if spec.press_mode == "close" else 0.0
    out: dict[str, float] = {}
    fromto = np.zeros(6)
    for name, pose, openings in (("press", spec.tool_from_press, (start, 1.0 - start)),
                                 ("approach", spec.tool_from_approach, (start,))):
        best = np.inf
        for opening in openings:
            _place(b, 0, pose)
            _set_fingers(b, "press", opening, qpos=True)
            mujoco.mj_forward(m, d)
            for a in press_geoms:
                for g in hold_geoms:
                    best = min(best, float(mujoco.mj_geomDistance(m, d, a, g, 0.2, fromto)))
        out[name] = float(best)
    return out


def _clearance_problems(clearance: dict[str, float]) -> list[str]:
    out = []
    if clearance["press"] < GRIPPER_PRESS_CLEARANCE:
        out.append(
            f"the holding gripper (at the grasp) and the pressing gripper (at the press pose) "
            f"come {_length(max(clearance['press'], 0.0))} apart (the teacher keeps "
            f"{GRIPPER_PRESS_CLEARANCE * 1000:.0f} mm): move grasp.position further from "
            "press.position along the tool (or the press to another side of the button)"
        )
    if clearance["approach"] < GRIPPER_APPROACH_CLEARANCE:
        out.append(
            f"at the approach via point the two grippers come "
            f"{_length(max(clearance['approach'], 0.0))} apart (the teacher keeps "
            f"{GRIPPER_APPROACH_CLEARANCE * 1000:.0f} mm between the arms away from the "
            "press): turn the approach away from the holding hand (press.z_axis, "
            "approach_distance, [approach]) or move grasp.position further from the button"
        )
    return out


def reach_errors(spec: ToolSpec) -> dict[str, tuple[float, float]]:
    """The best IK errors (m, rad) of the tool arm at the use pose (and the via point above
    it) and of the button arm at the press, the approach via point and the via point above
    that, at the seen action point (right tool arm)."""
    from tooluse.sim.ik import reachability
    from tooluse.sim.teacher import seen_action_point, use_poses

    poses = use_poses(spec, seen_action_point(spec, "right"), "right")
    return {
        "use": reachability(None, "right", poses["tool_use"]),
        "above_use": reachability(None, "right", poses["tool_above"]),
        "press": reachability(None, "left", poses["press"]),
        "approach": reachability(None, "left", poses["approach"]),
        "retreat": reachability(None, "left", poses["retreat"]),
    }


_REACH_NAMES = {"use": "the use pose", "above_use": "the via point 10 cm above the use pose",
                "press": "the press pose", "approach": "the approach via point",
                "retreat": "the via point 10 cm above the approach"}


def _reach_problems(spec: ToolSpec, reach: dict[str, tuple[float, float]]) -> list[str]:
    from tooluse.sim.executor import ExecutorOptions

    opt = ExecutorOptions()
    pos_tol, rot_tol = opt.reach_position_tolerance, opt.reach_orientation_tolerance
    out = []
    for what, (dp, dr) in reach.items():
        if dp <= pos_tol and dr <= rot_tol:
            continue
        off = f"{dp * 1000:.0f} mm and {np.degrees(dr):.0f} deg off"
        if what in ("use", "above_use"):
            fix = ("the grasp's orientation (grasp.x_axis, grasp.z_axis) and the tool's "
                   "orientation in use (use.x_axis, use.z_axis) decide how the wrist must turn: "
                   "grasp the tool from another side (e.g. from behind rather than from below) "
                   "or move grasp.position nearer the tip")
            who = f"the tool arm (right) cannot reach {_REACH_NAMES[what]}"
        else:
            fix = ("turn the press's approach (press.z_axis; the pressing hand comes from the "
                   "robot or from above) or move press.position to a side of the button the "
                   "other arm reaches")
            who = f"the button arm (left) cannot reach {_REACH_NAMES[what]}"
        out.append(f"{who} at the seen action point ({off}, limits {pos_tol * 1000:.0f} mm, "
                   f"{np.degrees(rot_tol):.0f} deg): {fix}")
    return out


def render_tool(
    tool: str | ToolSpec, path: str | os.PathLike[str], width: int = 960, height: int = 480
) -> Path:
    """A PNG of the tool held by a gripper at its grasp, with the pressing gripper at the
    press pose (its fingers as before the press), seen from two sides."""
    import imageio.v3 as iio

    spec = resolve_tool(tool)
    if not (16 <= width <= 1280 and 16 <= height <= 960):
        raise ValidationError(f"image size {width}x{height} must be within 16..1280 x 16..960")
    b = _bench(spec, with_holder=True)
    m, d = b.model, b.data
    _place(b, 0, spec.tool_from_press)
    _place(b, 1, spec.tool_from_grasp)
    _set_fingers(b, "press", 1.0 if spec.press_mode == "close" else 0.0, qpos=True)
    _set_fingers(b, "hold", 0.0, qpos=True)
    d.mocap_pos[:] = d.mocap_pos  # the mocap bodies follow at the next forward
    mujoco.mj_forward(m, d)
    centre = d.xipos[m.body("tool/body").id].copy()
    extent = max(0.15, 2.0 * spec.radius_about_button())
    half = width // 2
    images = []
    renderer = mujoco.Renderer(m, height=height, width=half)
    try:
        for azimuth, elevation in ((120.0, -25.0), (-60.0, -35.0)):
            cam = mujoco.MjvCamera()
            cam.lookat[:] = centre
            cam.distance = 2.2 * extent
            cam.azimuth = azimuth
            cam.elevation = elevation
            renderer.update_scene(d, cam)
            images.append(renderer.render().copy())
    finally:
        renderer.close()
    image = np.concatenate(images, axis=1)
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, image, extension=".png")
    return Path(path)


def builtin_checks() -> dict[str, ToolCheck]:
    """:func:`check_tool` of every built-in tool."""
    return {name: check_tool(spec) for name, spec in TOOL_SPECS.items()}


__all__ = [
    "GRASP_SURFACE_DISTANCE",
    "GRIPPER_APPROACH_CLEARANCE",
    "GRIPPER_PRESS_CLEARANCE",
    "PAD_GAP_CLOSED",
    "PAD_GAP_OPEN",
    "PAD_LENGTH",
    "PAD_WIDTH",
    "PAYLOAD",
    "PHASE_TIME",
    "PLAUSIBLE_PART",
    "PRESS_SURFACE_DISTANCE",
    "TIP_SURFACE_DISTANCE",
    "ToolCheck",
    "builtin_checks",
    "check_tool",
    "gripper_clearances",
    "reach_errors",
    "render_tool",
    "size_warnings",
    "surface_distances",
]
