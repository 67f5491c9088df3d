"""LeRobot datasets (format v3.0) out of demonstrations and simulated runs, and back in.

:func:`export_dataset` writes one LeRobot episode per :class:`~tooluse.demo.Demonstration`
or simulated :class:`~tooluse.sim.episode.Episode`, in LeRobot's on-disk layout v3.0::

    DIR/meta/info.json                         fps, features, paths, totals
    DIR/meta/stats.json                        per-feature min/max/mean/std/count/quantiles
    DIR/meta/tasks.parquet                     one natural-language task per tool
    DIR/meta/episodes/chunk-000/file-000.parquet   one row per episode (lengths, indices,
                                               file references, per-episode stats)
    DIR/meta/tooluse.json                      what LeRobot does not hold: tool, tool arm,
                                               source and metadata of every episode
    DIR/data/chunk-000/file-EEE.parquet        one row per frame, one file per episode
    DIR/videos/observation.images.head_camera/chunk-000/file-EEE.mp4   (with video=True)

Every episode is put on the dataset's frame grid ``t = frame_index / fps`` (LeRobot's
readers require it); a source whose samples are not on that grid to within 0.1 ms is
resampled (linear, slerp for orientations, the previous sample for S1/S2 and labels).
The features are described in ``docs/lerobot.md``; ``observation.state`` and ``action``
hold the 14 arm joints and the 2 grippers when every source has joint states, otherwise
the end-effector poses and the grippers (``state="pose"``; the feature names say which).

:func:`read_episode` reads episode ``K`` of a LeRobot dataset into a Demonstration: a
dataset written here needs no mapping; any other dual-arm dataset is read through a
:class:`DatasetMapping` (a TOML file) that says which feature columns hold each arm's pose
or joints, grippers and activation.

Only ``pyarrow``, ``numpy`` and ``imageio`` (core dependencies) are used: LeRobot's own
dataset code imports ``torch`` and ``torchvision`` at import time (see docs/lerobot.md).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from tooluse._atomic import atomic_folder
from tooluse._paths import check_output_folder, folder_entries, input_path, os_error_message
from tooluse._schema import ARMS, TOOLS, check_arm, check_tool
from tooluse._validate import as_float, as_int, check_instance, seen
from tooluse.demo import ArmRecording, Demonstration
from tooluse.errors import FileFormatError, ValidationError
from tooluse.frames import FloatArray
from tooluse.io._lerobot_checks import (
    EPISODE_COLUMNS,
    MAX_DATA_FILE_ROWS,
    MAX_EPISODE_FRAMES,
    MAX_EPISODES,
    MAX_FILE_INDEX,
    check_choice,
    check_column_ref,
    check_finite_rows,
    check_info,
    check_json_values,
    check_keys,
    check_numbers,
    check_table,
    check_tooluse_meta,
    dataset_file,
    inside,
    int_column,
    numeric_rows,
    read_columns,
)
from tooluse.plan import JOINT_SUFFIXES, Plan

CODEBASE_VERSION = "v3.0"
ROBOT_TYPE = "baxter"
CHUNKS_SIZE = 1000  #: files per chunk folder (LeRobot's default)
VIDEO_KEY = "observation.images.head_camera"
TIMESTAMP_TOLERANCE = 1e-4  #: s, LeRobot's tolerance for frames on the 1/fps grid
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
TOOLUSE_META = "meta/tooluse.json"
TOOLUSE_META_SCHEMA_VERSION = 1
FPS_RANGE = (1, 1000)  #: Hz, the frame rates export_dataset writes
VIDEO_FPS_MAX = 120  #: Hz, with --video (every frame is rendered)
#: pixels (width, height): the head camera renders at most the scene's offscreen buffer
VIDEO_SIZE_RANGE = ((16, 1280), (16, 960))
VIDEO_BLOCK = 8  #: width and height are multiples of this (the encoder's macro block)

#: The task string of each tool (``meta/tasks.parquet``).
TASKS: Mapping[str, str] = {
    "glue-pen": "Apply glue at the marked point: one gripper holds the glue pen over it, "
                "the other presses the pen's button.",
    "drill": "Drill at the marked point: one gripper holds the drill over it, the other "
             "presses the trigger.",
    "tacker": "Staple at the marked point: one gripper holds the tacker on it, the other "
              "presses its lever.",
}
_POSE = ("x", "y", "z", "qx", "qy", "qz", "qw")


def task_string(tool: str) -> str:
    """The task string of ``tool``: the built-in sentence, or a generic one for any other
    tool name (a demonstration of a ``screwdriver`` exports as well as a drill's)."""
    if tool in TASKS:
        return TASKS[tool]
    return (f"Use the {tool.replace('-', ' ')} at the marked point: one gripper holds it "
            "there, the other presses its button.")


def _tool_order(tool: str) -> tuple[int, str]:
    """Built-in tools first in their usual order, then any other tool by name."""
    return (TOOLS.index(tool), "") if tool in TOOLS else (len(TOOLS), tool)


StateKind = Literal["auto", "joints", "pose"]
Dtype = Literal["float32", "float64"]


# ---------------------------------------------------------------------- one episode
@dataclass
class EpisodeData:
    """One episode on the dataset's frame grid, as written (all arrays have N rows)."""

    tool: str
    tool_arm: str
    times: FloatArray  #: (N,) s, k / fps
    positions: dict[str, FloatArray]  #: arm -> (N, 3) grip-site position, base frame
    quaternions: dict[str, FloatArray]  #: arm -> (N, 4) xyzw
    joints: dict[str, FloatArray] | None  #: arm -> (N, 7) s0..w2, None without joints
    gripper: dict[str, FloatArray]  #: arm -> (N,) measured opening 0..1
    gripper_command: dict[str, FloatArray]  #: arm -> (N,) commanded opening 0..1
    activation: dict[str, NDArray[np.bool_]]  #: arm -> (N,) S_i
    action_point: FloatArray  #: (N, 7) P: x, y, z, qx, qy, qz, qw
    labels: list[str]  #: (N,) segment label per frame, "" outside any segment
    segment_index: NDArray[np.int64]  #: (N,) segment index per frame, -1 outside
    kind: str = "demonstration"  #: "demonstration" or "episode"
    source: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)
    #: renders the head-camera image (H, W, 3) uint8 of frame k (episodes only)
    render: Callable[[int], NDArray[np.uint8]] | None = None
    resampled: bool = False

    def __len__(self) -> int:
        return len(self.times)


def _on_grid(times: FloatArray, fps: int) -> bool:
    t = np.asarray(times, dtype=np.float64) - float(times[0])
    k = np.arange(len(t))
    return bool(np.all(np.abs(t - k / fps) <= TIMESTAMP_TOLERANCE))


def _grid(times: FloatArray, fps: int) -> FloatArray:
    duration = float(times[-1] - times[0])
    n = math.floor(duration * fps + 1e-9) + 1
    if not 0 < n <= MAX_EPISODE_FRAMES:
        raise ValidationError(
            f"an episode of {duration:.6g} s at {fps} Hz would have {n} frames; at most "
            f"{MAX_EPISODE_FRAMES} fit in one episode: pass a lower --fps")
    return np.arange(n) / fps


def _resampler(
    times: FloatArray, fps: int
) -> tuple[FloatArray, bool, Callable[[NDArray[Any]], NDArray[Any]],
           Callable[[NDArray[Any]], NDArray[Any]], Callable[[FloatArray], FloatArray]]:
    """Grid times, whether resampled, and (linear, previous-sample, slerp) resamplers."""
    t = np.asarray(times, dtype=np.float64) - float(times[0])
    if _on_grid(times, fps):
        grid = np.arange(len(t)) / fps

        def same(v: NDArray[Any]) -> NDArray[Any]:
            return np.asarray(v)

        def same_q(q: FloatArray) -> FloatArray:
            return np.asarray(q, dtype=np.float64)

        return grid, False, same, same, same_q
    grid = _grid(times, fps)
    prev = np.clip(np.searchsorted(t, grid + 1e-9, side="right") - 1, 0, len(t) - 1)

    def linear(v: NDArray[Any]) -> NDArray[Any]:
        a = np.asarray(v, dtype=np.float64)
        if a.ndim == 1:
            return np.interp(grid, t, a)
        return np.column_stack([np.interp(grid, t, a[:, j]) for j in range(a.shape[1])])

    def previous(v: NDArray[Any]) -> NDArray[Any]:
        return np.asarray(v)[prev]

    def slerp(q: FloatArray) -> FloatArray:
        return np.asarray(Slerp(t, Rotation.from_quat(np.asarray(q)))(grid).as_quat())

    return grid, True, linear, previous, slerp


