"""The simulated work cell: Baxter, a table, a workpiece with a marker, a tool, cameras.

World frame = Baxter's ``base`` frame (x forward, y left, z up). The table's top plane is
at ``z = SceneOptions.table_top_z`` (default -0.18 m, a typical Baxter table height in the
base frame). The workpiece is a slab on the table whose top face carries the marker; the
site ``"action_point"`` is at the marker's centre with the marker's pose, which is the
action point P given to :func:`build_scene` (z out of the marker).

The tool (a :class:`~tooluse.sim.toolspec.ToolSpec`, built by :mod:`tooluse.sim.tools`;
``Scene.tool_spec`` is the one spec object every part of a run shares) gets a free joint
and is welded to the tool arm's grip site at ``grip_from_tool``; the tool arm's fingers
start closed on it and the scene is settled once (0.3 s) so every episode starts from a
resting, firm grasp.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from tooluse._schema import ARMS, check_arm, other_arm
from tooluse.errors import SimulationError, ValidationError
from tooluse.frames import FloatArray, Pose
from tooluse.sim.robot import (
    ARM_ACTUATORS,
    ARM_BODIES,
    ARM_JOINTS,
    FINGER_ACTUATORS,
    FINGER_JOINTS,
    GRIP_BODY,
    GRIP_SITE,
    GRIPPER_PREFIX,
    NEUTRAL_Q,
    build_robot_spec,
    finger_positions,
    opening_from_fingers,
)

TIMESTEP = 0.002  #: physics step (s): 500 Hz
TOOL_PREFIX = "tool/"
#: Collision groups used in episodes.
GROUPS = (
    "left_arm",
    "right_arm",
    "left_gripper",
    "right_gripper",
    "torso",
    "tool",
    "table",
    "workpiece",
)


@dataclass(frozen=True)
class SceneOptions:
    """Everything about the cell that is not the robot, the tool or P."""

    table_top_z: float = -0.18  #: m, height of the table's top plane in the base frame
    table_center_xy: tuple[float, float] = (0.80, 0.0)  #: m
    table_size_xy: tuple[float, float] = (0.80, 1.40)  #: m (depth along x, width along y)
    workpiece_size_xy: tuple[float, float] = (0.24, 0.24)  #: m
    marker_size: float = 0.10  #: m, side of the square marker
    marker_rgba: tuple[float, float, float, float] = (0.95, 0.95, 0.95, 1.0)
    #: PNG file for the marker's texture (e.g. an ArUco tag); None = plain marker_rgba
    marker_texture: str | None = None
    image_width: int = 640  #: default render size (offscreen buffer)
    image_height: int = 480
    head_camera_fovy: float = 45.0  #: deg (ASUS Xtion Pro Live: 45 deg vertical)
    settle_time: float = 0.3  #: s of physics at build time to close the fingers on the tool
    #: the button arm's initial gripper opening (0 closed .. 1 open); None = from the
    #: tool's press_mode ("close" -> starts open, "open" -> starts closed)
    button_arm_opening: float | None = None


@dataclass(frozen=True)
class SceneNames:
    """Indices into the compiled model that the executor and recorder need."""

    arm_qpos: Mapping[str, FloatArray]  #: (7,) int qpos addresses per arm
    arm_dof: Mapping[str, FloatArray]
    arm_actuators: Mapping[str, FloatArray]  #: (7,) int actuator ids
    finger_qpos: Mapping[str, FloatArray]  #: (2,) int (l, r)
    finger_actuators: Mapping[str, FloatArray]  #: (2,) int
    grip_site: Mapping[str, int]
    action_point_site: int
    head_camera: int
    side_camera: int
    tool_body: int = -1
    tool_tip_site: int = -1
    tool_qpos: int = -1  #: first qpos address of the tool's free joint
    button_qpos: int = -1  #: qpos address of "tool/button" (slide)
    weld: int = -1  #: equality id of the tool weld


@dataclass
class Scene:
    """A compiled scene and its state; :meth:`reset` returns to the settled start."""

    model: mujoco.MjModel
    data: mujoco.MjData
    names: SceneNames
    action_point: Pose
    tool: str | None
    tool_arm: str
    tool_spec: Any | None
    options: SceneOptions
    neutral_q: Mapping[str, FloatArray]
    body_groups: tuple[str | None, ...]  #: collision group per body id
    _initial_state: FloatArray = field(repr=False, default_factory=lambda: np.zeros(0))
    _neutral: dict[str, Pose] = field(repr=False, default_factory=dict)

    @property
    def button_arm(self) -> str:
        return other_arm(self.tool_arm)

    def neutral_pose(self, arm: str) -> Pose:
        """Grip-site pose of ``arm`` at the neutral joint configuration (FK)."""
        return self._neutral[check_arm("arm", arm)]

    def reset(self) -> None:
        """Restore the settled initial state (deterministic)."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_setState(
            self.model, self.data, self._initial_state, mujoco.mjtState.mjSTATE_INTEGRATION
        )
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------ state queries
    def site_pose(self, site: int | str) -> Pose:
        sid = self.model.site(site).id if isinstance(site, str) else site
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[sid])
        return Pose(self.data.site_xpos[sid].copy(), np.roll(quat, -1))

    def body_pose(self, body: int | str) -> Pose:
        bid = self.model.body(body).id if isinstance(body, str) else body
        return Pose(self.data.xpos[bid].copy(), np.roll(self.data.xquat[bid], -1))

    def grip_pose(self, arm: str) -> Pose:
        return self.site_pose(self.names.grip_site[check_arm("arm", arm)])

    def joint_positions(self, arm: str) -> FloatArray:
        return self.data.qpos[self.names.arm_qpos[check_arm("arm", arm)]].copy()

    def gripper_opening(self, arm: str) -> float:
        ql, qr = self.data.qpos[self.names.finger_qpos[check_arm("arm", arm)]]
        return opening_from_fingers(float(ql), float(qr))

    def tool_target_pose(self) -> Pose | None:
        """Where the weld holds the tool: world_from_grip @ grip_from_tool (None: no tool)."""
        if self.tool_spec is None:
            return None
        return self.grip_pose(self.tool_arm) @ self.tool_spec.grip_from_tool

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far (name -> count), empty when clean."""
        out = {}
        for i, w in enumerate(self.data.warning):
            if w.number > 0:
                out[mujoco.mjtWarning(i).name] = int(w.number)
        return out


# --------------------------------------------------------------------- helpers
def _wxyz(quat_xyzw: FloatArray) -> list[float]:
    q = np.asarray(quat_xyzw, dtype=np.float64)
    return [float(q[3]), float(q[0]), float(q[1]), float(q[2])]


def look_at_quaternion(eye: FloatArray, target: FloatArray) -> list[float]:
    """MuJoCo (wxyz) orientation of a camera at ``eye`` looking at ``target``, z world up."""
    forward = np.asarray(target, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    # camera frame: x right, y up, looking along -z
    mat = np.column_stack([right, up, -forward])
    return _wxyz(Rotation.from_matrix(mat).as_quat())


@functools.lru_cache(maxsize=1)
def _neutral_grip_poses() -> dict[str, Pose]:
    model = build_robot_spec().compile()
    data = mujoco.MjData(model)
    for arm in ARMS:
        for joint, q in zip(ARM_JOINTS[arm], NEUTRAL_Q[arm], strict=True):
            data.qpos[model.joint(joint).qposadr[0]] = q
    mujoco.mj_kinematics(model, data)
    out = {}
    for arm in ARMS:
        sid = model.site(GRIP_SITE[arm]).id
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[sid])
        out[arm] = Pose(data.site_xpos[sid].copy(), np.roll(quat, -1))
    return out


def neutral_grip_pose(arm: str) -> Pose:
    """Grip-site pose of ``arm`` at :data:`~tooluse.sim.robot.NEUTRAL_Q` (no scene needed)."""
    return _neutral_grip_poses()[check_arm("arm", arm)]


def _add_environment(spec: mujoco.MjSpec, action_point: Pose, opt: SceneOptions) -> None:
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.noslip_iterations = 0
    spec.visual.global_.offwidth = max(opt.image_width, 1280)
    spec.visual.global_.offheight = max(opt.image_height, 960)
    spec.visual.quality.shadowsize = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.stat.center = [0.5, 0.0, 0.0]
    spec.stat.extent = 1.5
    world = spec.worldbody
    light = world.add_light(name="top_light", pos=[0.6, 0.0, 2.0], dir=[0.0, 0.0, -1.0])
    light.castshadow = False
    light.diffuse = [0.6, 0.6, 0.6]

    spec.add_texture(
        name="floor_tex", type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.35, 0.37, 0.40],
        rgb2=[0.28, 0.30, 0.33], width=256, height=256,
    )
    floor_mat = spec.add_material(name="floor_mat", texrepeat=[6, 6], reflectance=0.0)
    floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor_tex"
    floor_z = opt.table_top_z - 0.74
    world.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3.0, 3.0, 0.05],
        pos=[0.0, 0.0, floor_z], material="floor_mat", contype=1, conaffinity=1,
    )

    # table: collision top + visual legs
    cx, cy = opt.table_center_xy
    sx, sy = opt.table_size_xy
    table = world.add_body(name="table", pos=[cx, cy, opt.table_top_z])
    table.add_geom(
        name="table_top", type=mujoco.mjtGeom.mjGEOM_BOX, size=[sx / 2, sy / 2, 0.02],
        pos=[0.0, 0.0, -0.02], rgba=[0.62, 0.50, 0.36, 1.0], contype=1, conaffinity=1,
    )
    leg_h = (opt.table_top_z - 0.04 - floor_z) / 2
    for ix in (-1, 1):
        for iy in (-1, 1):
            table.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.025, 0.025, leg_h],
                pos=[ix * (sx / 2 - 0.05), iy * (sy / 2 - 0.05), -0.04 - leg_h],
                rgba=[0.4, 0.32, 0.24, 1.0], contype=0, conaffinity=0, group=1,
            )

    # workpiece: a slab from the table top up to P, marker on its top face at P
    p = action_point.position
    thickness = float(p[2] - opt.table_top_z)
    if thickness < 0.002:
        raise ValidationError(
            f"action point z {p[2]:.3f} m must be at least 2 mm above the table top at "
            f"{opt.table_top_z:.3f} m; move P up or lower SceneOptions.table_top_z"
        )
    work = world.add_body(name="workpiece", pos=p.tolist(), quat=_wxyz(action_point.quaternion))
    wx, wy = opt.workpiece_size_xy
    work.add_geom(
        name="workpiece_slab", type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[wx / 2, wy / 2, thickness / 2], pos=[0.0, 0.0, -thickness / 2],
        rgba=[0.55, 0.60, 0.68, 1.0], contype=1, conaffinity=1,
    )
    marker_kw: dict[str, Any] = {"rgba": list(opt.marker_rgba)}
    if opt.marker_texture is not None:
        path = Path(opt.marker_texture)
        if not path.is_file():
            raise ValidationError(
                f"SceneOptions.marker_texture {str(path)!r} does not exist; pass a PNG file"
            )
        spec.add_texture(name="marker_tex", type=mujoco.mjtTexture.mjTEXTURE_2D,
                         file=str(path.resolve()))
        mat = spec.add_material(name="marker_mat", texuniform=False, texrepeat=[1, 1])
        mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "marker_tex"
        marker_kw = {"material": "marker_mat", "rgba": [1.0, 1.0, 1.0, 1.0]}
    else:
        spec.add_material(name="marker_mat", rgba=list(opt.marker_rgba))
        marker_kw = {"material": "marker_mat"}
    half = opt.marker_size / 2
    work.add_geom(
        name="marker", type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, half, 0.0002],
        pos=[0.0, 0.0, 0.0002], contype=0, conaffinity=0, group=1, **marker_kw,
    )
    work.add_site(name="action_point", pos=[0.0, 0.0, 0.0], size=[0.005, 0.005, 0.005],
                  rgba=[0.1, 0.8, 0.1, 1.0], group=4)

    # cameras: the head's Xtion above the display, and a side view
    head_eye = np.array([0.20, 0.0, 0.96])
    head_target = np.array([cx - 0.05, 0.0, opt.table_top_z])
    world.add_camera(name="head_camera", pos=head_eye.tolist(),
                     quat=look_at_quaternion(head_eye, head_target), fovy=opt.head_camera_fovy)
    side_eye = np.array([1.25, -1.25, 0.45])
    side_target = np.array([0.55, 0.0, -0.05])
    world.add_camera(name="side_camera", pos=side_eye.tolist(),
                     quat=look_at_quaternion(side_eye, side_target), fovy=50.0)


def _classify_bodies(model: mujoco.MjModel) -> tuple[str | None, ...]:
    groups: list[str | None] = []
    arm_bodies = {b: f"{arm}_arm" for arm in ARMS for b in ARM_BODIES[arm]}
    for i in range(model.nbody):
        name = model.body(i).name
        group: str | None
        if name in arm_bodies:
            group = arm_bodies[name]
        elif name.startswith(GRIPPER_PREFIX["left"]):
            group = "left_gripper"
        elif name.startswith(GRIPPER_PREFIX["right"]):
            group = "right_gripper"
        elif name.startswith(TOOL_PREFIX):
            group = "tool"
        elif name in ("table", "world"):
            group = "table"  # the floor is a world geom: counted with the table
        elif name.startswith("workpiece"):
            group = "workpiece"
        elif name in ("base", "fixed_base_link", "torso", "head", "screen") or name.startswith(
            "collision_head"
        ) or name.endswith("_arm_mount"):
            group = "torso"
        else:
            group = None
        groups.append(group)
    return tuple(groups)


def _tool_api(tool: Any, tool_arm: str) -> tuple[Any, Callable[..., Any]]:
    """The tool's spec (for the holding arm) and ``add_tool`` from :mod:`tooluse.sim.tools`."""
    try:
        from tooluse.sim import tools
    except ImportError as exc:  # pragma: no cover - depends on the tools module landing
        raise SimulationError(
            "tooluse.sim.tools is not available, so no tool can be added to the scene "
            f"({exc}); build the scene with tool=None or pass tool_spec and tool_adder"
        ) from exc
    return tools.resolve_tool(tool, tool_arm), tools.add_tool


