"""The three hand tools as MuJoCo bodies built in code: hot-glue pen, electric drill, tacker.

Every tool is made of primitive geoms (boxes and cylinders) with realistic dimensions and
masses (see ``docs/tools.md``), and carries

* a site ``tool/grasp``: where the holding gripper's grip site sits when it holds the tool
  (its frame is the grip-site frame at the grasp);
* a site ``tool/tip``: the working tip, its z axis pointing out of the tip (the working
  direction: glue nozzle, drill bit, tacker nose);
* a button on a spring-loaded slide joint ``tool/button`` (0 at rest, positive when pushed
  in, limited to ``button_travel``) with a site ``tool/button`` on its outer face.

Gripper-frame convention (the Rethink electric gripper's ``grip_site``): z points out of the
palm along the fingers (the approach direction), the fingers close and open along x.

A press registers when the joint travel passes ``press_threshold``; the button counts as
released again below ``release_threshold``. The slide joint only moves along its axis, so a
finger brushing the cap from the side pushes against the (held) tool instead of pressing.

Poses in :class:`ToolSpec` are given for the default set-up (the *right* arm holds the tool,
the left presses). :func:`tool_spec` mirrors them through the action point's x-z plane for a
left tool arm; the tools themselves are symmetric about their own x-z plane.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from tooluse._schema import TOOLS, check_arm
from tooluse.errors import ValidationError
from tooluse.frames import FloatArray, Pose

PressMode = Literal["close", "open"]

#: Distance (m) of the approach via point from the press pose, backed off along the button
#: arm's approach axis (the grip site's -z), on the button's pressing side.
APPROACH_DISTANCE = 0.08

#: Contact bits of every tool geom (MuJoCo contype/conaffinity): collide with everything.
TOOL_CONTYPE = 1
TOOL_CONAFFINITY = 1

#: Added inertia (kg) of the button's slide joint and the time constant (s) of its travel
#: stops: they keep the stops stiff for a cap of a few grams under a 20 N finger.
BUTTON_ARMATURE = 0.01
BUTTON_LIMIT_TIMECONST = 0.004

# rotations as MuJoCo wxyz quaternions for the common cases
_Z_TO_X = (np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0)  # +90 deg about y: a cylinder along x
_IDENTITY_WXYZ = (1.0, 0.0, 0.0, 0.0)


def _wxyz(xyzw: Sequence[float] | FloatArray) -> list[float]:
    x, y, z, w = (float(v) for v in xyzw)
    return [w, x, y, z]


def _frame(columns: Sequence[Sequence[float] | FloatArray], position: Sequence[float]) -> Pose:
    """A pose whose rotation has the given x, y, z axes (columns) in the parent frame."""
    m = np.column_stack([np.asarray(c, dtype=np.float64) for c in columns])
    return Pose(np.asarray(position, dtype=np.float64), Rotation.from_matrix(m).as_quat())


@dataclass(frozen=True)
class GeomPart:
    """One primitive of a tool: a box (half sizes) or a cylinder (radius, half length)."""

    name: str
    kind: Literal["box", "cylinder"]
    size: tuple[float, ...]
    position: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    mass: float
    rgba: tuple[float, float, float, float]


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


@dataclass(frozen=True)
class ToolSpec:
    """Geometry, mass and use of one tool (poses for the right arm holding the tool)."""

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

    @property
    def tool_from_grasp(self) -> Pose:
        return self.grip_from_tool.inverse()

    @property
    def press_direction(self) -> FloatArray:
        """Unit vector (tool frame) along which the button is pushed in."""
        return -np.asarray(self.button.normal, dtype=np.float64)


# --------------------------------------------------------------------------- geometry
_GREY = (0.35, 0.35, 0.38, 1.0)
_DARK = (0.12, 0.12, 0.14, 1.0)
_RED = (0.80, 0.15, 0.10, 1.0)
_METAL = (0.70, 0.70, 0.72, 1.0)
_BLUE = (0.10, 0.30, 0.70, 1.0)
_YELLOW = (0.95, 0.75, 0.10, 1.0)


def _glue_pen() -> ToolSpec:
    # tool frame: x along the barrel towards the nozzle, z out of the button side, origin on
    # the barrel axis where the holding gripper grasps it (near the rear end)
    r = 0.012
    button_x = 0.100  # where the index finger rests, 10 cm ahead of the grasp
    parts = (
        GeomPart("barrel", "cylinder", (r, 0.0775), (0.0525, 0.0, 0.0), _Z_TO_X, 0.073, _BLUE),
        GeomPart("rear_cap", "cylinder", (0.008, 0.005), (-0.030, 0.0, 0.0), _Z_TO_X, 0.005,
                 _DARK),
        GeomPart("nozzle", "cylinder", (0.007, 0.0125), (0.1425, 0.0, 0.0), _Z_TO_X, 0.012,
                 _METAL),
        GeomPart("nozzle_tip", "cylinder", (0.0025, 0.010), (0.165, 0.0, 0.0), _Z_TO_X, 0.006,
                 _METAL),
    )
    button = ButtonSpec(
        rest_position=(button_x, 0.0, r + 0.008 - 0.005),  # protrudes 8 mm above the barrel
        normal=(0.0, 0.0, 1.0),
        tangent=(1.0, 0.0, 0.0),
        half_size=(0.008, 0.005, 0.005),
        mass=0.004,
        stiffness=300.0,
        damping=1.0,
        springref=0.0,
    )
    # holding gripper: approach along the barrel (+x), fingers on the barrel's flanks (y)
    tool_from_grasp = _frame([(0, 1, 0), (0, 0, 1), (1, 0, 0)], (0.0, 0.0, 0.0))
    tip = _frame([(0, 0, -1), (0, 1, 0), (1, 0, 0)], (0.175, 0.0, 0.0))
    # button arm: fingers close along the button axis (z); the jaws come across the barrel
    # from +y, tilted 30 deg towards the nozzle (from above when the pen points down);
    # grip site midway between the cap top (z = r + 8 mm) and the barrel's underside (-r),
    # so the open jaws clear both by the same margin
    tilt = np.deg2rad(30.0)
    approach_axis = np.array([np.sin(tilt), np.cos(tilt), 0.0])
    finger_axis = np.array([0.0, 0.0, -1.0])
    press = _frame([finger_axis, np.cross(approach_axis, finger_axis), approach_axis],
                   (button_x, 0.0, 0.5 * (0.008)))
    # in use: pointing down (x = -z of P), the button facing the robot (z = -x of P), so
    # the button arm comes in from its own side (along -y of P), clear of the tool arm
    use = _frame([(0, 0, -1), (0, -1, 0), (-1, 0, 0)], (0.0, 0.0, 0.0))
    return _finish("glue-pen", parts, button, "close", tool_from_grasp, tip, press, use,
                   hover=0.02, length=0.210, travel=0.006, threshold=0.004, release=0.0015)


def _drill() -> ToolSpec:
    # tool frame: x towards the chuck, z up (handle below), origin on the housing axis above
    # the handle
    parts = (
        GeomPart("housing", "cylinder", (0.032, 0.095), (0.005, 0.0, 0.0), _Z_TO_X, 0.45,
                 _YELLOW),
        GeomPart("chuck", "cylinder", (0.020, 0.025), (0.125, 0.0, 0.0), _Z_TO_X, 0.12, _DARK),
        GeomPart("bit", "cylinder", (0.004, 0.030), (0.180, 0.0, 0.0), _Z_TO_X, 0.02, _METAL),
        GeomPart("handle", "box", (0.018, 0.017, 0.070), (0.0, 0.0, -0.095), _IDENTITY_WXYZ,
                 0.20, _DARK),
        GeomPart("battery", "box", (0.055, 0.040, 0.025), (0.005, 0.0, -0.190), _IDENTITY_WXYZ,
                 0.40, _DARK),
    )
    button = ButtonSpec(  # trigger on the handle's front face, just below the housing
        rest_position=(0.018 + 0.007 - 0.007, 0.0, -0.050),  # protrudes 7 mm
        normal=(1.0, 0.0, 0.0),
        tangent=(0.0, 0.0, 1.0),
        half_size=(0.012, 0.007, 0.007),
        mass=0.010,
        stiffness=300.0,
        damping=1.0,
        springref=0.0,
    )
    # holding gripper: around the lower handle from behind (+x), fingers on its sides (y)
    tool_from_grasp = _frame([(0, 1, 0), (0, 0, 1), (1, 0, 0)], (0.0, 0.0, -0.125))
    tip = _frame([(0, 0, -1), (0, 1, 0), (1, 0, 0)], (0.210, 0.0, 0.0))
    # button arm: jaws across the handle front to back (x), approach from the side (-y);
    # grip site at trigger height midway between the trigger face (x = 25 mm) and the
    # handle's back (x = -18 mm)
    press = _frame([(-1, 0, 0), (0, 0, -1), (0, -1, 0)], (0.5 * (0.025 - 0.018), 0.0, -0.050))
    # in use: pointing down (x = -z of P), handle towards the tool arm (z = +y of P): the
    # button arm comes in from the robot (along +x of P) to the trigger
    use = _frame([(0, 0, -1), (-1, 0, 0), (0, 1, 0)], (0.0, 0.0, 0.0))
    return _finish("drill", parts, button, "close", tool_from_grasp, tip, press, use,
                   hover=0.02, length=0.300, travel=0.006, threshold=0.004, release=0.0015)


def _tacker() -> ToolSpec:
    # tool frame: x towards the head (nose), z up; the handle on top, the staple magazine
    # at the bottom, a hand hole between them with the trigger under the handle
    parts = (
        GeomPart("head", "box", (0.025, 0.020, 0.070), (0.070, 0.0, -0.065), _IDENTITY_WXYZ,
                 0.25, _RED),
        GeomPart("handle", "box", (0.075, 0.016, 0.016), (-0.020, 0.0, -0.005), _IDENTITY_WXYZ,
                 0.12, _DARK),
        GeomPart("magazine", "box", (0.070, 0.015, 0.015), (0.000, 0.0, -0.120), _IDENTITY_WXYZ,
                 0.15, _METAL),
        GeomPart("rear_post", "box", (0.015, 0.015, 0.050), (-0.080, 0.0, -0.060),
                 _IDENTITY_WXYZ, 0.07, _DARK),
    )
    button = ButtonSpec(  # trigger hanging 9 mm below the handle, pushed up into it
        rest_position=(0.020, 0.0, -0.021 - 0.009 + 0.006),
        normal=(0.0, 0.0, -1.0),
        tangent=(1.0, 0.0, 0.0),
        half_size=(0.015, 0.008, 0.006),
        mass=0.010,
        stiffness=300.0,
        damping=1.0,
        springref=0.0,
    )
    # holding gripper: from above around the rear of the handle, fingers on its sides (y)
    tool_from_grasp = _frame([(0, 1, 0), (1, 0, 0), (0, 0, -1)], (-0.050, 0.0, -0.005))
    tip = _frame([(1, 0, 0), (0, -1, 0), (0, 0, -1)], (0.070, 0.0, -0.135))
    # button arm: closed jaws inserted into the hand hole from the side (-y), fingers along z;
    # the grip site sits nearer the trigger (upper finger) than the magazine (lower finger),
    # so the upper finger travels the full stroke before the lower one meets the magazine
    hole_top = -0.021 - 0.009  # trigger underside at rest
    hole_bottom = -0.105  # magazine top
    travel = 0.006
    d_trigger = (hole_top - hole_bottom - travel - 0.002) / 2.0
    press = _frame([(0, 0, 1), (-1, 0, 0), (0, -1, 0)], (0.020, 0.0, hole_top - d_trigger))
    # in use: upright (z = z of P), nose towards the button arm (x = +y of P): the button
    # arm comes in from the robot (along +x of P) through the hand hole
    use = _frame([(0, 1, 0), (-1, 0, 0), (0, 0, 1)], (0.0, 0.0, 0.0))
    return _finish("tacker", parts, button, "open", tool_from_grasp, tip, press, use,
                   hover=0.01, length=0.190, travel=travel, threshold=0.004, release=0.0015)


def _finish(
    name: str,
    parts: tuple[GeomPart, ...],
    button: ButtonSpec,
    press_mode: PressMode,
    tool_from_grasp: Pose,
    tool_from_tip: Pose,
    tool_from_press: Pose,
    action_from_tool_rot: Pose,
    *,
    hover: float,
    length: float,
    travel: float,
    threshold: float,
    release: float,
) -> ToolSpec:
    back = Pose(np.array([0.0, 0.0, -APPROACH_DISTANCE]), np.array([0.0, 0.0, 0.0, 1.0]))
    tool_from_approach = tool_from_press @ back
    # in use (right tool arm): tip ``hover`` above P, pointing along -z of P
    tip_in_action = action_from_tool_rot.apply(tool_from_tip.position.copy())
    action_from_tool = Pose(
        np.array([0.0, 0.0, hover]) - tip_in_action, action_from_tool_rot.quaternion
    )
    mass = sum(p.mass for p in parts) + button.mass
    return ToolSpec(
        name=name,
        mass=float(mass),
        length=length,
        press_mode=press_mode,
        grip_from_tool=tool_from_grasp.inverse(),
        tool_from_tip=tool_from_tip,
        tool_from_press=tool_from_press,
        tool_from_approach=tool_from_approach,
        action_from_tool=action_from_tool,
        hover_height=hover,
        button_travel=travel,
        press_threshold=threshold,
        release_threshold=release,
        parts=parts,
        button=button,
    )


TOOL_SPECS: dict[str, ToolSpec] = {"glue-pen": _glue_pen(), "drill": _drill(), "tacker": _tacker()}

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


def tool_spec(tool: str, tool_arm: str = "right") -> ToolSpec:
    """The spec of ``tool`` for the given holding arm.

    For ``tool_arm="left"`` the tool in use, the press pose and the approach are mirrored
    (the button then faces the right arm, which still approaches along +x of P); the grasp
    is unchanged (the gripper is symmetric).
    """
    if tool not in TOOL_SPECS:
        raise ValidationError(f"tool must be one of {list(TOOLS)}, got {tool!r}")
    spec = TOOL_SPECS[tool]
    if check_arm("tool_arm", tool_arm) == "right":
        return spec
    return replace(
        spec,
        tool_from_press=mirror_pose(spec.tool_from_press, gripper=True),
        tool_from_approach=mirror_pose(spec.tool_from_approach, gripper=True),
        action_from_tool=mirror_pose(spec.action_from_tool),
    )


# --------------------------------------------------------------------------- building
@dataclass(frozen=True)
class ToolNames:
    """Names of the tool's elements in the compiled model."""

    body: str
    button_body: str
    button_joint: str
    button_site: str
    tip_site: str
    grasp_site: str
    geoms: tuple[str, ...]
    button_geom: str
    freejoint: str | None