def _labels_from_segments(
    n: int, segments: Iterable[tuple[int, int, str, int]]
) -> tuple[list[str], NDArray[np.int64]]:
    labels = [""] * n
    index = np.full(n, -1, dtype=np.int64)
    for first, last, label, seg in segments:
        for k in range(first, last + 1):
            labels[k] = label
            index[k] = seg
    return labels, index


def episode_from_demonstration(demo: Demonstration, fps: int) -> EpisodeData:
    """A demonstration on the ``fps`` grid; segment labels from :func:`tooluse.segment`."""
    from tooluse.errors import SegmentationError
    from tooluse.model.joints import arm_joint_columns
    from tooluse.segment import segment

    n0 = demo.n_samples
    try:
        seg = segment(demo)
        spans = [(s.start_index, s.end_index, s.label, s.index) for s in seg.segments]
    except SegmentationError:
        spans = []
    labels0, index0 = _labels_from_segments(n0, spans)
    grid, resampled, linear, previous, slerp = _resampler(demo.times, fps)
    columns = {arm: arm_joint_columns(demo, arm) for arm in ARMS}
    joints = None
    if demo.joint_positions is not None and all(c is not None for c in columns.values()):
        joints = {arm: linear(demo.joint_positions[:, columns[arm]]) for arm in ARMS}
    ap = np.hstack([linear(demo.action_point_positions), slerp(demo.action_point_quaternions)])
    label_idx = previous(np.arange(n0))
    return EpisodeData(
        tool=demo.tool, tool_arm=demo.tool_arm, times=grid,
        positions={a: linear(demo.arms[a].positions) for a in ARMS},
        quaternions={a: slerp(demo.arms[a].quaternions) for a in ARMS},
        joints=joints,
        gripper={a: linear(demo.arms[a].gripper) for a in ARMS},
        gripper_command={a: linear(demo.arms[a].gripper_command) for a in ARMS},
        activation={a: previous(demo.arms[a].activation).astype(bool) for a in ARMS},
        action_point=ap,
        labels=[labels0[int(k)] for k in label_idx],
        segment_index=index0[label_idx],
        kind="demonstration", source=demo.source, metadata=dict(demo.metadata),
        resampled=resampled,
    )


def episode_from_run(
    episode: Any, fps: int, plan: Plan | None = None, *, video: bool = False,
    width: int = 320, height: int = 240,
) -> EpisodeData:
    """A simulated :class:`~tooluse.sim.episode.Episode` on the ``fps`` grid.

    Segment labels and S1/S2 come from ``plan`` (the episode's plan): an arm is active
    while it executes a plan step; without the plan the labels are ``step<i>`` and both
    activations are off. ``video`` renders the head camera at every frame.
    """
    grid, resampled, linear, previous, slerp = _resampler(episode.times, fps)
    steps = np.asarray(previous(np.asarray(episode.step_index, dtype=np.int64)), dtype=np.int64)
    n = len(grid)
    labels = [""] * n
    seg_index = np.full(n, -1, dtype=np.int64)
    active = {a: np.zeros(n, dtype=bool) for a in ARMS}
    for k, s in enumerate(steps):
        if s < 0:
            continue
        if plan is not None and s < len(plan.steps):
            step = plan.steps[int(s)]
            labels[k] = step.label
            seg_index[k] = step.segment_index if step.segment_index >= 0 else int(s)
            active[step.arm][k] = True
        else:
            labels[k] = f"step{int(s)}"
            seg_index[k] = int(s)
    ap = episode.action_point
    render = None
    if video:
        render = _episode_renderer(episode, grid, width, height)
    return EpisodeData(
        tool=episode.tool, tool_arm=episode.tool_arm, times=grid,
        positions={a: linear(episode.ee_positions[a]) for a in ARMS},
        quaternions={a: slerp(episode.ee_quaternions[a]) for a in ARMS},
        joints={a: linear(episode.joint_positions[a]) for a in ARMS},
        gripper={a: linear(episode.gripper_opening[a]) for a in ARMS},
        gripper_command={a: linear(episode.gripper_command[a]) for a in ARMS},
        activation=active,
        action_point=np.tile(np.hstack([ap.position, ap.quaternion]), (n, 1)),
        labels=labels, segment_index=seg_index, kind="episode",
        source=f"tooluse.sim ({episode.plan_method})",
        metadata={"plan_method": episode.plan_method, "timed_out": bool(episode.timed_out),
                  **dict(episode.metadata)},
        render=render, resampled=resampled,
    )


def _episode_renderer(
    episode: Any, grid: FloatArray, width: int, height: int
) -> Callable[[int], NDArray[np.uint8]]:
    from tooluse.sim import render as sim_render
    from tooluse.sim.scene import build_scene

    scene = build_scene(episode.tool, episode.tool_arm, episode.action_point)
    t = np.asarray(episode.times, dtype=np.float64) - float(episode.times[0])
    index = np.clip(np.searchsorted(t, grid - 1e-9), 0, len(t) - 1)
    state: dict[str, Any] = {}

    def frame(k: int) -> NDArray[np.uint8]:
        import mujoco

        if "renderer" not in state:
            state["renderer"] = mujoco.Renderer(scene.model, height=height, width=width)
        sim_render.set_replay_state(scene, episode, int(index[k]))
        r = state["renderer"]
        r.update_scene(scene.data, "head_camera")
        img = np.asarray(r.render().copy(), dtype=np.uint8)
        if k == len(grid) - 1:
            r.close()
            state.clear()
            scene.reset()
        return img

    return frame


# ---------------------------------------------------------------------- sources
def _kind(path: Path) -> str | None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
    except (pa.ArrowException, OSError) as exc:
        raise FileFormatError(f"{str(path)!r} is not a readable Parquet file ({exc})") from exc
    raw = meta.get(b"tooluse")
    if raw is None:
        return None
    try:
        kind = json.loads(raw).get("kind")
    except (json.JSONDecodeError, AttributeError):
        return None
    return kind if isinstance(kind, str) else None


def find_sources(paths: Sequence[str | os.PathLike[str]]) -> list[tuple[Path, str]]:
    """The demonstration and episode files among ``paths`` (files, or folders searched
    recursively, e.g. a ``tooluse experiment`` results folder), as ``(path, kind)``."""
    out: list[tuple[Path, str]] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            found = [(f, _kind(f)) for f in sorted(p.rglob("*.parquet"))]
            out += [(f, k) for f, k in found if k in ("demonstration", "episode")]
        elif p.is_file():
            k = _kind(p)
            if k not in ("demonstration", "episode"):
                raise FileFormatError(
                    f"{str(p)!r} is a {k or 'non-tooluse'} file; export-dataset takes "
                    "demonstrations (tooluse teach/import) and simulated episodes "
                    "(*.episode.parquet from tooluse simulate/experiment)"
                )
            out.append((p, k))
        else:
            raise FileFormatError(f"{str(p)!r} does not exist")
    if not out:
        raise FileFormatError(
            f"no demonstration or episode file found in {[str(p) for p in paths]}; pass "
            "demonstration .parquet files or a folder holding *.episode.parquet runs"
        )
    return out


def load_source(
    path: Path, kind: str, fps: int, *, video: bool = False, width: int = 320,
    height: int = 240,
) -> EpisodeData:
    """Read one source file onto the ``fps`` grid (an episode finds its plan beside it:
    ``<stem>.plan.parquet`` next to ``<stem>.episode.parquet``)."""
    if kind == "demonstration":
        return episode_from_demonstration(Demonstration.from_parquet(path), fps)
    from tooluse.sim.episode import Episode

    ep = Episode.from_parquet(path)
    plan = None
    if path.name.endswith(".episode.parquet"):
        plan_path = path.with_name(path.name[: -len(".episode.parquet")] + ".plan.parquet")
        if plan_path.is_file():
            plan = Plan.from_parquet(plan_path)
    return episode_from_run(ep, fps, plan, video=video, width=width, height=height)


