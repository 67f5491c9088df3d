"""Log demonstrations, plans, episodes and models into a Rerun recording.

Every source goes under its own entity root ``/<kind>/<name>`` (see ``docs/rerun.md`` for
the full tree); every time-indexed entity is on two timelines: ``time`` (seconds, the
file's own time base) and ``sample`` (the sample index in that file). The world frame is
Baxter's ``base`` frame (x forward, y left, z up), logged as ``/`` with right-handed z-up
view coordinates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tooluse._schema import ARMS
from tooluse._validate import as_float, as_int, check_instance, seen
from tooluse.errors import ToolUseError, ValidationError
from tooluse.frames import FloatArray, Pose, compose, invert
from tooluse.viz.sources import Source, check_source, clean_name

#: Timeline names (both are set on every time-indexed entity).
TIMELINES = ("time", "sample")
#: Colour of each arm's grip frame trail (RGB 0..255).
ARM_COLORS = {"left": (31, 119, 180), "right": (255, 127, 14)}
_TOOL_AXES = 0.05
_GRIP_AXES = 0.08


#: Most head-camera frames per second of an episode (``--camera-fps``; the head camera of
#: the simulator is rendered per frame, so this also bounds the rendering work).
MAX_CAMERA_FPS = 30.0
#: Most head-camera frames one episode may get (duration x fps), checked before rendering.
MAX_CAMERA_FRAMES = 5000
#: Range of the head-camera image width and height (px); the simulator's offscreen buffer
#: is 1280 x 960.
IMAGE_WIDTH_RANGE = (16, 1280)
IMAGE_HEIGHT_RANGE = (16, 960)


@dataclass(frozen=True)
class ViewOptions:
    """What to add to a recording beyond the signals (checked when made: a bad value is a
    :class:`~tooluse.errors.ValidationError`)."""

    robot: bool = True  #: Baxter's meshes posed per sample (episodes, demos with joints)
    geometry: bool = True  #: the simulator's tool, table and workpiece geometry
    #: head-camera frames per second of an episode (0 = none), at most :data:`MAX_CAMERA_FPS`
    camera_fps: float = 2.0
    #: width, height of those frames (px), within :data:`IMAGE_WIDTH_RANGE` /
    #: :data:`IMAGE_HEIGHT_RANGE`
    image_size: tuple[int, int] = (320, 240)
    #: render those frames with the offscreen multisampling (False: jagged edges, about
    #: half the rendering time on a software OpenGL)
    antialias: bool = True

    def __post_init__(self) -> None:
        for name in ("robot", "geometry", "antialias"):
            value = getattr(self, name)
            if not isinstance(value, bool | np.bool_):
                raise ValidationError(f"ViewOptions.{name} must be True or False, got "
                                      f"{seen(value)}")
            object.__setattr__(self, name, bool(value))
        fps = as_float("ViewOptions.camera_fps", self.camera_fps, low=0.0, high=MAX_CAMERA_FPS,
                       unit="frames/s", fix="0 shows no head-camera images")
        object.__setattr__(self, "camera_fps", fps)
        size = self.image_size
        if isinstance(size, str | bytes) or not isinstance(size, Sequence) or len(size) != 2:
            raise ValidationError(f"ViewOptions.image_size must be (width, height) in px, got "
                                  f"{seen(size)}")
        w = as_int("ViewOptions.image_size width", size[0], low=IMAGE_WIDTH_RANGE[0],
                   high=IMAGE_WIDTH_RANGE[1])
        h = as_int("ViewOptions.image_size height", size[1], low=IMAGE_HEIGHT_RANGE[0],
                   high=IMAGE_HEIGHT_RANGE[1])
        object.__setattr__(self, "image_size", (w, h))


def camera_frames(times: FloatArray, fps: float) -> int:
    """How many head-camera frames an episode over ``times`` gets at ``fps`` (0: none)."""
    t = np.asarray(times, dtype=np.float64)
    if fps <= 0 or len(t) == 0:
        return 0
    return int(np.floor((float(t[-1]) - float(t[0])) * fps + 1e-9)) + 1


def check_camera_frames(sources: Sequence[Source], options: ViewOptions) -> None:
    """Refuse, before anything is rendered, an episode that would get more than
    :data:`MAX_CAMERA_FRAMES` head-camera frames."""
    for src in sources:
        if src.kind != "episode":
            continue
        n = camera_frames(src.obj.times, options.camera_fps)
        if n > MAX_CAMERA_FRAMES:
            raise ValidationError(
                f"the episode {src.name!r} ({src.obj.duration:.1f} s) at --camera-fps "
                f"{options.camera_fps:g} would get {n} head-camera frames, more than the "
                f"limit of {MAX_CAMERA_FRAMES}; pass a lower --camera-fps (0: none)")


@dataclass
class LogReport:
    """What was logged: entity paths per root and notes on what was left out."""

    entities: dict[str, list[str]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _shade(rgb: tuple[int, int, int], k: int) -> list[int]:
    """Arm colour for the k-th source: full, lighter, darker, ..."""
    f = (1.0, 0.6, 1.35, 0.8, 1.15)[k % 5]
    if f <= 1.0:
        return [int(255 - (255 - c) * f) if k % 5 else c for c in rgb]
    return [int(min(255, c / f)) for c in rgb]


class _Logger:
    """Logs one source; ``self.paths`` collects the entity paths it wrote."""

    def __init__(self, rr: Any, rec: Any, source: Source, index: int,
                 options: ViewOptions, report: LogReport) -> None:
        self.rr, self.rec, self.source = rr, rec, source
        self.root = source.root
        self.k = index
        self.options = options
        self.report = report
        self.paths: list[str] = []

    # ------------------------------------------------------------------ basics
    def _path(self, *parts: str) -> str:
        path = "/".join([self.root, *parts])
        if path not in self.paths:
            self.paths.append(path)
        return path

    def note(self, text: str) -> None:
        self.report.notes.append(f"{self.root}: {text}")

    def indexes(self, times: FloatArray) -> list[Any]:
        rr = self.rr
        t = np.asarray(times, dtype=np.float64)
        return [rr.TimeColumn("time", duration=t),
                rr.TimeColumn("sample", sequence=np.arange(len(t), dtype=np.int64))]

    def event_indexes(self, times: Sequence[float], all_times: FloatArray) -> list[Any]:
        """Indexes of events at ``times`` (sample = the first sample at or after)."""
        rr = self.rr
        t = np.asarray(times, dtype=np.float64)
        idx = np.searchsorted(np.asarray(all_times), t - 1e-9).clip(0, len(all_times) - 1)
        return [rr.TimeColumn("time", duration=t),
                rr.TimeColumn("sample", sequence=idx.astype(np.int64))]

    def frames(self, path: str, times: FloatArray, pos: FloatArray, quat: FloatArray,
               axes: float | None) -> None:
        rr = self.rr
        self.rec.send_columns(
            path, indexes=self.indexes(times),
            columns=rr.Transform3D.columns(translation=np.asarray(pos, dtype=np.float32),
                                           quaternion=np.asarray(quat, dtype=np.float32)))
        if axes is not None:
            self.rec.log(path, rr.TransformAxes3D(axes), static=True)

    def static_frame(self, path: str, pose: Pose, axes: float | None,
                     label: str | None = None) -> None:
        rr = self.rr
        self.rec.log(path, rr.Transform3D(translation=pose.position,
                                          quaternion=rr.Quaternion(xyzw=pose.quaternion)),
                     static=True)
        if axes is not None:
            self.rec.log(path, rr.TransformAxes3D(axes), static=True)
        if label is not None:
            self.rec.log(path, rr.Points3D([[0.0, 0.0, 0.0]], labels=[label], radii=[0.004]),
                         static=True)

    def scalars(self, path: str, times: FloatArray, values: FloatArray, name: str,
                color: Sequence[int] | None = None) -> None:
        rr = self.rr
        self.rec.send_columns(path, indexes=self.indexes(times),
                              columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))
        style: dict[str, Any] = {"names": [name]}
        if color is not None:
            style["colors"] = [list(color)]
        self.rec.log(path, rr.SeriesLines(**style), static=True)

    def info(self, text: str) -> None:
        rr = self.rr
        self.rec.log(self._path("info"), rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN),
                     static=True)

    def text_events(self, path: str, events: Sequence[tuple[float, str, str]],
                    all_times: FloatArray) -> None:
        """TextLog lines ``(time, level, text)`` at their times."""
        if not events:
            return
        rr = self.rr
        ev = sorted(events, key=lambda e: e[0])
        self.rec.send_columns(
            path, indexes=self.event_indexes([e[0] for e in ev], all_times),
            columns=rr.TextLog.columns(text=[e[2] for e in ev], level=[e[1] for e in ev]))

    def states(self, path: str, changes: Sequence[tuple[float, str]],
               all_times: FloatArray) -> None:
        """A state lane: the state ``label`` from each change's time on."""
        if not changes:
            return
        rr = self.rr
        ch = sorted(changes, key=lambda c: c[0])
        self.rec.send_columns(
            path, indexes=self.event_indexes([c[0] for c in ch], all_times),
            columns=rr.StateChange.columns(state=[c[1] for c in ch]))

    # ------------------------------------------------------------------ pieces
    def arm_paths(self, times: FloatArray, pos: Mapping[str, FloatArray],
                  quat: Mapping[str, FloatArray]) -> None:
        """Both grip-site frames per sample and their whole trails (static)."""
        rr = self.rr
        for arm in ARMS:
            color = _shade(ARM_COLORS[arm], self.k)
            self.frames(self._path(arm, "grip"), times, pos[arm], quat[arm], _GRIP_AXES)
            self.rec.log(self._path(arm, "trail"),
                         rr.LineStrips3D([np.asarray(pos[arm], dtype=np.float32)],
                                         colors=[color], radii=[0.002]), static=True)

    def action_point(self, times: FloatArray, pos: FloatArray, quat: FloatArray,
                     planned: bool) -> None:
        """P (demonstration, model) or P' (plan, episode) as a frame."""
        name, label = ("P_prime", "P'") if planned else ("P", "P")
        path = self._path(name)
        p = np.asarray(pos, dtype=np.float64).reshape(-1, 3)
        q = np.asarray(quat, dtype=np.float64).reshape(-1, 4)
        if len(p) == 1 or (np.ptp(p, axis=0).max() < 1e-9 and np.ptp(q, axis=0).max() < 1e-9):
            self.static_frame(path, Pose(p[0], q[0]), 0.1, label)
        else:
            self.frames(path, times, p, q, 0.1)
            self.rec.log(path, self.rr.Points3D([[0.0, 0.0, 0.0]], labels=[label],
                                                radii=[0.004]), static=True)

    def segments(self, times: FloatArray, rows: Sequence[tuple[str, str, float, float]],
                 pos: Mapping[str, FloatArray]) -> None:
        """Segment boundaries: a state lane per arm, a log line per start, labelled points
        on the trails. ``rows``: (arm, label, t_start, t_end)."""
        rr = self.rr
        events = []
        for arm in ARMS:
            mine = sorted((r for r in rows if r[0] == arm), key=lambda r: r[2])
            changes: list[tuple[float, str]] = []
            for _arm, label, t0, t1 in mine:
                changes.append((t0, label))
                changes.append((t1, "idle"))
                events.append((t0, "INFO", f"{arm}: {label} starts"))
            # a start at the same time as the previous end wins
            merged: dict[float, str] = {}
            for t, s in changes:
                if s != "idle" or t not in merged:
                    merged[t] = s
            self.states(self._path("segments", arm), sorted(merged.items()), times)
            if mine:
                idx = np.searchsorted(times, [r[2] for r in mine]).clip(0, len(times) - 1)
                self.rec.log(
                    self._path("segments", arm, "starts"),
                    rr.Points3D(np.asarray(pos[arm])[idx], labels=[r[1] for r in mine],
                                colors=[_shade(ARM_COLORS[arm], self.k)], radii=[0.006]),
                    static=True)
        self.text_events(self._path("segments", "log"), events, times)

    def grippers(self, times: FloatArray, measured: Mapping[str, FloatArray] | None,
                 command: Mapping[str, FloatArray]) -> None:
        for arm in ARMS:
            color = _shade(ARM_COLORS[arm], self.k)
            if measured is not None:
                self.scalars(self._path("signals", arm, "gripper"), times, measured[arm],
                             f"{arm} gripper (measured)", color)
            self.scalars(self._path("signals", arm, "gripper_command"), times, command[arm],
                         f"{arm} gripper command", color)

    def activation(self, times: FloatArray, active: Mapping[str, FloatArray],
                   names: Mapping[str, str]) -> None:
        for arm in ARMS:
            self.scalars(self._path("signals", arm, "activation"), times,
                         np.asarray(active[arm], dtype=float), f"{names[arm]} ({arm})",
                         _shade(ARM_COLORS[arm], self.k))

    # ------------------------------------------------------------------ geometry
    def _geom(self, path: str, geom: Any) -> None:
        rr = self.rr
        self.rec.log(path, rr.Transform3D(
            translation=geom.body_from_geom.position,
            quaternion=rr.Quaternion(xyzw=geom.body_from_geom.quaternion)), static=True)
        color = [round(255 * float(c)) for c in geom.rgba]
        s = geom.size
        solid = rr.components.FillMode.Solid
        if geom.kind == "mesh":
            arch = rr.Mesh3D(vertex_positions=geom.vertices.astype(np.float32),
                             triangle_indices=geom.faces.astype(np.uint32),
                             vertex_normals=geom.normals.astype(np.float32), albedo_factor=color)
        elif geom.kind == "box":
            arch = rr.Boxes3D(half_sizes=[s[:3]], colors=[color], fill_mode=solid)
        elif geom.kind == "cylinder":
            arch = rr.Cylinders3D(lengths=[2 * s[1]], radii=[s[0]], colors=[color],
                                  fill_mode=solid)
        elif geom.kind == "capsule":
            arch = rr.Capsules3D(lengths=[2 * s[1]], radii=[s[0]],
                                 translations=[[0.0, 0.0, -s[1]]], colors=[color])
        elif geom.kind == "sphere":
            arch = rr.Ellipsoids3D(half_sizes=[[s[0]] * 3], colors=[color], fill_mode=solid)
        else:
            arch = rr.Ellipsoids3D(half_sizes=[s[:3]], colors=[color], fill_mode=solid)
        self.rec.log(path, arch, static=True)

    def body_geoms(self, body_path: str, geoms: Sequence[Any]) -> None:
        used: set[str] = set()
        for g in geoms:
            name = clean_name(g.name)
            while name in used:
                name += "_"
            used.add(name)
            self._geom(f"{body_path}/{name}", g)

    def tool(self, times: FloatArray, world_from_tool: tuple[FloatArray, FloatArray],
             scene: Any, track: Any | None, tool_name: str) -> None:
        """The tool frame per sample, its geometry (when the scene is known) and tip."""
        path = self._path("tool")
        self.frames(path, times, world_from_tool[0], world_from_tool[1], _TOOL_AXES)
        if scene is None or scene.tool_spec is None:
            self.rec.log(path, self.rr.Points3D([[0.0, 0.0, 0.0]], labels=[tool_name],
                                                radii=[0.004]), static=True)
            return
        self.static_frame(self._path("tool", "tip"), scene.tool_spec.tool_from_tip, 0.03)
        from tooluse.viz.geometry import visual_geoms

        geoms = visual_geoms(scene.model)
        tool_bodies = [b for b in geoms if b.startswith("tool/")]
        main = "tool/body"
        if main in geoms:
            self.body_geoms(self._path("tool", "geometry"), geoms[main])
        for body in tool_bodies:
            if body == main or track is None or body not in track.names:
                continue
            # the button cap: its pose relative to the tool body, per sample
            i, j = track.index(main), track.index(body)
            inv_p, inv_q = invert(track.positions[:, i], track.quaternions[:, i])
            rel_p, rel_q = compose(inv_p, inv_q, track.positions[:, j], track.quaternions[:, j])
            sub = self._path("tool", clean_name(body[len("tool/"):]))
            self.frames(sub, times, rel_p, rel_q, None)
            self.body_geoms(sub, geoms[body])

    def robot(self, times: FloatArray, scene: Any, track: Any) -> None:
        """Baxter's bodies with visual geoms, posed per sample."""
        from tooluse.viz.geometry import body_category, visual_geoms

        geoms = visual_geoms(scene.model)
        for body, gs in geoms.items():
            if body_category(body) != "robot" or body not in track.names:
                continue
            i = track.index(body)
            path = self._path("robot", clean_name(body))
            p, q = track.positions[:, i], track.quaternions[:, i]
            if np.ptp(p, axis=0).max() < 1e-12 and np.ptp(q, axis=0).max() < 1e-12:
                self.static_frame(path, Pose(p[0], q[0]), None)
            else:
                self.frames(path, times, p, q, None)
            self.body_geoms(path, gs)

    def fixtures(self, scene: Any) -> None:
        """Table and workpiece (static, from the scene at this source's action point)."""
        from tooluse.viz.geometry import body_category, visual_geoms

        for body, gs in visual_geoms(scene.model).items():
            if body_category(body) != "fixture":
                continue
            bid = scene.model.body(body).id
            pose = Pose(scene.data.xpos[bid].copy(), np.roll(scene.data.xquat[bid], -1))
            path = self._path("fixtures", clean_name(body))
            self.static_frame(path, pose, None)
            self.body_geoms(path, gs)