def _default_adder() -> Callable[..., Any]:
    from tooluse.sim.tools import add_tool

    return add_tool


def _spec_type() -> type:
    from tooluse.sim.toolspec import ToolSpec

    return ToolSpec


def build_scene(
    tool: Any | None,
    tool_arm: str = "right",
    action_point: Pose | None = None,
    options: SceneOptions | None = None,
    *,
    tool_spec: Any | None = None,
    tool_adder: Callable[..., Any] | None = None,
    initial_q: Mapping[str, Any] | None = None,
    grasp_offset: Pose | None = None,
) -> Scene:
    """Compose, compile and settle the scene.

    ``tool`` is a :class:`~tooluse.sim.toolspec.ToolSpec` (e.g. from
    :func:`~tooluse.sim.toolspec.load_tool_spec`), the name of a built-in tool
    (``glue-pen``, ``drill``, ``tacker``) or None (robot, table and workpiece only); the
    scene keeps the spec for the holding arm as ``Scene.tool_spec``. ``action_point`` is P
    in the base frame (default: 0.75 m ahead on the table, marker facing up).
    ``tool_spec``/``tool_adder`` replace the spec and :func:`~tooluse.sim.tools.add_tool`
    (for tests with a stand-in tool).

    ``initial_q`` (arm -> 7 joint angles, rad; default :data:`~tooluse.sim.robot.NEUTRAL_Q`)
    is where the arms start (a human teacher's start pose); ``Scene.neutral_q`` and
    :meth:`Scene.neutral_pose` stay the neutral ones. ``grasp_offset`` (default None: the
    spec's grasp) is how the held tool sits in the gripper relative to the spec's grasp,
    in the grip-site frame: the tool is held at ``grasp_offset @ grip_from_tool``, and
    ``Scene.tool_spec`` is the spec with that grasp (the weld, the collision model and the
    executor's payload follow it).
    """
    opt = options or SceneOptions()
    check_arm("tool_arm", tool_arm)
    if action_point is None:
        action_point = Pose(np.array([0.75, 0.0, opt.table_top_z + 0.03]),
                            np.array([0.0, 0.0, 0.0, 1.0]))
    if not isinstance(action_point, Pose):
        raise ValidationError(f"action_point must be a tooluse.frames.Pose, got {action_point!r}")
    if tool is not None and not isinstance(tool, str):
        if tool_spec is None:
            tool_spec = _tool_api(tool, tool_arm)[0]
        tool = str(tool.name)
    elif tool is not None and tool_spec is None:
        tool_spec = _tool_api(tool, tool_arm)[0]

    if grasp_offset is not None and tool_spec is not None:
        if not isinstance(grasp_offset, Pose):
            raise ValidationError(
                f"grasp_offset must be a tooluse.frames.Pose or None, got {grasp_offset!r}")
        import dataclasses

        tool_spec = dataclasses.replace(tool_spec,
                                        grip_from_tool=grasp_offset @ tool_spec.grip_from_tool)
    start_q = {arm: np.asarray(NEUTRAL_Q[arm], dtype=np.float64) for arm in ARMS}
    if initial_q is not None:
        for arm in ARMS:
            q = np.asarray(initial_q.get(arm, NEUTRAL_Q[arm]), dtype=np.float64)
            if q.shape != (7,) or not np.all(np.isfinite(q)):
                raise ValidationError(
                    f"initial_q[{arm!r}] must be 7 finite joint angles (rad), got {q!r}")
            start_q[arm] = q

    spec = build_robot_spec()
    _add_environment(spec, action_point, opt)
    neutral = {arm: neutral_grip_pose(arm) for arm in ARMS}

    if tool is not None:
        assert tool_spec is not None
        adder = tool_adder if tool_adder is not None else _default_adder()
        world_from_tool = neutral[tool_arm] @ tool_spec.grip_from_tool
        # the spec itself goes to the adder (a stand-in spec: its name, as before)
        adder(spec, spec.worldbody,
                   tool_spec if isinstance(tool_spec, _spec_type()) else tool,
                   world_from_tool, prefix=TOOL_PREFIX, freejoint=True)
        g = tool_spec.grip_from_tool
        # weld: body1 = grip body, body2 = tool; relpose = body1_from_body2 = grip_from_tool
        spec.add_equality(
            name="tool_weld", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
            name1=GRIP_BODY[tool_arm], name2=f"{TOOL_PREFIX}body",
            data=[0.0, 0.0, 0.0, *g.position.tolist(), *_wxyz(g.quaternion), 1.0, 0.0],
            solref=[0.004, 1.0], solimp=[0.99, 0.999, 0.001, 0.5, 2.0],
        )
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SimulationError(f"the scene for tool {tool!r} does not compile: {exc}") from exc
    data = mujoco.MjData(model)

    names = _scene_names(model, tool is not None)
    for arm in ARMS:
        data.qpos[names.arm_qpos[arm]] = NEUTRAL_Q[arm] if initial_q is None else start_q[arm]
        data.ctrl[names.arm_actuators[arm]] = (NEUTRAL_Q[arm] if initial_q is None
                                               else start_q[arm])
    # fingers: tool arm closes on the handle; the button arm opens or closes per press mode
    button_opening = opt.button_arm_opening
    if button_opening is None:
        mode = getattr(tool_spec, "press_mode", "close") if tool_spec is not None else "close"
        button_opening = 1.0 if mode == "close" else 0.0
    openings = {tool_arm: 0.0 if tool is not None else 1.0, other_arm(tool_arm): button_opening}
    for arm in ARMS:
        start = finger_positions(1.0 if arm == tool_arm and tool is not None else openings[arm])
        data.qpos[names.finger_qpos[arm]] = start
        data.ctrl[names.finger_actuators[arm]] = finger_positions(openings[arm])
    mujoco.mj_kinematics(model, data)
    if tool_spec is not None and tool is not None:
        sid = names.grip_site[tool_arm]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[sid])
        world_from_tool = Pose(data.site_xpos[sid].copy(), np.roll(quat, -1)) @ (
            tool_spec.grip_from_tool
        )
        data.qpos[names.tool_qpos:names.tool_qpos + 3] = world_from_tool.position
        data.qpos[names.tool_qpos + 3:names.tool_qpos + 7] = _wxyz(world_from_tool.quaternion)
    mujoco.mj_forward(model, data)
    for _ in range(round(opt.settle_time / TIMESTEP)):
        mujoco.mj_step(model, data)
    data.time = 0.0
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)

    scene = Scene(
        model=model, data=data, names=names, action_point=action_point, tool=tool,
        tool_arm=tool_arm, tool_spec=tool_spec, options=opt,
        neutral_q={arm: NEUTRAL_Q[arm] for arm in ARMS}, body_groups=_classify_bodies(model),
        _initial_state=state, _neutral=neutral,
    )
    scene.reset()
    return scene