def source_fps(path: Path, kind: str) -> float:
    """The sample rate (Hz) of a source: 1 / median sample interval."""
    import pyarrow.parquet as pq

    t = np.asarray(pq.read_table(path, columns=["time"])["time"].to_numpy(), dtype=np.float64)
    if len(t) < 2:
        raise FileFormatError(f"{str(path)!r} has fewer than 2 samples")
    return float(1.0 / np.median(np.diff(t)))


# ---------------------------------------------------------------------- features
def _arm_names(arm: str, state: str) -> list[str]:
    if state == "joints":
        return [f"{arm}_{j}" for j in JOINT_SUFFIXES] + [f"{arm}_gripper"]
    return [f"{arm}_{c}" for c in _POSE] + [f"{arm}_gripper"]


def features(state: str, dtype: str, video_shape: tuple[int, int] | None, fps: int
             ) -> dict[str, dict[str, Any]]:
    """The ``features`` of ``meta/info.json`` for ``state`` "joints" or "pose"."""
    names = _arm_names("left", state) + _arm_names("right", state)
    out: dict[str, dict[str, Any]] = {
        "observation.state": {"dtype": dtype, "shape": [16], "names": names},
        "action": {"dtype": dtype, "shape": [16], "names": names},
        "observation.ee_pose": {"dtype": dtype, "shape": [14],
                                "names": [f"{a}_{c}" for a in ARMS for c in _POSE]},
        "observation.gripper_command": {"dtype": dtype, "shape": [2],
                                        "names": [f"{a}_gripper" for a in ARMS]},
        "observation.activation": {"dtype": dtype, "shape": [2], "names": list(ARMS)},
        "observation.action_point": {"dtype": dtype, "shape": [7], "names": list(_POSE)},
        "annotation.segment": {"dtype": "string", "shape": [1], "names": None},
        "annotation.segment_index": {"dtype": "int64", "shape": [1], "names": None},
    }
    if video_shape is not None:
        h, w = video_shape
        out[VIDEO_KEY] = {
            "dtype": "video", "shape": [h, w, 3], "names": ["height", "width", "channels"],
            "info": {"video.height": h, "video.width": w, "video.codec": "h264",
                     "video.pix_fmt": "yuv420p", "video.is_depth_map": False,
                     "video.fps": fps, "video.channels": 3, "has_audio": False},
        }
    out.update({
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    })
    return out


def _frame_arrays(ep: EpisodeData, state: str) -> dict[str, FloatArray]:
    """The numeric per-frame features of one episode (float64, before the cast)."""
    n = len(ep)
    blocks_s, blocks_a = [], []
    nxt = np.minimum(np.arange(n) + 1, n - 1)
    for arm in ARMS:
        if state == "joints":
            assert ep.joints is not None
            body = ep.joints[arm]
        else:
            body = np.hstack([ep.positions[arm], ep.quaternions[arm]])
        blocks_s += [body, ep.gripper[arm][:, None]]
        blocks_a += [body[nxt], ep.gripper_command[arm][:, None]]
    return {
        "observation.state": np.hstack(blocks_s),
        "action": np.hstack(blocks_a),
        "observation.ee_pose": np.hstack(
            [np.hstack([ep.positions[a], ep.quaternions[a]]) for a in ARMS]),
        "observation.gripper_command": np.column_stack([ep.gripper_command[a] for a in ARMS]),
        "observation.activation": np.column_stack(
            [ep.activation[a].astype(np.float64) for a in ARMS]),
        "observation.action_point": np.asarray(ep.action_point, dtype=np.float64),
    }


def _stats(values: NDArray[Any]) -> dict[str, NDArray[Any]]:
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        v = v[:, None]
    out = {"min": v.min(0), "max": v.max(0), "mean": v.mean(0), "std": v.std(0),
           "count": np.array([len(v)])}
    for q in QUANTILES:
        out[f"q{round(q * 100):02d}"] = np.quantile(v, q, axis=0)
    return out


def _merge_stats(parts: list[dict[str, NDArray[Any]]]) -> dict[str, NDArray[Any]]:
    """Pooled statistics (quantiles: count-weighted mean of the episodes', as LeRobot)."""
    counts = np.array([float(p["count"][0]) for p in parts])
    total = counts.sum()
    shape = (-1,) + (1,) * (np.asarray(parts[0]["mean"]).ndim)
    w = (counts / total).reshape(shape)
    means = np.stack([p["mean"] for p in parts])
    mean = (w * means).sum(0)
    var = (w * (np.stack([p["std"] for p in parts]) ** 2 + (means - mean) ** 2)).sum(0)
    out = {"min": np.stack([p["min"] for p in parts]).min(0),
           "max": np.stack([p["max"] for p in parts]).max(0),
           "mean": mean, "std": np.sqrt(var), "count": np.array([int(total)])}
    for key in parts[0]:
        if key.startswith("q"):
            out[key] = (w * np.stack([p[key] for p in parts])).sum(0)
    return out


def _image_stats(frames: list[NDArray[np.uint8]]) -> dict[str, NDArray[Any]]:
    """Per-channel statistics of images in [0, 1], shape (3, 1, 1) as LeRobot keeps them."""
    step = max(1, len(frames) // 100)
    px = np.stack(frames[::step]).astype(np.float64).reshape(-1, 3) / 255.0
    st = _stats(px)
    out: dict[str, NDArray[Any]] = {}
    for k, v in st.items():
        out[k] = np.array([len(frames)]) if k == "count" else v.reshape(3, 1, 1)
    return out


def _listify(stats: Mapping[str, Mapping[str, NDArray[Any]]]) -> dict[str, Any]:
    return {k: {s: np.asarray(v).tolist() for s, v in d.items()} for k, d in stats.items()}


# ---------------------------------------------------------------------- writing
def _table(columns: Mapping[str, Any], schema_types: Mapping[str, Any]) -> Any:
    import pyarrow as pa

    arrays = {}
    for name, values in columns.items():
        arrays[name] = pa.array(values, type=schema_types[name])
    return pa.table(arrays)


def _write_video(path: Path, ep: EpisodeData, fps: int) -> list[NDArray[np.uint8]]:
    import imageio.v2 as imageio

    assert ep.render is not None
    path.parent.mkdir(parents=True, exist_ok=True)
    frames: list[NDArray[np.uint8]] = []
    writer = imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                pixelformat="yuv420p", macro_block_size=8,
                                output_params=["-g", "2"])
    try:
        for k in range(len(ep)):
            img = ep.render(k)
            frames.append(img)
            writer.append_data(img)
    finally:
        writer.close()
    return frames