def add_tool(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody,
    tool: str,
    pose: Pose,
    prefix: str = "tool/",
    freejoint: bool = False,
) -> ToolNames:
    """Add ``tool`` as a child body of ``parent`` at ``pose`` (``parent_from_tool``).

    ``spec`` is the MjSpec being built (the tool adds no assets, so it is only used to
    check that the names are free). The tool body has no joint unless ``freejoint=True``
    (the scene welds it to the holding gripper's grip site).
    """
    if tool not in TOOL_SPECS:
        raise ValidationError(f"tool must be one of {list(TOOLS)}, got {tool!r}")
    if not isinstance(pose, Pose):
        raise ValidationError(f"pose must be a tooluse.frames.Pose, got {type(pose).__name__}")
    ts = TOOL_SPECS[tool]
    body_name = f"{prefix}body"
    for existing in spec.bodies:
        if existing.name == body_name:
            raise ValidationError(
                f"the model already has a body {body_name!r}; pass another prefix to add_tool"
            )
    body = parent.add_body(name=body_name, pos=pose.position.tolist(),
                           quat=_wxyz(pose.quaternion))
    free_name = None
    if freejoint:
        free_name = f"{prefix}free"
        body.add_freejoint(name=free_name)
    geoms = []
    for part in ts.parts:
        gtype = mujoco.mjtGeom.mjGEOM_BOX if part.kind == "box" else mujoco.mjtGeom.mjGEOM_CYLINDER
        size = list(part.size) + [0.0] * (3 - len(part.size))
        g = body.add_geom(
            name=f"{prefix}{part.name}",
            type=gtype,
            size=size,
            pos=list(part.position),
            quat=list(part.quat_wxyz),
            mass=part.mass,
            rgba=list(part.rgba),
            contype=TOOL_CONTYPE,
            conaffinity=TOOL_CONAFFINITY,
        )
        geoms.append(g.name)
    tip = ts.tool_from_tip
    body.add_site(name=f"{prefix}tip", pos=tip.position.tolist(), quat=_wxyz(tip.quaternion),
                  size=[0.003, 0.003, 0.003], rgba=[0.0, 1.0, 0.0, 1.0])
    grasp = ts.tool_from_grasp
    body.add_site(name=f"{prefix}grasp", pos=grasp.position.tolist(),
                  quat=_wxyz(grasp.quaternion), size=[0.004, 0.004, 0.004],
                  rgba=[1.0, 0.0, 1.0, 0.5])
    b = ts.button
    normal = np.asarray(b.normal, dtype=np.float64)
    tangent = np.asarray(b.tangent, dtype=np.float64)
    frame = _frame([tangent, np.cross(normal, tangent), normal], b.rest_position)
    cap = body.add_body(name=f"{prefix}button_cap", pos=frame.position.tolist(),
                        quat=_wxyz(frame.quaternion))
    cap.add_joint(
        name=f"{prefix}button",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0.0, 0.0, -1.0],  # positive travel = pushed in
        range=[0.0, ts.button_travel],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        stiffness=b.stiffness,
        damping=b.damping,
        springref=b.springref,
        armature=BUTTON_ARMATURE,
        solref_limit=[BUTTON_LIMIT_TIMECONST, 1.0],
    )
    cap.gravcomp = 1.0  # the real spring's preload holds the cap at its stop in any pose
    # the cap sits partly inside the tool's shell: never collide the two
    spec.add_exclude(bodyname1=body_name, bodyname2=f"{prefix}button_cap")
    cap_geom = cap.add_geom(
        name=f"{prefix}button_cap",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(b.half_size),
        mass=b.mass,
        rgba=[0.9, 0.9, 0.1, 1.0] if tool != "drill" else [0.9, 0.1, 0.1, 1.0],
        contype=TOOL_CONTYPE,
        conaffinity=TOOL_CONAFFINITY,
    )
    cap.add_site(name=f"{prefix}button", pos=[0.0, 0.0, b.half_size[2]],
                 size=[0.002, 0.002, 0.002], rgba=[1.0, 0.0, 0.0, 1.0])
    return ToolNames(
        body=body_name,
        button_body=f"{prefix}button_cap",
        button_joint=f"{prefix}button",
        button_site=f"{prefix}button",
        tip_site=f"{prefix}tip",
        grasp_site=f"{prefix}grasp",
        geoms=tuple(geoms),
        button_geom=cap_geom.name,
        freejoint=free_name,
    )


def button_travel(model: mujoco.MjModel, data: mujoco.MjData, names: ToolNames) -> float:
    """Current travel (m) of the tool's button: 0 at rest, positive when pushed in."""
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, names.button_joint)
    return float(data.qpos[model.jnt_qposadr[jid]])


def is_pressed(travel: float, tool: str) -> bool:
    return travel >= TOOL_SPECS[tool].press_threshold


__all__ = [
    "APPROACH_DISTANCE",
    "TOOL_SPECS",
    "ButtonSpec",
    "GeomPart",
    "ToolNames",
    "ToolSpec",
    "add_tool",
    "button_travel",
    "is_pressed",
    "mirror_pose",
    "tool_spec",
]
