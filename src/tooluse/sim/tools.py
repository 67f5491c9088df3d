"""The simulated hand tools as MuJoCo bodies, built from :class:`ToolSpec` data.

A tool is data (:mod:`tooluse.sim.toolspec`): a spec file describes its geometry, masses,
tip, grasp, button and use. The three built-in tools (hot-glue pen, electric drill,
tacker) are such files shipped with the package (``tooluse/sim/tool_specs/*.toml``, see
``docs/tools.md``); :func:`resolve_tool` turns a name or a spec into the one object that a
scene, the teacher and the monitor then share. :func:`add_tool` adds the tool to an MjSpec.

The body carries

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
the left presses). :meth:`ToolSpec.for_arm` mirrors them through the action point's x-z
plane for a left tool arm; the tools themselves are symmetric about their own x-z plane.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from tooluse._schema import TOOLS, check_arm
from tooluse.errors import ValidationError
from tooluse.frames import Pose
from tooluse.sim.toolspec import (
    APPROACH_DISTANCE,
    ButtonSpec,
    GeomPart,
    Inertial,
    PressMode,
    ToolSpec,
    load_tool_spec,
    mirror_pose,
    same_tool,
)

#: Contact bits of every tool geom (MuJoCo contype/conaffinity): collide with everything.
TOOL_CONTYPE = 1
TOOL_CONAFFINITY = 1

#: Added inertia (kg) of the button's slide joint and the time constant (s) of its travel
#: stops: they keep the stops stiff for a cap of a few grams under a 20 N finger.
BUTTON_ARMATURE = 0.01
BUTTON_LIMIT_TIMECONST = 0.004

#: Folder of the built-in tools' spec files.
BUILTIN_DIR = Path(__file__).with_name("tool_specs")


def _wxyz(xyzw: object) -> list[float]:
    x, y, z, w = (float(v) for v in xyzw)  # type: ignore[attr-defined]
    return [w, x, y, z]


def _frame(columns: object, position: object) -> Pose:
    """A pose whose rotation has the given x, y, z axes (columns) in the parent frame."""
    from scipy.spatial.transform import Rotation

    m = np.column_stack([np.asarray(c, dtype=np.float64) for c in columns])  # type: ignore[attr-defined]
    return Pose(np.asarray(position, dtype=np.float64), Rotation.from_matrix(m).as_quat())


def _load_builtins() -> dict[str, ToolSpec]:
    out = {}
    for name in TOOLS:
        spec = load_tool_spec(BUILTIN_DIR / f"{name}.toml")
        if spec.name != name:  # pragma: no cover - a packaging mistake
            raise ValidationError(f"built-in spec {name}.toml names the tool {spec.name!r}")
        out[name] = spec
    return out


#: The built-in tools' specs (right tool arm), read once from their spec files.
TOOL_SPECS: dict[str, ToolSpec] = _load_builtins()
_LEFT: dict[str, ToolSpec] = {}


def unknown_tool_message(tool: object) -> str:
    return (
        f"tool must be one of {list(TOOLS)} (the built-in tools) or a ToolSpec, got {tool!r}: "
        "the simulator needs a spec for any other tool; describe it in a tool spec file "
        "(docs/tools.md) and pass it with --tool-spec FILE, or load it with "
        "tooluse.sim.toolspec.load_tool_spec"
    )


def resolve_tool(tool: str | ToolSpec, tool_arm: str = "right") -> ToolSpec:
    """The one :class:`ToolSpec` of ``tool`` (a built-in name or a spec) for the holding
    arm ``tool_arm``; a spec passed in is returned as is when it is already for that arm."""
    check_arm("tool_arm", tool_arm)
    if isinstance(tool, ToolSpec):
        return tool.for_arm(tool_arm)
    if not isinstance(tool, str) or tool not in TOOL_SPECS:
        raise ValidationError(unknown_tool_message(tool))
    if tool_arm == "right":
        return TOOL_SPECS[tool]
    if tool not in _LEFT:  # mirrored once per process, so every caller shares one object
        _LEFT[tool] = TOOL_SPECS[tool].for_arm("left")
    return _LEFT[tool]


def check_not_builtin(spec: ToolSpec, what: str = "the tool spec") -> ToolSpec:
    """``spec``, unless it is named like a built-in tool but describes another one (it
    would silently stand in for the built-in tool): then a ValidationError. A copy of the
    built-in spec is accepted, and so is a spec that says ``shadows_builtin = true`` (the
    models and plans made with it record its digest, so ``sim run`` does not take the
    built-in tool for it)."""
    if not isinstance(spec, ToolSpec):
        raise ValidationError(f"{what} must be a tool spec (load_tool_spec), got "
                              f"{type(spec).__name__}")
    builtin = TOOL_SPECS.get(spec.name)
    if (builtin is not None and not spec.shadows_builtin
            and not same_tool(builtin.for_arm(spec.arm), spec)):
        raise ValidationError(
            f"{what} {spec.source or ''} names its tool {spec.name!r}, the name of a built-in "
            f"tool, but describes another one; give it its own name (name = ... in the spec "
            "file), or say shadows_builtin = true in it to stand in for the built-in tool"
        )
    return spec


def builtin_spec_text(name: str) -> str:
    """The spec file of the built-in tool ``name`` as shipped (TOML, with its comments)."""
    if not isinstance(name, str) or name not in TOOL_SPECS:
        raise ValidationError(
            f"{seen_name(name)} is not a built-in tool; the built-in tools are {list(TOOLS)} "
            "(tooluse sim tool list)"
        )
    return (BUILTIN_DIR / f"{name}.toml").read_text(encoding="utf-8")


def seen_name(name: object) -> str:
    return repr(name[:64]) if isinstance(name, str) else type(name).__name__


#: The head of a spec written by :func:`new_spec_text` (``tooluse sim tool new``).
_NEW_HEAD = """\
# Tool spec of {name!r}, started from the built-in {like!r} (tooluse sim tool new).
# Every number is SI (m, kg, N/m); sizes are half sizes (a box) or radius and half length
# (a cylinder, a capsule): 20 mm across is 0.010. docs/tools.md lists every field.
# Design checklist (tooluse sim tool check FILE checks each one):
#   1. parts: the collision shape, measured; mass in kg (Baxter carries 2.2 kg at most)
#   2. grasp: the grip site on the part the hand holds (closed pads 14 mm apart)
#   3. button: where a finger pushes, normal pointing out; travel > press > release
#   4. press: the pressing hand's grip site, fingers across the button (open pads 79 mm
#      apart), far enough from the grasp that the two grippers keep 10 mm at the press
#   5. use: the tip's z axis pointing down P's -z, hover_height above P
#   6. tooluse sim tool check FILE, then tooluse sim teach --tool-spec FILE -o demo.parquet
# ---------------------------------------------------------------------------------------
"""


def new_spec_text(name: str, like: str = "drill") -> str:
    """A commented starting point for a spec of the tool ``name``: the built-in ``like``'s
    spec under the new name (it validates as it is; edit it to describe your tool)."""
    import tomllib

    from tooluse._schema import check_tool as check_slug
    from tooluse.sim.toolspec import parse_tool_spec

    check_slug("the new tool's name", name)
    if name in TOOL_SPECS:
        raise ValidationError(
            f"{name!r} is a built-in tool's name; give the new tool its own name (to change "
            f"the built-in one, tooluse sim tool show {name} -o FILE and say "
            "shadows_builtin = true in it)"
        )
    base = builtin_spec_text(like)
    out, done = [], False
    for line in base.splitlines():
        stripped = line.lstrip()
        if not done and stripped.startswith("["):
            done = True
        if not done and stripped.startswith("name ="):
            line = f'name = "{name}"'
        elif not done and stripped.startswith("description ="):
            line = f'description = "{name} (started from the built-in {like}; describe it)"'
        out.append(line)
    text = _NEW_HEAD.format(name=name, like=like) + "\n".join(out) + "\n"
    parse_tool_spec(tomllib.loads(text), f"(new spec of {name!r})")  # it validates
    return text


def tool_spec(tool: str | ToolSpec, tool_arm: str = "right") -> ToolSpec:
    """The spec of ``tool`` for the given holding arm (see :func:`resolve_tool`).

    For ``tool_arm="left"`` the tool in use, the press pose and the approach are mirrored
    (the button then faces the right arm, which still approaches along +x of P); the grasp
    is unchanged (the gripper is symmetric).
    """
    return resolve_tool(tool, tool_arm)


def tool_name(tool: str | ToolSpec | object) -> str:
    """The name of a tool given by name or by spec."""
    return tool if isinstance(tool, str) else str(tool.name)  # type: ignore[attr-defined]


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
    tool: str | ToolSpec,
    pose: Pose,
    prefix: str = "tool/",
    freejoint: bool = False,
) -> ToolNames:
    """Add ``tool`` (a built-in name or a :class:`ToolSpec`) as a child body of ``parent``
    at ``pose`` (``parent_from_tool``).

    ``spec`` is the MjSpec being built (a tool with visual meshes adds them as mesh
    assets ``<prefix><part>``). The tool body has no joint unless ``freejoint=True`` (the
    scene welds it to the holding gripper's grip site).
    """
    ts = resolve_tool(tool)
    if not isinstance(pose, Pose):
        raise ValidationError(f"pose must be a tooluse.frames.Pose, got {type(pose).__name__}")
    body_name = f"{prefix}body"
    for existing in spec.bodies:
        if existing.name == body_name:
            raise ValidationError(
                f"the model already has a body {body_name!r}; pass another prefix to add_tool"
            )
    body = parent.add_body(name=body_name, pos=pose.position.tolist(),
                           quat=_wxyz(pose.quaternion))
    if ts.inertial is not None:
        inertial = ts.inertial
        body.explicitinertial = True
        body.mass = inertial.mass
        body.ipos = list(inertial.position)
        body.iquat = list(inertial.quat_wxyz)
        body.inertia = list(inertial.diaginertia)
    free_name = None
    if freejoint:
        free_name = f"{prefix}free"
        body.add_freejoint(name=free_name)
    geoms: list[str] = []
    for part in ts.parts:
        g = _add_part(spec, body, part, prefix)
        if part.collision:
            geoms.append(str(g.name))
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
        rgba=list(b.rgba),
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


_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}


def _add_part(
    spec: mujoco.MjSpec, body: mujoco.MjsBody, part: GeomPart, prefix: str
) -> mujoco.MjsGeom:
    """One geom of the tool body: a colliding primitive, or a visual-only geom (no
    contacts, no mass, group 1) such as a licensed mesh."""
    kw: dict[str, object] = {
        "name": f"{prefix}{part.name}",
        "type": _GEOM_TYPES[part.kind],
        "pos": list(part.position),
        "quat": list(part.quat_wxyz),
        "rgba": list(part.rgba),
    }
    if part.kind == "mesh":
        mesh_name = f"{prefix}{part.name}"
        spec.add_mesh(name=mesh_name, file=str(part.mesh), scale=list(part.scale))
        kw["meshname"] = mesh_name
    else:
        kw["size"] = list(part.size) + [0.0] * (3 - len(part.size))
    if part.collision:
        kw.update(mass=part.mass, contype=TOOL_CONTYPE, conaffinity=TOOL_CONAFFINITY)
    else:
        kw.update(mass=0.0, density=0.0, contype=0, conaffinity=0, group=1)
    return body.add_geom(**kw)


def button_travel(model: mujoco.MjModel, data: mujoco.MjData, names: ToolNames) -> float:
    """Current travel (m) of the tool's button: 0 at rest, positive when pushed in."""
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, names.button_joint)
    return float(data.qpos[model.jnt_qposadr[jid]])


def is_pressed(travel: float, tool: str | ToolSpec) -> bool:
    return travel >= resolve_tool(tool).press_threshold


__all__ = [
    "APPROACH_DISTANCE",
    "BUILTIN_DIR",
    "TOOL_SPECS",
    "ButtonSpec",
    "GeomPart",
    "Inertial",
    "PressMode",
    "ToolNames",
    "ToolSpec",
    "add_tool",
    "builtin_spec_text",
    "button_travel",
    "check_not_builtin",
    "is_pressed",
    "mirror_pose",
    "new_spec_text",
    "resolve_tool",
    "tool_name",
    "tool_spec",
    "unknown_tool_message",
]