def write_dataset(
    episodes: Sequence[EpisodeData],
    out_dir: str | os.PathLike[str],
    *,
    fps: int,
    state: StateKind = "auto",
    dtype: Dtype = "float32",
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write ``episodes`` (already on the ``fps`` grid) as a LeRobot v3.0 dataset.

    ``state``: "joints" (14 joints + 2 grippers; every episode must have joints), "pose"
    (both end-effector poses + 2 grippers) or "auto" (joints when every episode has them).
    ``dtype``: of the float features; "float32" is what LeRobot policies train on,
    "float64" keeps every number of the source exactly. The folder is replaced atomically.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    if (isinstance(episodes, (str, bytes)) or not isinstance(episodes, Sequence)
            or not all(isinstance(e, EpisodeData) for e in episodes)):
        raise ValidationError(
            f"episodes must be a list of EpisodeData (episode_from_demonstration, "
            f"episode_from_run), got {type(episodes).__name__}")
    if not episodes:
        raise ValidationError("write_dataset needs at least one episode")
    if dtype not in ("float32", "float64"):
        raise ValidationError(f"dtype must be 'float32' or 'float64', got {dtype!r}")
    with_video = any(e.render is not None for e in episodes)
    fps = _check_fps(fps, with_video)
    with_joints = all(e.joints is not None for e in episodes)
    if state == "auto":
        state = "joints" if with_joints else "pose"
    elif state == "joints" and not with_joints:
        bad = next(i for i, e in enumerate(episodes) if e.joints is None)
        raise ValidationError(
            f"episode {bad} ({episodes[bad].source or episodes[bad].kind}) has no joint "
            "states, so observation.state cannot hold joints; use state='pose' (--state "
            "pose) to write end-effector poses instead"
        )
    elif state not in ("joints", "pose"):
        raise ValidationError(f"state must be 'auto', 'joints' or 'pose', got {state!r}")
    if with_video and not all(e.render is not None for e in episodes):
        raise ValidationError("either every episode has a head-camera video or none does; "
                              "demonstrations carry no images: export them without --video")
    video_shape: tuple[int, int] | None = None
    if with_video:
        first = episodes[0].render
        assert first is not None
        probe = first(0)
        video_shape = (int(probe.shape[0]), int(probe.shape[1]))
    feats = features(state, dtype, video_shape, fps)
    fl = pa.float32() if dtype == "float32" else pa.float64()
    types: dict[str, Any] = {}
    for name, ft in feats.items():
        if ft["dtype"] == "video":
            continue
        if ft["dtype"] == "string":
            types[name] = pa.string()
        elif ft["shape"] == [1]:
            types[name] = pa.float32() if ft["dtype"] == "float32" else pa.int64()
        else:
            types[name] = pa.list_(fl, ft["shape"][0])
    tasks = sorted({e.tool for e in episodes}, key=_tool_order)
    task_index = {t: i for i, t in enumerate(tasks)}

    with atomic_folder(out_dir, what="dataset folder", replaceable=earlier_export,
                       kind="export of tooluse export-dataset") as tmp:
        rows: list[dict[str, Any]] = []
        ep_stats_all: list[dict[str, dict[str, NDArray[Any]]]] = []
        offset = 0
        cast = np.float32 if dtype == "float32" else np.float64
        for e_idx, ep in enumerate(episodes):
            n = len(ep)
            chunk, file = divmod(e_idx, CHUNKS_SIZE)
            arrays = {k: np.asarray(v, dtype=np.float64).astype(cast)
                      for k, v in _frame_arrays(ep, state).items()}
            cols: dict[str, Any] = {k: list(v) for k, v in arrays.items()}
            cols["annotation.segment"] = list(ep.labels)
            cols["annotation.segment_index"] = np.asarray(ep.segment_index, dtype=np.int64)
            cols["timestamp"] = ep.times.astype(np.float32)
            cols["frame_index"] = np.arange(n, dtype=np.int64)
            cols["episode_index"] = np.full(n, e_idx, dtype=np.int64)
            cols["index"] = np.arange(offset, offset + n, dtype=np.int64)
            cols["task_index"] = np.full(n, task_index[ep.tool], dtype=np.int64)
            order = [k for k in feats if k in cols]
            table = _table({k: cols[k] for k in order}, types)
            data_path = tmp / DATA_PATH.format(chunk_index=chunk, file_index=file)
            data_path.parent.mkdir(parents=True, exist_ok=True)
            pq.write_table(table, data_path, compression="snappy")
            st: dict[str, dict[str, NDArray[Any]]] = {
                k: _stats(v.astype(np.float64)) for k, v in arrays.items()}
            for k in ("annotation.segment_index", "frame_index", "episode_index", "index",
                      "task_index", "timestamp"):
                st[k] = _stats(np.asarray(cols[k], dtype=np.float64))
            row: dict[str, Any] = {
                "episode_index": e_idx, "tasks": [task_string(ep.tool)], "length": n,
                "data/chunk_index": chunk, "data/file_index": file,
                "dataset_from_index": offset, "dataset_to_index": offset + n,
            }
            if with_video:
                vpath = tmp / VIDEO_PATH.format(video_key=VIDEO_KEY, chunk_index=chunk,
                                                file_index=file)
                frames = _write_video(vpath, ep, fps)
                st[VIDEO_KEY] = _image_stats(frames)
                row.update({f"videos/{VIDEO_KEY}/chunk_index": chunk,
                            f"videos/{VIDEO_KEY}/file_index": file,
                            f"videos/{VIDEO_KEY}/from_timestamp": 0.0,
                            f"videos/{VIDEO_KEY}/to_timestamp": n / fps})
            row["meta/episodes/chunk_index"] = 0
            row["meta/episodes/file_index"] = 0
            for feat, d in st.items():
                for s, v in d.items():
                    row[f"stats/{feat}/{s}"] = np.asarray(v).tolist()
            rows.append(row)
            ep_stats_all.append(st)
            offset += n
            if progress is not None:
                progress(e_idx + 1, len(episodes))
        meta = tmp / "meta"
        (meta / "episodes/chunk-000").mkdir(parents=True, exist_ok=True)
        ep_table = pa.Table.from_pylist(rows)
        pq.write_table(ep_table, tmp / EPISODES_PATH.format(chunk_index=0, file_index=0))
        _write_tasks(tmp / "meta/tasks.parquet", [task_string(t) for t in tasks])
        merged = {k: _merge_stats([s[k] for s in ep_stats_all]) for k in ep_stats_all[0]}
        (meta / "stats.json").write_text(json.dumps(_listify(merged), indent=2),
                                         encoding="utf-8")
        info = {
            "codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE,
            "total_episodes": len(episodes), "total_frames": offset,
            "total_tasks": len(tasks), "chunks_size": CHUNKS_SIZE,
            "data_files_size_in_mb": 100, "video_files_size_in_mb": 200, "fps": fps,
            "splits": {"train": f"0:{len(episodes)}"},
            "data_path": DATA_PATH,
            "video_path": VIDEO_PATH if with_video else None,
            "features": feats,
        }
        (meta / "info.json").write_text(json.dumps(info, indent=4), encoding="utf-8")
        tooluse_meta = {
            "kind": "lerobot-dataset", "schema_version": TOOLUSE_META_SCHEMA_VERSION,
            "state": state, "dtype": dtype,
            "episodes": [{"tool": e.tool, "tool_arm": e.tool_arm, "kind": e.kind,
                          "source": e.source, "resampled": e.resampled,
                          "metadata": e.metadata} for e in episodes],
        }
        (tmp / TOOLUSE_META).write_text(json.dumps(tooluse_meta, indent=2, default=_json),
                                        encoding="utf-8")
    return Path(os.fspath(out_dir))


#: The files an export writes (relative to the dataset folder), as patterns.
_EXPORT_LAYOUT = re.compile(
    r"(meta/|meta/(info|stats|tooluse)\.json|meta/tasks\.parquet|meta/episodes/"
    r"|meta/episodes/chunk-\d{3,}/(file-\d{3,}\.parquet)?"
    r"|data/|data/chunk-\d{3,}/(file-\d{3,}\.parquet)?"
    r"|videos/|videos/[\w.]+/|videos/[\w.]+/chunk-\d{3,}/(file-\d{3,}\.mp4)?)")


def earlier_export(folder: Path) -> str | None:
    """``None`` if ``folder`` is a dataset that :func:`export_dataset` wrote (its
    ``meta/tooluse.json`` says so and it holds only the files an export writes), else why
    not: an export replaces such a folder, and refuses any other non-empty folder."""
    entries = folder_entries(folder)
    if entries is None:
        return "it holds a symbolic link or too many files"
    stray = [e for e in entries if not _EXPORT_LAYOUT.fullmatch(e)]
    if stray:
        return f"it holds {stray[0]!r}"
    meta = folder / TOOLUSE_META
    try:
        if meta.stat().st_size > 64 * 1024 * 1024:
            return f"{TOOLUSE_META} is too large"
        kind = json.loads(meta.read_bytes()).get("kind")
    except (OSError, ValueError, RecursionError, AttributeError):
        return f"it has no readable {TOOLUSE_META}"
    if kind != "lerobot-dataset":
        return f"{TOOLUSE_META} does not describe a tooluse dataset"
    return None


def _json(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def _write_tasks(path: Path, tasks: list[str]) -> None:
    """``tasks.parquet`` as LeRobot writes it with pandas: the task string is the index."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({"task_index": pa.array(range(len(tasks)), type=pa.int64()),
                      "task": pa.array(tasks, type=pa.string())})
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode",
                            "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
             "numpy_type": "int64", "metadata": None},
            {"name": "task", "field_name": "task", "pandas_type": "unicode",
             "numpy_type": "object", "metadata": None},
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.3",
    }
    table = table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})
    pq.write_table(table, path)


def export_dataset(
    sources: Sequence[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    *,
    fps: int | None = None,
    state: StateKind = "auto",
    dtype: Dtype = "float32",
    video: bool = False,
    video_size: tuple[int, int] = (320, 240),
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write the demonstrations and simulated episodes among ``sources`` (files or folders)
    as a LeRobot v3.0 dataset in ``out_dir``, one episode per source, in the given order.

    ``fps``: the dataset's frame rate; default the first source's sample rate, rounded.
    ``video``: render the head camera of every simulated episode (``video_size`` = width,
    height); demonstrations have no images, so a dataset with video holds episodes only.
    """
    if isinstance(sources, (str, bytes, os.PathLike)) or not isinstance(sources, Sequence):
        raise ValidationError(
            f"sources must be a list of paths, got {type(sources).__name__}; pass e.g. "
            "['demo.parquet']")
    paths = [input_path(s, "source") for s in sources]
    if state not in ("auto", "joints", "pose"):
        raise ValidationError(f"state must be 'auto', 'joints' or 'pose', got {state!r}")
    if dtype not in ("float32", "float64"):
        raise ValidationError(f"dtype must be 'float32' or 'float64', got {dtype!r}")
    if progress is not None and not callable(progress):
        raise ValidationError(f"progress must be a function (done, total), got "
                              f"{type(progress).__name__}")
    if fps is not None:
        _check_fps(fps, video)
    if not isinstance(video, bool):
        raise ValidationError(f"video must be True or False, got {video!r}")
    if video:
        _check_video_size(video_size)
    inputs = [p for p in paths if p.exists()]
    check_output_folder(out_dir, what="dataset folder", inputs=inputs,
                        replaceable=earlier_export, kind="export of tooluse export-dataset")
    found = find_sources(paths)
    if fps is None:
        rate = source_fps(*found[0])
        if not (math.isfinite(rate) and FPS_RANGE[0] - 0.5 <= rate < FPS_RANGE[1] + 0.5):
            raise ValidationError(
                f"{str(found[0][0])!r} is sampled at {rate:.3g} Hz, outside "
                f"{FPS_RANGE[0]}..{FPS_RANGE[1]} Hz; pass fps (--fps)")
        fps = _check_fps(round(rate), video)
    if video and any(k == "demonstration" for _, k in found):
        first = next(p for p, k in found if k == "demonstration")
        raise ValidationError(
            f"{str(first)!r} is a demonstration, which has no head-camera images; export "
            "demonstrations without --video, or pass only simulated episodes"
        )
    width, height = video_size if video else (320, 240)
    eps = [load_source(p, k, fps, video=video, width=width, height=height) for p, k in found]
    return write_dataset(eps, out_dir, fps=fps, state=state, dtype=dtype, progress=progress)


def _check_fps(fps: object, video: bool) -> int:
    top = VIDEO_FPS_MAX if video else FPS_RANGE[1]
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or not (
            FPS_RANGE[0] <= fps <= top):
        with_video = " with video" if video else ""
        raise ValidationError(
            f"fps must be a whole number of frames per second in {FPS_RANGE[0]}..{top}"
            f"{with_video}, got {fps!r}")
    return int(fps)


def _check_video_size(size: object) -> tuple[int, int]:
    (w_lo, w_hi), (h_lo, h_hi) = VIDEO_SIZE_RANGE
    ok = (isinstance(size, (tuple, list)) and len(size) == 2
          and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in size))
    if ok:
        w, h = int(size[0]), int(size[1])  # type: ignore[index]
        ok = (w_lo <= w <= w_hi and h_lo <= h <= h_hi and w % VIDEO_BLOCK == 0
              and h % VIDEO_BLOCK == 0)
    if not ok:
        raise ValidationError(
            f"video size must be (width, height) in pixels, multiples of {VIDEO_BLOCK}, width "
            f"{w_lo}..{w_hi} and height {h_lo}..{h_hi} (the head camera's largest image), got "
            f"{size!r}; e.g. 320x240")
    return w, h


# ---------------------------------------------------------------------- reading
@dataclass(frozen=True)
class Columns:
    """Which columns of which feature hold one signal: names (from the feature's
    ``names``) or integer positions."""

    feature: str
    columns: tuple[str | int, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.feature, str) or not self.feature:
            raise ValidationError(f"Columns.feature must be a feature name (a non-empty "
                                  f"string), got {seen(self.feature)}")
        if not isinstance(self.columns, tuple | list) or not self.columns:
            raise ValidationError(f"Columns.columns must be a non-empty tuple of column names "
                                  f"or positions, got {seen(self.columns)}")
        object.__setattr__(self, "columns", tuple(
            check_column_ref(f"Columns.columns[{k}]", c) for k, c in enumerate(self.columns)))

    @classmethod
    def parse(cls, where: str, data: Any, width: int) -> Columns:
        """``{ feature = "...", columns = [...] }`` of ``width`` columns (default: the
        feature's first ``width``); ``where`` names the table in messages."""
        width = as_int("width", width, low=1, high=64)
        where = where if isinstance(where, str) and where.isprintable() else seen(where)
        if not isinstance(data, Mapping) or "feature" not in data:
            raise ValidationError(
                f"{where} must be a table {{ feature = \"...\", columns = [...] }}, got "
                f"{seen(data)}"
            )
        check_keys(where, data, ("feature", "columns"))
        feature = data["feature"]
        if not isinstance(feature, str) or not feature.strip():
            raise ValidationError(f"{where}.feature must be a feature name (a non-empty "
                                  f"string), got {seen(feature)}")
        cols = data.get("columns", list(range(width)))
        if isinstance(cols, str | int):
            cols = [cols]
        if not isinstance(cols, list | tuple):
            raise ValidationError(f"{where}.columns must be a list of {width} column names or "
                                  f"positions, got {seen(cols)}")
        if len(cols) != width:
            raise ValidationError(f"{where}.columns must name {width} columns, got {len(cols)}")
        refs = tuple(check_column_ref(f"{where}.columns[{k}]", c) for k, c in enumerate(cols))
        return cls(feature, refs)


@dataclass(frozen=True)
class ArmMapping:
    pose: Columns | None = None  #: x, y, z + quaternion (order: DatasetMapping.quaternion)
    joints: Columns | None = None  #: Baxter's s0..w2 (rad), for ``pose_from = "fk"``
    gripper: Columns | None = None  #: measured opening
    gripper_command: Columns | None = None  #: commanded opening (default: the measured)
    activation: Columns | None = None  #: S_i (> 0.5 is on); None: see activation_rule

    def __post_init__(self) -> None:
        for name, width in _ARM_SIGNALS.items():
            value = getattr(self, name)
            if value is None:
                continue
            if not isinstance(value, Columns):
                raise ValidationError(f"ArmMapping.{name} must be a Columns or None, got "
                                      f"{type(value).__name__} {seen(value)}")
            if len(value.columns) != width:
                raise ValidationError(f"ArmMapping.{name} must name {width} columns, got "
                                      f"{len(value.columns)}")


#: The signals of an arm and their widths.
_ARM_SIGNALS = {"pose": 7, "joints": 7, "gripper": 1, "gripper_command": 1, "activation": 1}
_MAPPING_KEYS = ("tool", "tool_arm", "quaternion", "pose_from", "left", "right",
                 "action_point", "gripper", "activation", "metadata")
#: Fastest hand (m/s) ``moving_speed`` may name, and largest |gripper scale or offset|.
MAX_MOVING_SPEED = 100.0
MAX_GRIPPER_SCALE = 1e6


@dataclass(frozen=True)
class DatasetMapping:
    """How to read a foreign LeRobot episode as a Demonstration (a TOML file; see
    ``docs/lerobot.md``). Its values are checked when it is built."""

    tool: str
    tool_arm: str
    arms: Mapping[str, ArmMapping]
    action_point: Columns | None = None
    action_point_pose: tuple[float, ...] | None = None  #: a fixed P, x y z qx qy qz qw
    quaternion: Literal["xyzw", "wxyz"] = "xyzw"
    pose_from: Literal["feature", "fk"] = "feature"
    gripper_scale: float = 1.0  #: opening = scale * value + offset (e.g. 0.01 for 0..100)
    gripper_offset: float = 0.0
    activation_rule: Literal["feature", "moving"] = "feature"
    moving_speed: float = 0.01  #: m/s, for activation_rule = "moving"
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        w = "DatasetMapping"
        check_tool(f"{w}.tool", self.tool)
        check_arm(f"{w}.tool_arm", self.tool_arm)
        if not isinstance(self.arms, Mapping) or any(
                not isinstance(self.arms.get(a), ArmMapping) for a in ARMS):
            raise ValidationError(f"{w}.arms must map 'left' and 'right' to an ArmMapping, "
                                  f"got {seen(self.arms)}")
        check_choice(f"{w}.quaternion", self.quaternion, ("xyzw", "wxyz"))
        check_choice(f"{w}.pose_from", self.pose_from, ("feature", "fk"))
        check_choice(f"{w}.activation_rule", self.activation_rule, ("feature", "moving"))
        for arm in ARMS:
            am = self.arms[arm]
            if (am.joints if self.pose_from == "fk" else am.pose) is None:
                raise ValidationError(
                    f"{w}.arms[{arm!r}] needs {'joints' if self.pose_from == 'fk' else 'pose'}"
                    f" for pose_from = {self.pose_from!r}")
            if am.gripper is None:
                raise ValidationError(f"{w}.arms[{arm!r}] needs a gripper")
            if self.activation_rule == "feature" and am.activation is None:
                raise ValidationError(f"{w}.arms[{arm!r}] needs an activation for "
                                      "activation_rule = 'feature'")
        if (self.action_point is None) == (self.action_point_pose is None):
            raise ValidationError(f"{w} needs exactly one of action_point (Columns of 7) and "
                                  "action_point_pose (x, y, z, qx, qy, qz, qw)")
        if self.action_point is not None and (
                not isinstance(self.action_point, Columns) or len(self.action_point.columns) != 7):
            raise ValidationError(f"{w}.action_point must be a Columns of 7 columns, got "
                                  f"{seen(self.action_point)}")
        if self.action_point_pose is not None:
            pose = check_numbers(f"{w}.action_point_pose", self.action_point_pose, 7,
                                 "give x y z qx qy qz qw")
            norm = math.sqrt(sum(v * v for v in pose[3:]))
            if not 1e-6 < norm < 1e6:
                raise ValidationError(
                    f"{w}.action_point_pose has the quaternion {seen(pose[3:])} of norm "
                    f"{norm:.3g}, which cannot be made a unit quaternion; give qx qy qz qw of "
                    "a rotation (0 0 0 1 for none)")
            object.__setattr__(self, "action_point_pose", pose)
        object.__setattr__(self, "gripper_scale", _gripper_number(
            f"{w}.gripper_scale", self.gripper_scale, nonzero=True))
        object.__setattr__(self, "gripper_offset", _gripper_number(
            f"{w}.gripper_offset", self.gripper_offset))
        object.__setattr__(self, "moving_speed", as_float(
            f"{w}.moving_speed", self.moving_speed, low=0.0, low_open=True,
            high=MAX_MOVING_SPEED, unit="m/s", fix="0.01 m/s is a slowly moving hand"))
        if not isinstance(self.metadata, Mapping):
            raise ValidationError(f"{w}.metadata must be a table, got {seen(self.metadata)}")
        check_json_values(f"{w}.metadata", self.metadata)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "mapping") -> DatasetMapping:
        """The mapping in ``data`` (a decoded TOML file); ``where`` names it in messages.

        Every key is checked: an unknown key (at any level), a missing signal or a value
        of the wrong type is a ValidationError naming its key path."""
        if not isinstance(where, str):
            raise ValidationError(f"where must be a string naming the mapping, got "
                                  f"{seen(where)}")
        if not where.isprintable():  # a file name with a newline: messages stay one line
            where = seen(where)
        check_table(where, data, "a mapping is a TOML table (docs/lerobot.md)")
        check_keys(where, data, _MAPPING_KEYS)
        for key in ("tool", "tool_arm"):
            if key not in data:
                raise ValidationError(f"{where} needs {key!r} (the tool demonstrated and the "
                                      "arm holding it)")
        tool = check_tool(f"{where}.tool", data["tool"])
        tool_arm = check_arm(f"{where}.tool_arm", data["tool_arm"])
        pose_from = check_choice(f"{where}.pose_from", data.get("pose_from", "feature"),
                                 ("feature", "fk"))
        quat = check_choice(f"{where}.quaternion", data.get("quaternion", "xyzw"),
                            ("xyzw", "wxyz"))
        act = check_table(f"{where}.activation", data.get("activation", {}),
                          "[activation] holds rule and moving_speed")
        check_keys(f"{where}.activation", act, ("rule", "moving_speed"))
        rule = check_choice(f"{where}.activation.rule", act.get("rule", "feature"),
                            ("feature", "moving"))
        moving_speed = as_float(f"{where}.activation.moving_speed",
                                act.get("moving_speed", 0.01), low=0.0, low_open=True,
                                high=MAX_MOVING_SPEED, unit="m/s",
                                fix="0.01 m/s is a slowly moving hand")
        arms = {}
        for arm in ARMS:
            a = data.get(arm)
            if not isinstance(a, Mapping):
                raise ValidationError(f"{where} needs a [{arm}] table mapping that arm's "
                                      f"features, got {seen(a)}")
            check_keys(f"{where}.{arm}", a, tuple(_ARM_SIGNALS))
            parsed = {key: Columns.parse(f"{where}.{arm}.{key}", a[key], width)
                      for key, width in _ARM_SIGNALS.items() if key in a}
            am = ArmMapping(**parsed)
            if pose_from == "feature" and am.pose is None:
                raise ValidationError(
                    f"{where}.{arm} needs 'pose' (the end-effector pose, 7 columns), or set "
                    "pose_from = \"fk\" and map 'joints' (Baxter's s0..w2)")
            if pose_from == "fk" and am.joints is None:
                raise ValidationError(f"{where}.{arm} needs 'joints' for pose_from = \"fk\"")
            if am.gripper is None:
                raise ValidationError(f"{where}.{arm} needs 'gripper' (the gripper opening)")
            if rule == "feature" and am.activation is None:
                raise ValidationError(
                    f"{where}.{arm} needs 'activation' (S_i), or set [activation] rule = "
                    "\"moving\" to take an arm as active while its hand moves")
            arms[arm] = am
        if "action_point" not in data:
            raise ValidationError(f"{where} needs [action_point]: a feature (feature, columns) "
                                  "or a fixed pose = [x, y, z, qx, qy, qz, qw]")
        ap = check_table(f"{where}.action_point", data["action_point"],
                         "give feature (and columns), or a fixed pose = [x, y, z, qx, qy, qz, "
                         "qw]")
        ap_cols, ap_pose = None, None
        if "pose" in ap:
            check_keys(f"{where}.action_point", ap, ("pose",))
            ap_pose = check_numbers(f"{where}.action_point.pose", ap["pose"], 7,
                                    "give x y z qx qy qz qw (m, a unit quaternion)")
            norm = math.sqrt(sum(v * v for v in ap_pose[3:]))
            if not 1e-6 < norm < 1e6:
                raise ValidationError(
                    f"{where}.action_point.pose has the quaternion {seen(list(ap_pose[3:]))} "
                    f"of norm {norm:.3g}, which cannot be made a unit quaternion; give qx qy "
                    "qz qw of a rotation (0 0 0 1 for none)")
        else:
            ap_cols = Columns.parse(f"{where}.action_point", ap, 7)
        grip = check_table(f"{where}.gripper", data.get("gripper", {}),
                           "[gripper] holds scale and offset")
        check_keys(f"{where}.gripper", grip, ("scale", "offset"))
        scale = _gripper_number(f"{where}.gripper.scale", grip.get("scale", 1.0), nonzero=True)
        offset = _gripper_number(f"{where}.gripper.offset", grip.get("offset", 0.0))
        meta = check_table(f"{where}.metadata", data.get("metadata", {}),
                           "[metadata] holds values copied into the demonstration")
        check_json_values(f"{where}.metadata", meta)
        return cls(
            tool=tool, tool_arm=tool_arm, arms=arms, action_point=ap_cols,
            action_point_pose=ap_pose, quaternion="wxyz" if quat == "wxyz" else "xyzw",
            pose_from="fk" if pose_from == "fk" else "feature",
            gripper_scale=scale, gripper_offset=offset,
            activation_rule="moving" if rule == "moving" else "feature",
            moving_speed=moving_speed, metadata=dict(meta),
        )

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> DatasetMapping:
        """Read a mapping file (TOML, UTF-8; the limits of :mod:`tooluse._textfile`)."""
        from tooluse import _textfile

        p = _textfile.check_path(path, "mapping file")
        data = _textfile.read_toml(p, "mapping file")
        return cls.from_dict(data, where=str(p))