# ---------------------------------------------------------------------- scenes
def _scene_for(tool: str, tool_arm: str, action_point: Pose, lg: _Logger) -> Any | None:
    """The simulator's scene at ``action_point`` (None, with a note, when it cannot be built)."""
    if not lg.options.geometry and not lg.options.robot:
        return None
    try:
        from tooluse.sim.scene import build_scene

        return build_scene(tool, tool_arm, action_point)
    except (ToolUseError, ImportError, ValueError) as exc:
        lg.note(f"no simulator geometry ({exc}); the tool is shown as its frame")
        return None


def _tool_from_grip(scene: Any, tool: str, tool_arm: str, pos: FloatArray,
                    quat: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """world_from_tool = world_from_grip @ grip_from_tool (the simulator's grasp)."""
    spec = getattr(scene, "tool_spec", None)
    if spec is None:
        try:
            from tooluse.sim.tools import tool_spec

            spec = tool_spec(tool, tool_arm)
        except (ToolUseError, ImportError):
            return None
    g = spec.grip_from_tool
    n = len(pos)
    return compose(pos, quat, np.tile(g.position, (n, 1)), np.tile(g.quaternion, (n, 1)))


def _geometry_bodies(scene: Any, extra: Sequence[str] = ()) -> tuple[str, ...]:
    from tooluse.viz.geometry import visual_geoms

    names = list(visual_geoms(scene.model))
    for b in extra:
        if b not in names:
            try:
                scene.model.body(b)
            except KeyError:
                continue
            names.append(b)
    return tuple(names)


def _robot_joints(names: Sequence[str], joints: FloatArray | None) -> dict[str, FloatArray] | None:
    """arm -> (N, 7) from a demonstration's named joint columns (None unless all are there)."""
    if joints is None:
        return None
    from tooluse.plan import JOINT_SUFFIXES

    out = {}
    for arm in ARMS:
        want = [f"{arm}_{s}" for s in JOINT_SUFFIXES]
        if not all(w in names for w in want):
            return None
        out[arm] = np.asarray(joints)[:, [list(names).index(w) for w in want]]
    return out


# ---------------------------------------------------------------------- kinds
def log_demonstration(lg: _Logger, demo: Any) -> None:
    t = demo.times
    pos = {a: demo.arms[a].positions for a in ARMS}
    quat = {a: demo.arms[a].quaternions for a in ARMS}
    lg.arm_paths(t, pos, quat)
    lg.action_point(t, demo.action_point_positions, demo.action_point_quaternions, False)
    lg.grippers(t, {a: demo.arms[a].gripper for a in ARMS},
                {a: demo.arms[a].gripper_command for a in ARMS})
    names = {ARMS[0]: "S1", ARMS[1]: "S2"}
    lg.activation(t, {a: demo.arms[a].activation for a in ARMS}, names)
    try:
        from tooluse.segment import segment

        seg = segment(demo)
        lg.segments(t, [(s.arm, s.label, s.t_start, s.t_end) for s in seg.segments], pos)
    except ToolUseError as exc:
        lg.note(f"not segmented ({exc})")
    scene = _scene_for(demo.tool, demo.tool_arm, demo.action_point(), lg)
    joints = _robot_joints(demo.joint_names, demo.joint_positions)
    wft = _tool_from_grip(scene, demo.tool, demo.tool_arm, pos[demo.tool_arm],
                          quat[demo.tool_arm])
    track = None
    if scene is not None:
        lg.fixtures(scene)
        track = pose_track(scene, len(t), joints if lg.options.robot else None,
                           {a: demo.arms[a].gripper for a in ARMS}, wft, None)
        if joints is not None and lg.options.robot:
            lg.robot(t, scene, track)
    if wft is not None:
        lg.tool(t, wft, scene, track, demo.tool)
    monitor = demo.metadata.get("monitor") if isinstance(demo.metadata, Mapping) else None
    lines = [f"**demonstration** `{lg.source.name}`", "",
             f"tool {demo.tool}, tool arm {demo.tool_arm}, {demo.n_samples} samples, "
             f"{demo.duration:.2f} s", f"source: {demo.source or '-'}"]
    if monitor:
        lines.append(f"teacher run (monitor): {monitor}")
    lg.info("\n".join(lines))


def pose_track(scene: Any, n: int, joints: Mapping[str, FloatArray] | None,
               openings: Mapping[str, FloatArray] | None,
               world_from_tool: tuple[FloatArray, FloatArray] | None,
               travel: FloatArray | None, extra: Sequence[str] = ()) -> Any:
    from tooluse.viz.geometry import pose_bodies

    return pose_bodies(scene, n, joints=joints, openings=openings,
                       world_from_tool=world_from_tool, button_travel=travel,
                       bodies=_geometry_bodies(scene, extra))


def _plan_active(plan: Any) -> dict[str, FloatArray]:
    out = {a: np.zeros(len(plan.times)) for a in ARMS}
    for s in plan.steps:
        m = (plan.times >= s.t_start) & (plan.times < s.t_end)
        out[s.arm][m] = 1.0
    return out


def log_plan(lg: _Logger, plan: Any, kind_label: str = "plan") -> None:
    t = plan.times
    pos = {a: plan.arms[a].positions for a in ARMS}
    quat = {a: plan.arms[a].quaternions for a in ARMS}
    lg.arm_paths(t, pos, quat)
    ap = plan.action_point
    lg.action_point(t, ap.position, ap.quaternion, kind_label == "plan")
    lg.grippers(t, None, {a: plan.arms[a].gripper_command for a in ARMS})
    lg.activation(t, _plan_active(plan), {a: "scheduled" for a in ARMS})
    lg.segments(t, [(s.arm, s.label, s.t_start, s.t_end) for s in plan.steps], pos)
    scene = _scene_for(plan.tool, plan.tool_arm, ap, lg)
    wft = _tool_from_grip(scene, plan.tool, plan.tool_arm, pos[plan.tool_arm],
                          quat[plan.tool_arm])
    track = None
    if scene is not None:
        lg.fixtures(scene)
        track = pose_track(scene, len(t), None, {a: plan.arms[a].gripper_command for a in ARMS},
                           wft, None)
    if wft is not None:
        lg.tool(t, wft, scene, track, plan.tool)
    lg.info("\n".join([
        f"**{kind_label}** `{lg.source.name}`", "",
        f"tool {plan.tool}, tool arm {plan.tool_arm}, method {plan.method}, "
        f"{len(t)} samples, {plan.duration:.2f} s",
        "steps: " + ", ".join(f"{s.label} ({s.arm}) {s.t_start:.2f}-{s.t_end:.2f} s"
                              for s in plan.steps),
    ]))


def _stage_events(episode: Any, outcome: Any) -> tuple[list[tuple[float, str, str]],
                                                       list[tuple[float, str]]]:
    """The monitor's stages on the timeline: (time, level, text) lines and state changes."""
    from tooluse.sim.tools import TOOL_SPECS

    spec = TOOL_SPECS[episode.tool]
    t = np.asarray(episode.times)
    travel = np.asarray(episode.button_travel)
    st = outcome.stages
    lines: list[tuple[float, str, str]] = []
    states: list[tuple[float, str]] = [(float(t[0]), "approach")]

    def mark(ok: bool) -> tuple[str, str]:
        return ("INFO", "ok") if ok else ("WARN", "FAILED")

    pressed = np.flatnonzero(travel >= spec.press_threshold)
    if pressed.size:
        k = int(pressed[0])
        lv, word = mark(st["positioned"])
        d = outcome.details
        lateral = d.get("tip_lateral_error", 0.0) * 1e3
        height = d.get("tip_height", 0.0) * 1e3
        lines.append((float(t[k]), lv, f"positioned: {word} (tip {lateral:.1f} mm from P' "
                      f"laterally, {height:.1f} mm above)"))
        lines.append((float(t[k]), "INFO", f"pressed: ok (travel {travel[k] * 1e3:.1f} mm)"))
        states.append((float(t[k]), "pressed"))
        after = np.flatnonzero(travel[k:] < spec.release_threshold)
        if after.size:
            r = k + int(after[0])
            lv, word = mark(st["released"])
            lines.append((float(t[r]), lv, f"released: {word}"))
            states.append((float(t[r]), "released"))
        else:
            lines.append((float(t[-1]), "WARN", "released: FAILED (button still pressed)"))
    else:
        lines.append((float(t[-1]), "WARN", "pressed: FAILED (the button never reached "
                      f"{spec.press_threshold * 1e3:.1f} mm)"))
    lv, word = mark(st["neutral"])
    lines.append((float(t[-1]), lv, f"neutral: {word}"))
    verdict = "success" if outcome.success else f"failure: {outcome.failure_reason}"
    lines.append((float(t[-1]), "INFO" if outcome.success else "ERROR",
                  f"outcome: {verdict} {outcome.message}".strip()))
    states.append((float(t[-1]), "success" if outcome.success else str(outcome.failure_reason)))
    return lines, states


def log_episode(lg: _Logger, episode: Any, steps: Sequence[Any] | None = None) -> None:
    rr = lg.rr
    t = np.asarray(episode.times)
    if len(t) == 0:
        lg.note("the episode has no samples")
        return
    pos, quat = episode.ee_positions, episode.ee_quaternions
    lg.arm_paths(t, pos, quat)
    for arm in ARMS:
        if arm in episode.target_positions:
            lg.frames(lg._path(arm, "target"), t, episode.target_positions[arm],
                      episode.target_quaternions[arm], 0.04)
    ap = episode.action_point
    lg.action_point(t, ap.position, ap.quaternion, True)
    lg.grippers(t, episode.gripper_opening, episode.gripper_command)
    lg.scalars(lg._path("signals", "button_travel"), t, episode.button_travel,
               "button travel (m)", (200, 30, 30))
    lg.scalars(lg._path("signals", "tool_slip"), t, episode.tool_slip, "tool slip (m)",
               (120, 120, 120))
    rel = ap.rotation.inv().apply(np.asarray(episode.tip_positions) - ap.position)
    lg.scalars(lg._path("signals", "tip_lateral"), t, np.linalg.norm(rel[:, :2], axis=1),
               "tip from P' in its x-y plane (m)", (40, 160, 40))
    lg.scalars(lg._path("signals", "tip_height"), t, rel[:, 2], "tip height above P' (m)",
               (40, 100, 40))
    step_index = np.asarray(episode.step_index)
    if steps is not None and len(steps) > int(step_index.max(initial=-1)):
        active = {a: np.zeros(len(t)) for a in ARMS}
        rows = []
        for k, s in enumerate(steps):
            m = step_index == k
            active[s.arm][m] = 1.0
            if m.any():
                rows.append((s.arm, s.label, float(t[m][0]), float(t[m][-1])))
        lg.activation(t, active, {a: "executing" for a in ARMS})
        lg.segments(t, rows, pos)
    else:
        changes = np.flatnonzero(np.diff(step_index) != 0) + 1
        marks = [(float(t[0]), f"step {int(step_index[0])}")]
        marks += [(float(t[i]), f"step {int(step_index[i])}") for i in changes]
        lg.states(lg._path("segments", "step"), marks, t)
        lg.note("no plan with this episode's steps was given: segments show step indices")

    from tooluse.sim import monitor

    outcome = monitor.evaluate(episode)
    lines, states = _stage_events(episode, outcome)
    lg.text_events(lg._path("monitor", "log"), lines, t)
    lg.states(lg._path("monitor", "stage"), states, t)
    counted = {id(c) for c in monitor.find_collisions(episode.collisions, episode.tool_arm)}

    scene = _scene_for(episode.tool, episode.tool_arm, ap, lg)
    spec = getattr(scene, "tool_spec", None)
    wft = None
    if spec is not None:
        inv = spec.tool_from_tip.inverse()
        n = len(t)
        wft = compose(episode.tip_positions, episode.tip_quaternions,
                      np.tile(inv.position, (n, 1)), np.tile(inv.quaternion, (n, 1)))
    track = None
    contact_bodies = sorted({b for c in episode.collisions for b in (c.body_a, c.body_b)})
    if scene is not None:
        lg.fixtures(scene)
        track = pose_track(scene, len(t), episode.joint_positions, episode.gripper_opening,
                           wft, episode.button_travel, contact_bodies)
        if lg.options.robot:
            lg.robot(t, scene, track)
    if wft is None:
        wft = (np.asarray(episode.tip_positions), np.asarray(episode.tip_quaternions))
        lg.note("tool geometry unknown: the tool frame shown is the tip's")
    lg.tool(t, wft, scene, track, episode.tool)

    # contacts: a log line, a depth point and the two bodies' origins per event
    if episode.collisions:
        ev = sorted(episode.collisions, key=lambda c: float(c.time))
        lg.text_events(lg._path("contacts", "log"), [
            (float(c.time), "WARN" if id(c) in counted else "DEBUG",
             f"{c.body_a} ({c.group_a}) - {c.body_b} ({c.group_b}): "
             f"{float(c.depth) * 1e3:.2f} mm deep" + (" [collision]" if id(c) in counted
                                                      else " [allowed]"))
            for c in ev], t)
        depth_path = lg._path("signals", "contact_depth")
        lg.rec.send_columns(depth_path, indexes=lg.event_indexes([float(c.time) for c in ev], t),
                            columns=rr.Scalars.columns(scalars=[float(c.depth) for c in ev]))
        lg.rec.log(depth_path, rr.SeriesPoints(names=["contact depth (m)"],
                                               colors=[[200, 0, 200]]), static=True)
        if track is not None:
            _contact_points(lg, ev, counted, track, t)
    if scene is not None and lg.options.camera_fps > 0:
        _camera(lg, scene, episode)
    d = outcome.details
    lg.info("\n".join([
        f"**episode** `{lg.source.name}`", "",
        f"tool {episode.tool}, tool arm {episode.tool_arm}, plan method {episode.plan_method}, "
        f"{len(t)} samples, {episode.duration:.2f} s, timed out: {episode.timed_out}",
        f"monitor: {'success' if outcome.success else 'failure: ' + str(outcome.failure_reason)}"
        f" {outcome.message}",
        "stages: " + ", ".join(f"{k} {'ok' if v else 'FAILED'}" for k, v in outcome.stages.items()),
        f"contacts: {len(episode.collisions)} events, {int(d.get('collisions', 0))} counted as "
        "collisions",
    ]))


#: s, how long the bodies of a contact event stay marked in 3-D after its first tick
CONTACT_MARK_DURATION = 0.5


def _contact_points(lg: _Logger, events: Sequence[Any], counted: set[int], track: Any,
                    t: FloatArray) -> None:
    """The two bodies' origins of each contact event, shown from its first tick for
    :data:`CONTACT_MARK_DURATION` (events at the same tick share one frame)."""
    rr = lg.rr
    path = lg._path("contacts", "bodies")
    ticks: dict[int, list[tuple[list[float], str, list[int]]]] = {}
    for c in events:
        idx = int(np.searchsorted(t, float(c.time) - 1e-9).clip(0, len(t) - 1))
        color = [220, 0, 220] if id(c) in counted else [150, 150, 150]
        for b in (c.body_a, c.body_b):
            if b in track.names:
                ticks.setdefault(idx, []).append(
                    (track.positions[idx, track.index(b)].tolist(),
                     f"{b} ({float(c.depth) * 1e3:.1f} mm)", color))
    starts = sorted(ticks)
    for k, idx in enumerate(starts):
        pts = ticks[idx]
        lg.rec.set_time("time", duration=float(t[idx]))
        lg.rec.set_time("sample", sequence=idx)
        lg.rec.log(path, rr.Points3D([p[0] for p in pts], labels=[p[1] for p in pts],
                                     colors=[p[2] for p in pts], radii=[0.01]))
        end = int(np.searchsorted(t, t[idx] + CONTACT_MARK_DURATION))
        if end < len(t) and (k + 1 == len(starts) or starts[k + 1] > end):
            lg.rec.set_time("time", duration=float(t[end]))
            lg.rec.set_time("sample", sequence=end)
            lg.rec.log(path, rr.Clear(recursive=False))
    lg.rec.reset_time()


def _camera(lg: _Logger, scene: Any, episode: Any) -> None:
    """Head-camera frames of the episode (kinematic replay), JPEG, with the camera's pinhole."""
    rr = lg.rr
    from tooluse.viz.geometry import camera_pose

    try:
        import imageio.v3 as iio
        import mujoco

        from tooluse.sim.render import _renderer, set_replay_state
    except ImportError as exc:  # pragma: no cover - core dependencies
        lg.note(f"no head-camera images ({exc})")
        return
    width, height = lg.options.image_size
    t = np.asarray(episode.times)
    n = camera_frames(t, lg.options.camera_fps)  # bounded by check_camera_frames
    frame_times = t[0] + np.arange(n) / lg.options.camera_fps
    idx = np.searchsorted(t, frame_times - 1e-9).clip(0, len(t) - 1)
    try:
        renderer = _renderer(scene, width, height, lg.options.antialias)
    except (RuntimeError, mujoco.FatalError) as exc:  # no GL context: no images
        lg.note(f"no head-camera images: offscreen rendering is not available ({exc})")
        return
    cam_path = lg._path("head_camera")
    img_path = lg._path("head_camera", "image")
    try:
        pose, fovy = camera_pose(scene, "head_camera")
        lg.static_frame(cam_path, pose, None)
        focal = 0.5 * height / np.tan(0.5 * np.deg2rad(fovy))  # px, square pixels
        lg.rec.log(img_path, rr.Pinhole(focal_length=float(focal), width=width, height=height,
                                        camera_xyz=rr.ViewCoordinates.RUB,
                                        image_plane_distance=0.25), static=True)
        blobs = []
        for i in idx:
            set_replay_state(scene, episode, int(i))
            renderer.update_scene(scene.data, "head_camera")
            blobs.append(iio.imwrite("<bytes>", renderer.render(), extension=".jpeg"))
        lg.rec.send_columns(
            img_path, indexes=[rr.TimeColumn("time", duration=t[idx]),
                               rr.TimeColumn("sample", sequence=idx.astype(np.int64))],
            columns=rr.EncodedImage.columns(blob=blobs, media_type=["image/jpeg"] * len(blobs)))
    finally:
        renderer.close()
        scene.reset()


def log_model(lg: _Logger, model: Any) -> None:
    """A model: its P, its start poses, and its replay at its own P from those poses."""
    try:
        plan = model.plan(model.action_point, model.start_poses)
    except ToolUseError as exc:
        lg.note(f"the model could not be replayed at its own P ({exc})")
        ap = model.action_point
        lg.static_frame(lg._path("P"), ap, 0.1, "P")
    else:
        log_plan(lg, plan, kind_label="model replay")
    for arm in ARMS:
        lg.static_frame(lg._path(arm, "start"), model.start_poses[arm], 0.05, f"{arm} start")
    lg.info(f"**model** `{lg.source.name}`\n\n```\n{model.summary()}\n```")


def log_sources(rr: Any, rec: Any, sources: Sequence[Source],
                options: ViewOptions | None = None) -> LogReport:
    """Log every source under its root into ``rec``; returns the entity paths and notes."""
    opts = ViewOptions() if options is None else check_instance(
        "options", options, ViewOptions, "pass ViewOptions(...) or None")
    if isinstance(sources, str | bytes) or not isinstance(sources, Sequence) or not all(
            isinstance(s, Source) for s in sources):
        raise ValidationError(f"sources must be a list of Source (load_sources), got "
                              f"{seen(sources)}")
    for src in sources:
        check_source(src)
    check_camera_frames(sources, opts)
    report = LogReport()
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    plans = [s.obj for s in sources if s.kind == "plan"]
    for k, src in enumerate(sources):
        lg = _Logger(rr, rec, src, k, opts, report)
        if src.kind == "demonstration":
            log_demonstration(lg, src.obj)
        elif src.kind == "plan":
            log_plan(lg, src.obj)
        elif src.kind == "episode":
            ep = src.obj
            match = [p for p in plans if p.tool == ep.tool and p.method == ep.plan_method
                     and len(p.steps) > int(np.max(ep.step_index, initial=-1))]
            log_episode(lg, ep, match[0].steps if match else None)
        elif src.kind == "model":
            log_model(lg, src.obj)
        report.entities[src.root] = lg.paths
    return report


__all__ = [
    "ARM_COLORS",
    "IMAGE_HEIGHT_RANGE",
    "IMAGE_WIDTH_RANGE",
    "MAX_CAMERA_FPS",
    "MAX_CAMERA_FRAMES",
    "TIMELINES",
    "LogReport",
    "ViewOptions",
    "camera_frames",
    "check_camera_frames",
    "log_sources",
]
