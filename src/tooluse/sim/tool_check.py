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
from tooluse.sim.toolspec import ToolSpec

#: s of physics for each phase of the press check (approach, press, release)
PHASE_TIME = 0.6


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

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "mass": self.mass, "radius": self.radius,
                "tip_tilt": self.tip_tilt, "max_travel": self.max_travel,
                "final_travel": self.final_travel, "approach_contacts": self.approach_contacts,
                "ok": self.ok, "problems": list(self.problems)}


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
            f"(release_threshold {spec.release_threshold * 1000:.1f} mm)"
        )
    if contacts:
        problems.append(
            f"the pressing gripper touches the tool on its way in ({contacts} contacts): "
            "change the approach (press.z_axis, approach_distance) or the press pose"
        )
    return ToolCheck(spec.name, mass, spec.radius_about_button(), tilt, pressed, final,
                     contacts, tuple(problems))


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


__all__ = ["PHASE_TIME", "ToolCheck", "builtin_checks", "check_tool", "render_tool"]