def _gripper_number(where: str, value: Any, nonzero: bool = False) -> float:
    v = as_float(where, value, low=-MAX_GRIPPER_SCALE, high=MAX_GRIPPER_SCALE,
                 fix="opening = scale * value + offset, e.g. scale = 0.01 for 0..100")
    if nonzero and v == 0.0:
        raise ValidationError(f"{where} must not be 0 (every opening would be the offset); "
                              "e.g. scale = 0.01 for grippers recorded 0..100")
    return v


def _own_mapping(state: str, tool: str, tool_arm: str, metadata: Mapping[str, Any]
                 ) -> DatasetMapping:
    arms = {}
    for k, arm in enumerate(ARMS):
        arms[arm] = ArmMapping(
            pose=Columns("observation.ee_pose", tuple(f"{arm}_{c}" for c in _POSE)),
            joints=(Columns("observation.state", tuple(f"{arm}_{j}" for j in JOINT_SUFFIXES))
                    if state == "joints" else None),
            gripper=Columns("observation.state", (f"{arm}_gripper",)),
            gripper_command=Columns("observation.gripper_command", (f"{arm}_gripper",)),
            activation=Columns("observation.activation", (k,)),
        )
    return DatasetMapping(tool=tool, tool_arm=tool_arm, arms=arms,
                          action_point=Columns("observation.action_point", tuple(range(7))),
                          metadata=metadata)