def _scene_names(model: mujoco.MjModel, with_tool: bool) -> SceneNames:
    def qadr(joint: str) -> int:
        return int(model.joint(joint).qposadr[0])

    kw: dict[str, Any] = {}
    if with_tool:
        try:
            tool_body = model.body(f"{TOOL_PREFIX}body").id
            kw = {
                "tool_body": tool_body,
                "tool_tip_site": model.site(f"{TOOL_PREFIX}tip").id,
                "tool_qpos": int(model.jnt_qposadr[model.body_jntadr[tool_body]]),
                "button_qpos": qadr(f"{TOOL_PREFIX}button"),
                "weld": model.equality("tool_weld").id,
            }
        except KeyError as exc:
            raise SimulationError(
                f"the tool model lacks {exc}; add_tool must create body 'tool/body' with a "
                "free joint, site 'tool/tip' and slide joint 'tool/button'"
            ) from exc
    return SceneNames(
        arm_qpos={a: np.array([qadr(j) for j in ARM_JOINTS[a]]) for a in ARMS},
        arm_dof={a: np.array([model.joint(j).dofadr[0] for j in ARM_JOINTS[a]]) for a in ARMS},
        arm_actuators={a: np.array([model.actuator(n).id for n in ARM_ACTUATORS[a]])
                       for a in ARMS},
        finger_qpos={a: np.array([qadr(j) for j in FINGER_JOINTS[a]]) for a in ARMS},
        finger_actuators={a: np.array([model.actuator(n).id for n in FINGER_ACTUATORS[a]])
                          for a in ARMS},
        grip_site={a: model.site(GRIP_SITE[a]).id for a in ARMS},
        action_point_site=model.site("action_point").id,
        head_camera=model.camera("head_camera").id,
        side_camera=model.camera("side_camera").id,
        **kw,
    )


__all__ = [
    "GROUPS",
    "TIMESTEP",
    "TOOL_PREFIX",
    "Scene",
    "SceneNames",
    "SceneOptions",
    "build_scene",
    "look_at_quaternion",
    "neutral_grip_pose",
]