def _load_json(path: Path) -> Any:
    """A dataset's JSON file (UTF-8; the limits of :mod:`tooluse._textfile`)."""
    from tooluse import _textfile

    return _textfile.read_json(path, "dataset file", allow_nan=True)


def _dataset_root(root: object) -> tuple[Path, Path]:
    """The dataset folder and its ``meta/info.json``; a FileFormatError if there is none."""
    r = input_path(root, "dataset folder")
    p = r / "meta" / "info.json"
    try:
        found = p.is_file()
    except OSError as exc:
        raise FileFormatError(f"{str(r)!r} cannot be read as a LeRobot dataset "
                              f"({os_error_message(exc)})") from exc
    if not found:
        raise FileFormatError(f"{str(r)!r} is not a LeRobot dataset: {str(p)!r} is missing; "
                              "pass the dataset's folder (the one holding meta/ and data/)")
    return r, p


def dataset_info(root: str | os.PathLike[str]) -> dict[str, Any]:
    """``meta/info.json`` of the dataset in ``root``, checked: LeRobot v3.x, an integer
    ``fps``, the totals, the ``features`` and a ``data_path`` template that stays inside
    the dataset (a FileFormatError naming the key otherwise)."""
    r, p = _dataset_root(root)
    return check_info(_load_json(p), repr(str(p)), str(r))


def _check_episode(r: Path, episode: object, info: Mapping[str, Any]) -> int:
    ep = as_int("episode", episode, low=0, fix="pass the index of an episode (0 for the first)")
    total = int(info["total_episodes"])
    if ep >= total:
        raise ValidationError(f"episode {seen(ep)} is out of range: {str(r)!r} has {total} "
                              f"episodes ({'0..' + str(total - 1) if total else 'none'})")
    return ep


def _episode_row(root: Path, episode: int) -> tuple[dict[str, int], Path]:
    """The row of ``episode`` in ``meta/episodes/*/*.parquet`` (its length and data file)
    and the file it is in; every file is checked (columns, types, duplicated indices)."""
    ep_dir = root / "meta" / "episodes"
    what = "episode metadata"
    try:
        files = sorted(ep_dir.glob("*/*.parquet")) if ep_dir.is_dir() else []
    except OSError as exc:
        raise FileFormatError(f"{str(ep_dir)!r} cannot be read ({os_error_message(exc)})") \
            from exc
    if not files:
        raise FileFormatError(f"{str(root)!r} has no meta/episodes/*/*.parquet; is the dataset "
                              "complete?")
    row: dict[str, int] | None = None
    where = files[0]
    earlier = np.empty(0, dtype=np.int64)
    for f in files:
        inside(root, f, what)
        if not f.is_file():  # a folder, a FIFO (which would block the read)
            raise FileFormatError(f"{str(f)!r} ({what}) is not a regular file; is the "
                                  "dataset complete?")
        table = read_columns(f, what, EPISODE_COLUMNS, required=EPISODE_COLUMNS,
                             max_rows=MAX_EPISODES)
        cols = {c: int_column(table, c, f, what) for c in EPISODE_COLUMNS}
        idx = cols["episode_index"]
        values, counts = np.unique(idx, return_counts=True)
        again = values[counts > 1] if values.size else values
        if again.size == 0:
            again = np.intersect1d(values, earlier)
        if again.size:
            raise FileFormatError(
                f"{str(f)!r} ({what}) lists episode_index {int(again[0])} more than once (in "
                "meta/episodes); each episode has one row: fix or export the dataset again")
        earlier = np.union1d(earlier, values)
        hit = np.flatnonzero(idx == episode)
        if hit.size:
            row = {c: int(cols[c][hit[0]]) for c in EPISODE_COLUMNS}
            where = f
    if row is None:
        raise FileFormatError(f"{str(root)!r}: episode {episode} is not in meta/episodes; is "
                              "the dataset complete?")
    limits = {"length": MAX_EPISODE_FRAMES, "data/chunk_index": MAX_FILE_INDEX,
              "data/file_index": MAX_FILE_INDEX}
    for key, high in limits.items():
        if not 0 <= row[key] <= high:
            raise FileFormatError(f"{str(where)!r} ({what}): {key} of episode {episode} is "
                                  f"{row[key]}; it must be in [0, {high}]")
    return row, where


def _episode_rows(root: Path, episode: int, info: Mapping[str, Any],
                  features: Iterable[str] = ()) -> tuple[Any, NDArray[np.int64], Path]:
    """The frames of ``episode`` (a pyarrow table of the index columns and ``features``,
    sorted by frame), their frame indices and the data file they come from."""
    import pyarrow as pa

    row, ep_file = _episode_row(root, episode)
    info_src = repr(str(root / "meta" / "info.json"))
    data_path = dataset_file(root, info, info_src, row["data/chunk_index"],
                             row["data/file_index"])
    try:
        found = data_path.is_file()
    except OSError as exc:
        raise FileFormatError(f"{str(data_path)!r} (episode {episode}'s data) cannot be read "
                              f"({os_error_message(exc)})") from exc
    if not found:
        raise FileFormatError(f"{str(data_path)!r} (episode {episode}'s data) is missing")
    what = f"episode {episode}'s data"
    index_cols = ("episode_index", "frame_index")
    table = read_columns(data_path, what, [*index_cols, *features], required=index_cols,
                         max_rows=MAX_DATA_FILE_ROWS)
    mask = int_column(table, "episode_index", data_path, what) == episode
    table = table.filter(pa.array(mask))
    if table.num_rows != row["length"]:
        raise FileFormatError(f"episode {episode} has {table.num_rows} frames in "
                              f"{str(data_path)!r}, {str(ep_file)!r} says {row['length']}; "
                              "fix or export the dataset again")
    frames = int_column(table, "frame_index", data_path, what)
    if frames.size and int(frames.min()) < 0:
        raise FileFormatError(f"{str(data_path)!r} ({what}): frame_index is {int(frames.min())}"
                              "; frame indices count from 0")
    order = np.argsort(frames, kind="stable")
    frames = frames[order]
    dup = np.flatnonzero(np.diff(frames) == 0)
    if dup.size:
        raise FileFormatError(f"{str(data_path)!r} ({what}): frame_index {int(frames[dup[0]])} "
                              "appears more than once; each frame has one row")
    return table.take(pa.array(order)), frames, data_path


def _select(table: Any, info: Mapping[str, Any], cols: Columns, where: str,
            data_path: Path) -> FloatArray:
    """The columns ``cols`` of the episode's frames, checked: numbers of the declared
    width, no nulls, finite, |value| <= MAX_MAGNITUDE."""
    feats = info["features"]
    if cols.feature not in feats:
        raise ValidationError(
            f"{where}: feature {cols.feature!r} is not in the dataset (it has "
            f"{sorted(k for k in feats if feats[k].get('dtype') != 'video')})")
    if cols.feature not in table.column_names:
        raise FileFormatError(f"{str(data_path)!r} has no column {cols.feature!r}, which "
                              "meta/info.json declares; fix or export the dataset again")
    values = numeric_rows(table[cols.feature], cols.feature, data_path)
    width = values.shape[1]
    shape = feats[cols.feature]["shape"]
    declared = math.prod(int(s) for s in shape)
    if width != declared:
        raise FileFormatError(f"{str(data_path)!r}: feature {cols.feature!r} has rows of "
                              f"{width} values; meta/info.json declares shape {shape}")
    names = feats[cols.feature].get("names")
    if isinstance(names, Mapping):  # LeRobot v2 style {"motors": [...]}
        names = next(iter(names.values()), None)
    picks = []
    for c in cols.columns:
        if isinstance(c, int):
            if not (0 <= c < width):
                raise ValidationError(f"{where}: column {c} is out of range for "
                                      f"{cols.feature!r} of width {width}")
            picks.append(c)
        else:
            if not names or c not in names:
                raise ValidationError(
                    f"{where}: {cols.feature!r} has no column named {c!r} (names: "
                    f"{seen(names)}); name a column of the feature or give its index")
            k = list(names).index(c)
            if k >= width:
                raise FileFormatError(f"{str(data_path)!r}: feature {cols.feature!r} names "
                                      f"{c!r} as column {k}, but its rows have {width} values")
            picks.append(k)
    out = values[:, picks]
    check_finite_rows(out, f"{where} ({cols.feature!r} in {str(data_path)!r})",
                      [str(c) for c in cols.columns])
    return out


def _unit_quaternions(quat: FloatArray, where: str, what: str) -> FloatArray:
    from tooluse.errors import DemonstrationError

    norms = np.linalg.norm(quat, axis=1, keepdims=True)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        k = int(np.argmax(np.abs(norms[:, 0] - 1.0) > 1e-3))
        raise DemonstrationError(
            f"{where}: the {what} quaternion at frame {k} has norm {norms[k, 0]:.4g}; map "
            "the pose's 7 columns as x, y, z and a unit quaternion (set quaternion = "
            "\"wxyz\" if w comes first)")
    return np.asarray(quat / np.where(np.abs(norms - 1) > 1e-12, norms, 1.0))


def _features_of(mapping: DatasetMapping) -> list[str]:
    cols = [c for am in mapping.arms.values()
            for c in (am.pose, am.joints, am.gripper, am.gripper_command, am.activation)]
    cols.append(mapping.action_point)
    return list(dict.fromkeys(c.feature for c in cols if c is not None))


def read_episode(
    root: str | os.PathLike[str], episode: int, mapping: DatasetMapping | None = None
) -> Demonstration:
    """Episode ``episode`` of the LeRobot v3 dataset in ``root`` as a Demonstration.

    A dataset written by :func:`export_dataset` is read without ``mapping`` (its
    ``meta/tooluse.json`` says the tool, the tool arm and the layout); any other needs one.
    Times are ``frame_index / fps``. What the dataset says about itself is checked
    (``meta/info.json``, ``meta/tooluse.json``, the episode rows, the data columns): a
    defect is a FileFormatError naming the file and the key or column; a bad argument a
    ValidationError.
    """
    from tooluse.errors import DemonstrationError

    r, _ = _dataset_root(root)
    if mapping is not None:
        check_instance("mapping", mapping, DatasetMapping,
                       "build one with DatasetMapping.from_file(path) or from_dict(...)")
    info = dataset_info(r)
    ep = _check_episode(r, episode, info)
    if mapping is None:
        meta_path = r / TOOLUSE_META
        try:
            own_found = meta_path.is_file()
        except OSError:
            own_found = False
        if not own_found:
            raise ValidationError(
                f"{str(r)!r} was not written by tooluse; pass a mapping (--mapping map.toml) "
                "that says which features hold the poses, grippers and activation "
                "(docs/lerobot.md)")
        state, meta = check_tooluse_meta(_load_json(meta_path), repr(str(meta_path)), ep,
                                         TOOLUSE_META_SCHEMA_VERSION)
        mapping = _own_mapping(state, meta["tool"], meta["tool_arm"], meta["metadata"])
        source = f"lerobot:{r.name}/{ep}:{meta['source']}"
    else:
        source = f"lerobot:{r.name}/{ep}"
    table, frames, data_path = _episode_rows(r, ep, info, _features_of(mapping))
    n = table.num_rows
    where = f"{str(r)!r} episode {ep}"
    if n < 2:
        raise DemonstrationError(f"{where} has {n} frame(s); a demonstration needs 2")
    times = frames.astype(np.float64) / float(info["fps"])

    def select(cols: Columns, what: str) -> FloatArray:
        return _select(table, info, cols, f"{where} {what}", data_path)

    arms: dict[str, ArmRecording] = {}
    for arm in ARMS:
        am = mapping.arms[arm]
        if mapping.pose_from == "fk":
            assert am.joints is not None
            pos, quat = _fk(arm, select(am.joints, f"{arm}.joints"))
        else:
            assert am.pose is not None
            pose = select(am.pose, f"{arm}.pose")
            pos = pose[:, :3]
            quat = pose[:, [4, 5, 6, 3]] if mapping.quaternion == "wxyz" else pose[:, 3:]
        assert am.gripper is not None
        grip = mapping.gripper_scale * select(am.gripper, f"{arm}.gripper")[:, 0]
        grip = grip + mapping.gripper_offset
        cmd = grip.copy()
        if am.gripper_command is not None:
            cmd = mapping.gripper_scale * select(am.gripper_command,
                                                 f"{arm}.gripper_command")[:, 0]
            cmd = cmd + mapping.gripper_offset
        if mapping.activation_rule == "moving":
            speed = np.linalg.norm(np.gradient(pos, times, axis=0), axis=1)
            act = speed > mapping.moving_speed
        else:
            assert am.activation is not None
            act = select(am.activation, f"{arm}.activation")[:, 0] > 0.5
        arms[arm] = ArmRecording(pos, _unit_quaternions(quat, where, arm), grip, cmd, act)
    if mapping.action_point is not None:
        ap = select(mapping.action_point, "action_point")
        ap_p = ap[:, :3]
        ap_q = ap[:, [4, 5, 6, 3]] if mapping.quaternion == "wxyz" else ap[:, 3:]
        ap_q = _unit_quaternions(ap_q, where, "action point")
    else:
        assert mapping.action_point_pose is not None
        ap_p = np.asarray(mapping.action_point_pose[:3])
        ap_q = np.asarray(mapping.action_point_pose[3:])
        ap_q = ap_q / np.linalg.norm(ap_q)
    joint_names: tuple[str, ...] = ()
    joints = None
    if all(mapping.arms[a].joints is not None for a in ARMS):
        blocks = []
        for arm in ARMS:
            cols = mapping.arms[arm].joints
            assert cols is not None
            blocks.append(select(cols, f"{arm}.joints"))
        joints = np.hstack(blocks)
        joint_names = tuple(f"{a}_{j}" for a in ARMS for j in JOINT_SUFFIXES)
    return Demonstration(
        times=times, arms=arms, action_point_positions=ap_p, action_point_quaternions=ap_q,
        tool=mapping.tool, tool_arm=mapping.tool_arm, source=source,
        joint_names=joint_names, joint_positions=joints, metadata=dict(mapping.metadata),
    )


def _fk(arm: str, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Grip-site poses of the simulated Baxter's ``arm`` at joint angles ``q`` (N, 7)."""
    from tooluse.sim import ik

    solver = ik.shared_solver(arm)
    pos = np.empty((len(q), 3))
    quat = np.empty((len(q), 4))
    for k, row in enumerate(q):
        pose = solver.fk(row)
        pos[k], quat[k] = pose.position, pose.quaternion
    return pos, quat


def dataset_summary(root: str | os.PathLike[str]) -> dict[str, Any]:
    """fps, episode count, frames and feature names of a LeRobot v3 dataset (checked as
    :func:`dataset_info` checks it)."""
    info = dataset_info(root)
    return {"fps": info["fps"], "episodes": info["total_episodes"],
            "frames": info.get("total_frames"), "features": sorted(info["features"])}


__all__ = [
    "CODEBASE_VERSION",
    "TASKS",
    "VIDEO_KEY",
    "ArmMapping",
    "Columns",
    "DatasetMapping",
    "EpisodeData",
    "dataset_info",
    "dataset_summary",
    "episode_from_demonstration",
    "episode_from_run",
    "export_dataset",
    "features",
    "find_sources",
    "read_episode",
    "task_string",
    "write_dataset",
]
