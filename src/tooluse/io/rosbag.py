"""Import real Baxter recordings (ROS 1 ``.bag``, ROS 2 sqlite3/mcap) as Demonstrations.

No ROS installation is needed: bags are read with ``rosbags`` and the Baxter message
types are registered from their definitions (:mod:`tooluse.io.baxter`). What is read:

- ``endpoint_state`` (``baxter_core_msgs/EndpointState``) -> end-effector poses; the tool
  arm's stamps are the time base of the demonstration;
- ``gripper_state`` (``EndEffectorState``, position 0 closed .. 100 open) -> gripper
  opening 0..1; ``gripper_command`` (``EndEffectorCommand``) -> commanded opening, else
  the measured one;
- ``activation_buttons`` (``DigitalIOState``) -> each press edge toggles the arm's
  activation S_i (the paper's recording procedure);
- ``markers`` (``ar_track_alvar_msgs/AlvarMarkers``) -> the action point, moved into the
  base frame by a static ``base_from_camera`` (``/tf_static`` or given);
- ``joint_states`` (``sensor_msgs/JointState``) when present.

Every other signal is aligned on the time base by zero-order hold (the last value at or
before each sample; samples before a signal's first message take its first value).
Message payloads of the high-rate types are decoded with numpy straight from the bytes
(their layout is fixed); the rest goes through rosbags' deserializers.
"""

from __future__ import annotations

import json
import math
import os
import struct
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from tooluse._paths import input_path
from tooluse._schema import ARMS, check_arm, check_tool
from tooluse._validate import as_float, seen
from tooluse.demo import ArmRecording, Demonstration
from tooluse.errors import BagError, DemonstrationError, ToolUseError, ValidationError
from tooluse.frames import Pose
from tooluse.io import baxter

TimeSource = Literal["header", "receive"]
ProgressCallback = Callable[[int, int], None]
_NS = 1_000_000_000
#: Debounce of the cuff buttons (s): a press shorter than this is not a press (a worn
#: button chatters for a few ms to ~30 ms; a deliberate press lasts 0.1 s or more).
DEFAULT_MIN_PRESS = 0.05
#: Largest accepted ``min_press`` (s).
MAX_MIN_PRESS = 5.0


def _default_buttons() -> dict[str, tuple[str, ...]]:
    return {arm: (f"/robot/digital_io/{arm}_lower_button/state",) for arm in ARMS}


@dataclass(frozen=True)
class TopicMap:
    """Where each signal is found in a bag; ``{arm}`` in a name stands for left/right.

    ``activation_buttons[arm]`` lists the DigitalIOState topics whose press edges toggle
    ``arm``'s activation (default: the arm's own cuff ``lower_button``). Load one from a
    JSON or TOML file with :meth:`from_file`; keys are the field names.
    """

    endpoint_state: str = "/robot/limb/{arm}/endpoint_state"
    gripper_state: str = "/robot/end_effector/{arm}_gripper/state"
    gripper_command: str = "/robot/end_effector/{arm}_gripper/command"
    activation_buttons: Mapping[str, tuple[str, ...]] = field(default_factory=_default_buttons)
    markers: str = "/ar_pose_marker"
    joint_states: str = "/robot/joint_states"
    tf_static: str = "/tf_static"
    base_frame: str = "base"

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "activation_buttons":
                continue
            value = getattr(self, f.name)
            if not isinstance(value, str) or not value.strip():
                raise ValidationError(
                    f"TopicMap.{f.name} must be a non-empty topic name (a string), got "
                    f"{seen(value)}"
                )
            if f.name != "base_frame":
                _template(f"TopicMap.{f.name}", value, "left")
        buttons = self.activation_buttons
        if isinstance(buttons, str) or (
            isinstance(buttons, Sequence) and not isinstance(buttons, Mapping)
        ):
            seq = _topic_list("TopicMap.activation_buttons", buttons)
            resolved = {arm: tuple(_template("TopicMap.activation_buttons", t, arm) for t in seq)
                        for arm in ARMS}
        elif isinstance(buttons, Mapping):
            unknown = sorted(seen(k) for k in buttons if k not in ARMS)
            if unknown:
                raise ValidationError(
                    f"TopicMap.activation_buttons has keys {unknown}; use the arm names "
                    f"{list(ARMS)}"
                )
            resolved = {}
            for arm in ARMS:
                name = f"TopicMap.activation_buttons[{arm!r}]"
                listed = _topic_list(name, buttons.get(arm, ()))
                resolved[arm] = tuple(_template(name, t, arm) for t in listed)
        else:
            raise ValidationError(
                "TopicMap.activation_buttons must be a topic, a list of topics, or a table "
                f"{{arm: topics}}, got {type(buttons).__name__} {seen(buttons)}"
            )
        for arm, topics in resolved.items():
            if not topics:
                raise ValidationError(
                    f"TopicMap.activation_buttons gives no button topic for the {arm} arm; "
                    "list at least one DigitalIOState topic per arm"
                )
        object.__setattr__(self, "activation_buttons", resolved)

    def topic(self, name: str, arm: str) -> str:
        """The topic of signal ``name`` (a field name) for ``arm``."""
        return _template(f"TopicMap.{name}", str(getattr(self, name)), check_arm("arm", arm))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        out["activation_buttons"] = {a: list(t) for a, t in self.activation_buttons.items()}
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "topic map") -> TopicMap:
        if not isinstance(data, Mapping):
            raise ValidationError(f"{source} must be a table/object, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(seen(k) for k in data if k not in known)
        if unknown:
            raise ValidationError(
                f"{source} has unknown keys {unknown}; the known keys are {sorted(known)}"
            )
        return cls(**dict(data))

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> TopicMap:
        """Read a topic map from a ``.json`` or ``.toml`` file (keys = field names)."""
        p = input_path(path, "topic map file")
        if not p.is_file():
            raise ValidationError(f"topic map file {str(p)!r} does not exist")
        try:
            text = p.read_text(encoding="utf-8")
            data = tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:  # JSON/TOML errors
            raise ValidationError(
                f"topic map file {str(p)!r} is not valid {p.suffix.lstrip('.') or 'JSON'}: "
                f"{_one_line(str(exc)) or type(exc).__name__}"
            ) from exc
        if not isinstance(data, dict):
            raise ValidationError(f"topic map file {str(p)!r} must hold one table/object")
        return cls.from_dict(data, source=repr(str(p)))


def _topic_list(name: str, value: object) -> tuple[str, ...]:
    listed = (value,) if isinstance(value, str) else value
    if not isinstance(listed, Sequence) or isinstance(listed, Mapping) or not all(
        isinstance(t, str) and t.strip() for t in listed
    ):
        raise ValidationError(
            f"{name} must be a topic name or a list of topic names (strings), got {seen(value)}"
        )
    return tuple(listed)


def _template(name: str, template: str, arm: str) -> str:
    """``template`` with ``{arm}`` replaced; any other ``{field}`` is a ValidationError."""
    try:
        return template.format(arm=arm)
    except (KeyError, IndexError, ValueError, AttributeError) as exc:
        raise ValidationError(
            f"{name} {template!r} is not a valid topic template ({type(exc).__name__}: "
            f"{exc}); only {{arm}} is replaced (by left/right): write other braces as "
            "{{ and }}"
        ) from exc


# ---------------------------------------------------------------------------- opening bags
@dataclass
class _Bag:
    path: Path
    ros_version: int
    kind: str  #: "ros1", "ros2-sqlite3" or "ros2-mcap"
    reader: Any

    @property
    def cdr(self) -> bool:
        return self.ros_version == 2


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _fail(path: Path, exc: BaseException) -> BagError:
    hint = (
        "it may be truncated or not a bag; for a ROS 1 bag cut short, try `rosbag reindex`"
        if path.suffix == ".bag" or path.is_file()
        else "it may be truncated, or its metadata.yaml does not match its storage files"
    )
    return BagError(
        f"bag {str(path)!r} cannot be read ({type(exc).__name__}: {_one_line(str(exc))}); {hint}"
    )


def _open_bag(path: str | os.PathLike[str]) -> _Bag:
    p = input_path(path, "bag")
    if not p.exists():
        raise BagError(f"bag {str(p)!r} does not exist; pass a .bag file or a ROS 2 bag folder")
    if p.is_file() and p.suffix in {".db3", ".mcap"} and (p.parent / "metadata.yaml").exists():
        p = p.parent
    try:
        if p.is_dir():
            from rosbags.rosbag2 import Reader as Reader2

            reader: Any = Reader2(p)
            reader.open()
            storage = "mcap" if any(p.glob("*.mcap")) else "sqlite3"
            kind = f"ros2-{storage}"
            return _Bag(p, 2, kind, reader)
        from rosbags.rosbag1 import Reader as Reader1

        reader = Reader1(p)
        reader.open()
        return _Bag(p, 1, "ros1", reader)
    except ToolUseError:
        raise
    except Exception as exc:
        raise _fail(p, exc) from exc


# ---------------------------------------------------------------------------- byte decoding
def _gather(raws: Sequence[bytes | memoryview]) -> tuple[NDArray[np.uint8], NDArray[np.int64],
                                                          NDArray[np.int64]]:
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
    buf = np.frombuffer(b"".join(raws), dtype=np.uint8)
    starts = np.cumsum(lengths) - lengths
    return buf, starts, lengths


def _take(buf: NDArray[np.uint8], offsets: NDArray[np.int64], width: int) -> NDArray[np.uint8]:
    """Bytes ``[offset, offset + width)`` of every message, as an (N, width) array."""
    if width == 0:
        return np.zeros((len(offsets), 0), dtype=np.uint8)
    return buf[offsets[:, None] + np.arange(width, dtype=np.int64)]


def _u32(buf: NDArray[np.uint8], offsets: NDArray[np.int64]) -> NDArray[np.int64]:
    return _take(buf, offsets, 4).view("<u4")[:, 0].astype(np.int64)


def _stamp(buf: NDArray[np.uint8], offsets: NDArray[np.int64], cdr: bool) -> NDArray[np.int64]:
    """Time stamps (ns) of a (sec, nsec) pair at ``offsets``: uint32 sec in ROS 1, int32 in 2."""
    pair = _take(buf, offsets, 8)
    sec = pair[:, :4].copy().view("<i4" if cdr else "<u4")[:, 0].astype(np.int64)
    nsec = pair[:, 4:].copy().view("<u4")[:, 0].astype(np.int64)
    return sec * _NS + nsec


def _check_cdr(topic: str, buf: NDArray[np.uint8], starts: NDArray[np.int64]) -> None:
    head = _take(buf, starts, 2)
    bad = ~((head[:, 0] == 0) & (head[:, 1] == 1))
    if np.any(bad):
        i = int(np.argmax(bad))
        raise BagError(
            f"message {i} on {topic} is not little-endian CDR (header bytes "
            f"{head[i].tolist()}); the bag is corrupt or was not written by ROS 2"
        )


def _corrupt(topic: str, index: int, got: int, want: int) -> BagError:
    return BagError(
        f"message {index} on {topic} has {got} bytes where its type needs {want}; the bag is "
        "corrupt, or the topic carries a different message definition"
    )


def _check_len(topic: str, lengths: NDArray[np.int64], want: NDArray[np.int64] | int,
               exact: bool = True) -> None:
    want_arr = np.broadcast_to(np.asarray(want, dtype=np.int64), lengths.shape)
    bad = lengths != want_arr if exact else lengths < want_arr
    if np.any(bad):
        i = int(np.argmax(bad))
        raise _corrupt(topic, i, int(lengths[i]), int(want_arr[i]))


def _decode_endpoint(topic: str, raws: Sequence[bytes], cdr: bool
                     ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """(stamps ns, (N, 7) pose x y z qx qy qz qw) of EndpointState messages."""
    buf, starts, lengths = _gather(raws)
    tail = 19 * 8  # pose (7) + twist (6) + wrench (6) float64
    _check_len(topic, lengths, 16 + (4 if cdr else 0), exact=False)
    flen = _u32(buf, starts + 12)
    if cdr:
        _check_cdr(topic, buf, starts)
        want = 4 + ((12 + flen + 7) // 8) * 8 + tail
    else:
        want = 16 + flen + tail
    _check_len(topic, lengths, want)
    stamps = _stamp(buf, starts + 4, cdr)
    values = _take(buf, starts + lengths - tail, 7 * 8).view("<f8")
    return stamps, values


def _decode_gripper(topic: str, raws: Sequence[bytes], cdr: bool
                    ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """(timestamp field ns, position 0..100) of EndEffectorState messages."""
    buf, starts, lengths = _gather(raws)
    if cdr:
        _check_len(topic, lengths, 60, exact=False)
        _check_cdr(topic, buf, starts)
        stamps, at = _stamp(buf, starts + 4, cdr), starts + 24
    else:
        _check_len(topic, lengths, 44, exact=False)
        stamps, at = _stamp(buf, starts, cdr), starts + 20
    position = _take(buf, at, 4).view("<f4")[:, 0].astype(np.float64)
    return stamps, position


def _decode_button(topic: str, raws: Sequence[bytes], cdr: bool) -> NDArray[np.bool_]:
    """Pressed (state != 0) of DigitalIOState messages."""
    buf, starts, lengths = _gather(raws)
    if cdr:
        _check_len(topic, lengths, 6, exact=False)
        _check_cdr(topic, buf, starts)
        return buf[starts + 4].view(np.int8) != 0
    _check_len(topic, lengths, 2)
    return buf[starts].view(np.int8) != 0


def _align(offset: int, size: int, cdr: bool) -> int:
    if not cdr:
        return offset
    return 4 + ((offset - 4 + size - 1) // size) * size


def _joint_layout(raw: bytes, cdr: bool) -> tuple[tuple[str, ...], int, int]:
    """Names, number of positions and byte offset of the position data of one JointState."""
    mv = memoryview(raw)

    def u32(at: int) -> int:
        return int.from_bytes(mv[at : at + 4], "little")

    o = 12
    o += 4 + u32(o)  # frame_id
    o = _align(o, 4, cdr)
    count = u32(o)
    o += 4
    names = []
    for _ in range(count):
        o = _align(o, 4, cdr)
        n = u32(o)
        text = bytes(mv[o + 4 : o + 4 + n])
        names.append(text.rstrip(b"\0").decode("utf-8"))
        o += 4 + n
    o = _align(o, 4, cdr)
    npos = u32(o)
    o += 4
    if npos:
        o = _align(o, 8, cdr)
    if o + 8 * npos > len(raw):
        raise ValueError("JointState shorter than its position array")
    return tuple(names), npos, o


def _decode_joints(topic: str, raws: Sequence[bytes], cdr: bool, ros_version: int
                   ) -> tuple[NDArray[np.int64], tuple[str, ...], NDArray[np.float64]]:
    """(header stamps ns, names, (N, J) positions) of JointState messages.

    Messages whose frame, names and sizes repeat the first one's bytes are decoded from
    the bytes; any other goes through rosbags and is matched by name.
    """
    buf, starts, lengths = _gather(raws)
    if cdr:
        _check_cdr(topic, buf, starts)
    try:
        names, npos, off = _joint_layout(bytes(raws[0]), cdr)
    except (ValueError, UnicodeDecodeError) as exc:
        raise BagError(f"the first message on {topic} is not a valid JointState ({exc})") from exc
    if npos != len(names):
        raise BagError(
            f"the first message on {topic} has {len(names)} names but {npos} positions; "
            "a JointState with positions for every joint is needed"
        )
    stamps = _stamp(buf, starts + 4, cdr)
    ok = lengths >= off + 8 * npos
    ref = np.frombuffer(bytes(raws[0])[12:off], dtype=np.uint8)
    if len(ref):
        prefix = _take(buf, starts[ok] + 12, len(ref))
        same = np.all(prefix == ref, axis=1)
        ok[np.flatnonzero(ok)[~same]] = False
    positions = np.empty((len(raws), npos), dtype=np.float64)
    if np.any(ok):
        positions[ok] = _take(buf, starts[ok] + off, 8 * npos).view("<f8")
    slow = np.flatnonzero(~ok)
    if len(slow):
        store = baxter.typestore(ros_version)
        decode = store.deserialize_cdr if cdr else store.deserialize_ros1
        index = {n: k for k, n in enumerate(names)}
        for i in slow.tolist():
            try:
                msg: Any = decode(raws[i], baxter.JointState)
            except Exception as exc:
                raise _fail_msg(topic, int(i), exc) from exc
            row = positions[i]
            row[:] = np.nan
            for n, q in zip(msg.name, msg.position, strict=False):
                if n in index:
                    row[index[n]] = q
            # joints absent from this message hold their last value
            if i > 0:
                miss = np.isnan(row)
                row[miss] = positions[i - 1][miss]
    return stamps, names, positions


_U32 = struct.Struct("<I")
_HEADER1 = struct.Struct("<IIII")  # ROS 1 Header: seq, sec, nsec, frame_id length
_HEADER2 = struct.Struct("<iII")  # CDR Header: sec, nanosec, frame_id length (with its NUL)
_ID_CONF = struct.Struct("<II")
_POSE = struct.Struct("<7d")


def _decode_alvar(raw: bytes | memoryview, cdr: bool
                  ) -> tuple[int, str, list[tuple[int, int, str, int, str, tuple[float, ...]]]]:
    """AlvarMarkers -> (stamp, frame, [(id, stamp, frame, pose stamp, pose frame, pose7)]).

    Little-endian ROS 1 or CDR; in CDR every field is aligned to its size, counted from
    the end of the 4-byte encapsulation header.
    """
    data = bytes(raw)
    size = len(data)

    def align(o: int, n: int) -> int:
        return 4 + ((o - 4 + n - 1) // n) * n if cdr else o

    def header(o: int) -> tuple[int, str, int]:
        o = align(o, 4)
        if cdr:
            sec, nsec, n = _HEADER2.unpack_from(data, o)
            o += 12
            end = o + n
            frame = data[o : end - 1]
        else:
            _, sec, nsec, n = _HEADER1.unpack_from(data, o)
            o += 16
            end = o + n
            frame = data[o:end]
        if end > size:
            raise ValueError("a frame_id runs past the end of the message")
        return sec * _NS + nsec, frame.decode("utf-8"), end

    stamp, frame, o = header(4 if cdr else 0)
    o = align(o, 4)
    (count,) = _U32.unpack_from(data, o)
    o += 4
    markers = []
    for _ in range(count):
        m_stamp, m_frame, o = header(o)
        o = align(o, 4)
        mid, _conf = _ID_CONF.unpack_from(data, o)
        p_stamp, p_frame, o = header(o + 8)
        o = align(o, 8)
        markers.append((mid, m_stamp, m_frame, p_stamp, p_frame, _POSE.unpack_from(data, o)))
        o += 56
    return stamp, frame, markers


def _fail_msg(topic: str, index: int, exc: BaseException) -> BagError:
    return BagError(
        f"message {index} on {topic} cannot be decoded ({type(exc).__name__}: "
        f"{_one_line(str(exc))}); the bag is corrupt or the topic carries a different "
        "message definition"
    )


# ---------------------------------------------------------------------------- alignment
def _hold(src_t: NDArray[np.int64], values: NDArray[Any], base_t: NDArray[np.int64]
          ) -> NDArray[Any]:
    """Zero-order hold: the last value at or before each base time (the first before it)."""
    order = np.argsort(src_t, kind="stable")
    st = src_t[order]
    idx = np.searchsorted(st, base_t, side="right") - 1
    return np.asarray(values)[order[np.clip(idx, 0, len(st) - 1)]]


def _toggles(press_times: Iterable[NDArray[np.int64]], base_t: NDArray[np.int64]
             ) -> NDArray[np.bool_]:
    edges = np.sort(np.concatenate([np.zeros(0, dtype=np.int64)]
                                   + [np.asarray(t, dtype=np.int64) for t in press_times]))
    count = np.searchsorted(edges, base_t, side="right")
    return (count % 2) == 1


@dataclass(frozen=True)
class ButtonBlip:
    """A change of a cuff button's state shorter than ``min_press``, ignored by the import."""

    topic: str
    kind: str  #: "press" (a press too short to count) or "release" (a bounce inside a press)
    t_ns: int  #: when it started (the button topic's clock)
    duration: float  #: s

    def to_dict(self, t0_ns: int) -> dict[str, Any]:
        return {"topic": self.topic, "kind": self.kind, "t": (self.t_ns - t0_ns) / _NS,
                "duration": self.duration}


def check_min_press(value: object) -> float:
    """The debounce time (s): a finite number in [0, :data:`MAX_MIN_PRESS`]."""
    return as_float("min_press", value, low=0.0, high=MAX_MIN_PRESS, unit="s",
                    fix="0 turns the debounce off")


def _press_edges(times: NDArray[np.int64], pressed: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Every press edge (no debounce)."""
    return _debounced_press_edges(times, pressed)[0]


def _debounced_press_edges(
    times: NDArray[np.int64], pressed: NDArray[np.bool_], min_press: float = 0.0,
    end_ns: int | None = None, topic: str = "",
) -> tuple[NDArray[np.int64], list[ButtonBlip]]:
    """Press times of a button, debounced: the button's state changes only when the new
    state holds for at least ``min_press`` s (until the next message of the other state,
    or ``end_ns`` for the last one; without ``end_ns`` the last state holds for good).
    Shorter runs are ignored and returned as blips: a short press is not a press, a short
    release inside a press does not end it."""
    order = np.argsort(times, kind="stable")
    t, p = times[order], np.asarray(pressed, dtype=bool)[order]
    if len(t) == 0:
        return np.zeros(0, dtype=np.int64), []
    change = np.flatnonzero(p[1:] != p[:-1]) + 1
    starts = np.concatenate([[0], change])
    run_t0 = t[starts]
    # the last state lasts to the end of the recording (``end_ns``), or for good
    last = math.inf if end_ns is None else max(int(t[-1]), int(end_ns))
    run_t1 = [*t[change].tolist(), last]
    min_ns = min_press * _NS
    state = False  # unpressed before the bag starts
    edges: list[int] = []
    blips: list[ButtonBlip] = []
    for s, t0, t1 in zip(p[starts].tolist(), run_t0.tolist(), run_t1, strict=True):
        if s == state:
            continue
        if t1 - t0 < min_ns:
            blips.append(ButtonBlip(topic, "press" if s else "release", int(t0),
                                    (t1 - t0) / _NS))
            continue
        state = s
        if s:
            edges.append(int(t0))
    return np.asarray(edges, dtype=np.int64), blips


# ---------------------------------------------------------------------------- transforms
def _tf_edges(msgs: Iterable[Any]) -> dict[tuple[str, str], Pose]:
    edges: dict[tuple[str, str], Pose] = {}
    for msg in msgs:
        for tr in msg.transforms:
            t, r = tr.transform.translation, tr.transform.rotation
            pose = Pose(np.array([t.x, t.y, t.z]), np.array([r.x, r.y, r.z, r.w]))
            edges[(tr.header.frame_id.lstrip("/"), tr.child_frame_id.lstrip("/"))] = pose
    return edges


def _chain(edges: Mapping[tuple[str, str], Pose], target: str, source: str) -> Pose | None:
    """``target_from_source`` through static transforms (parent_from_child edges), or None."""
    graph: dict[str, list[tuple[str, Pose]]] = {}
    for (parent, child), pose in edges.items():
        graph.setdefault(parent, []).append((child, pose))
        graph.setdefault(child, []).append((parent, pose.inverse()))
    seen = {target: Pose.identity()}
    todo = [target]
    while todo:
        frame = todo.pop()
        for nxt, frame_from_nxt in graph.get(frame, ()):
            if nxt not in seen:
                seen[nxt] = seen[frame] @ frame_from_nxt
                todo.append(nxt)
    return seen.get(source)


# ---------------------------------------------------------------------------- reading
@dataclass
class _Stream:
    topic: str
    msgtype: str
    optional: bool
    stamps: list[int] = field(default_factory=list)
    raws: list[bytes] = field(default_factory=list)


def _read_generic(reader: Any, sinks: Mapping[int, _Stream], total: int,
                  progress: ProgressCallback | None) -> None:
    """Messages of the sinks' connections through rosbags' reader, in time order."""
    for s in sinks.values():
        s.stamps.clear()
        s.raws.clear()
    done = 0
    for conn, ts, raw in reader.messages(connections=[c for c in reader.connections
                                                      if c.id in sinks]):
        s = sinks[conn.id]
        s.stamps.append(ts)
        s.raws.append(raw)
        done += 1
        if progress is not None and done % 8192 == 0:
            progress(done, total)
    if progress is not None:
        progress(done, total)


_MSGDATA_OP = b"\x04\x00\x00\x00op=\x02"


def _read_ros1_chunks(reader: Any, sinks: Mapping[int, _Stream], total: int,
                      progress: ProgressCallback | None) -> bool:
    """Fast path for ROS 1: decompress each chunk once, slice the messages by the index.

    Uses the index rosbags has read (``indexes``, ``chunks``). Returns False (nothing
    kept) when the bag's layout is not the plain one, so the caller reads it generically.
    Messages come in file order; every consumer sorts by time.
    """
    indexes = getattr(reader, "indexes", None)
    chunks = getattr(reader, "chunks", None)
    bio = getattr(reader, "bio", None)
    if indexes is None or chunks is None or bio is None:
        return False
    by_chunk: dict[int, list[tuple[int, int, int]]] = {}
    for cid in sinks:
        for entry in indexes.get(cid, ()):
            by_chunk.setdefault(entry.chunk_pos, []).append((entry.offset, entry.time, cid))
    unpack = _U32.unpack_from
    done = 0
    for pos in sorted(by_chunk):
        chunk = chunks[pos]
        bio.seek(chunk.datapos)
        packed = bio.read(chunk.datasize)
        if len(packed) != chunk.datasize:
            raise ValueError(f"chunk at byte {pos} is cut short")
        data = chunk.decompressor(packed)
        for off, t, cid in sorted(by_chunk[pos]):
            hlen = unpack(data, off)[0]
            if data.find(_MSGDATA_OP, off + 4, off + 4 + hlen) < 0:
                for s in sinks.values():
                    s.stamps.clear()
                    s.raws.clear()
                return False
            start = off + 8 + hlen
            end = start + unpack(data, off + 4 + hlen)[0]
            if end > len(data):
                raise ValueError(f"a message in the chunk at byte {pos} runs past its end")
            s = sinks[cid]
            s.stamps.append(t)
            s.raws.append(data[start:end])
        done += len(by_chunk[pos])
        if progress is not None:
            progress(done, total)
    if progress is not None:
        progress(done, total)
    return True


def _listing(bag: _Bag) -> str:
    pairs = sorted({(c.topic, c.msgtype) for c in bag.reader.connections})
    if not pairs:
        return "the bag has no topics"
    return "the bag has: " + ", ".join(f"{t} ({m})" for t, m in pairs)


def bag_topics(path: str | os.PathLike[str]) -> dict[str, tuple[str, int]]:
    """Topics of a bag: ``{topic: (message type, message count)}``."""
    bag = _open_bag(path)
    try:
        out: dict[str, tuple[str, int]] = {}
        for c in bag.reader.connections:
            typ, n = out.get(c.topic, (c.msgtype, 0))
            out[c.topic] = (typ, n + c.msgcount)
        return out
    finally:
        bag.reader.close()


def _drop_near_duplicates(
    stamps: NDArray[np.int64], index: NDArray[np.intp]
) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
    """Sorted unique stamps (ns) without the ones closer to the previous kept stamp than
    :data:`~tooluse._validate.MIN_SAMPLE_SPACING` of the median step: a burst of messages
    written together (receive times) is one sample, not a near-duplicate the DMP fit refuses."""
    if len(stamps) < 3:
        return stamps, index
    from tooluse._validate import MIN_SAMPLE_SPACING

    min_step = MIN_SAMPLE_SPACING * float(np.median(np.diff(stamps)))
    keep = np.ones(len(stamps), dtype=bool)
    last = stamps[0]
    for i in range(1, len(stamps)):
        if stamps[i] - last < min_step:
            keep[i] = False
        else:
            last = stamps[i]
    return stamps[keep], index[keep]


def read_bag(
    path: str | os.PathLike[str],
    *,
    tool: str,
    tool_arm: str,
    marker_id: int | None = None,
    topics: TopicMap | None = None,
    time_source: TimeSource = "header",
    base_from_camera: Pose | None = None,
    action_point: Pose | None = None,
    progress: ProgressCallback | None = None,
    min_press: float = DEFAULT_MIN_PRESS,
) -> Demonstration:
    """Read a Baxter recording (ROS 1 ``.bag`` or ROS 2 bag folder) into a Demonstration.

    Args:
        path: the bag (a ``.bag`` file, or a ROS 2 folder with ``metadata.yaml``).
        tool, tool_arm: what was demonstrated and which arm held the tool.
        marker_id: the AR marker on the action point; ``None`` takes the only one seen.
        topics: topic names (Baxter defaults).
        time_source: ``"header"`` (message stamps; messages without a header, and topics
            whose stamps are all zero, use the bag's receive time) or ``"receive"``.
        base_from_camera: static pose of the marker's frame in the base frame; by default
            looked up in ``/tf_static`` when the markers are not in the base frame.
        action_point: a fixed action point (base frame) instead of reading markers.
        progress: called as ``progress(done, total)`` messages while reading.
        min_press: debounce of the cuff buttons (s, default :data:`DEFAULT_MIN_PRESS`): a
            button state (pressed, or released inside a press) that lasts less than this is
            ignored; the ignored blips are listed in ``metadata["ignored_button_blips"]``
            (``topic``, ``kind``, ``t`` s from the start, ``duration`` s). 0 turns it off.

    Raises:
        BagError: missing topic (the message lists what the bag has), wrong message type,
            empty, truncated or corrupt bag, unknown marker id or camera frame.
    """
    if not isinstance(tool_arm, str):
        raise ValidationError(f"tool_arm must be one of {list(ARMS)}, got {seen(tool_arm)}")
    check_arm("tool_arm", tool_arm)
    check_tool("tool", tool)
    if not isinstance(time_source, str) or time_source not in ("header", "receive"):
        raise ValidationError(
            f"time_source must be 'header' or 'receive', got {seen(time_source)}"
        )
    if marker_id is not None and (
        isinstance(marker_id, bool) or not isinstance(marker_id, int | np.integer)
        or not 0 <= int(marker_id) < 2**32
    ):
        raise ValidationError(
            f"marker_id must be None or an integer >= 0, got {seen(marker_id)}"
        )
    for name, pose in (("base_from_camera", base_from_camera), ("action_point", action_point)):
        if pose is not None and not isinstance(pose, Pose):
            raise ValidationError(f"{name} must be a tooluse Pose or None, got {seen(pose)}")
    if progress is not None and not callable(progress):
        raise ValidationError(
            f"progress must be a callable(done, total) or None, got {seen(progress)}"
        )
    min_press = check_min_press(min_press)
    if topics is None:
        tm = TopicMap()
    elif isinstance(topics, TopicMap):
        tm = topics
    elif isinstance(topics, Mapping):
        tm = TopicMap.from_dict(topics, source="topics")
    else:
        raise ValidationError(
            f"topics must be a TopicMap (or a dict of its fields) or None, got "
            f"{type(topics).__name__} {seen(topics)}"
        )
    bag = _open_bag(path)
    try:
        return _read(bag, tm, tool, tool_arm, marker_id, time_source, base_from_camera,
                     action_point, progress, min_press)
    finally:
        bag.reader.close()


def _read(
    bag: _Bag,
    tm: TopicMap,
    tool: str,
    tool_arm: str,
    marker_id: int | None,
    time_source: TimeSource,
    base_from_camera: Pose | None,
    action_point: Pose | None,
    progress: ProgressCallback | None,
    min_press: float = DEFAULT_MIN_PRESS,
) -> Demonstration:
    streams: dict[str, _Stream] = {}

    def want(key: str, topic: str, msgtype: str, optional: bool = False) -> None:
        stream = _Stream(topic, msgtype, optional)
        for other in streams.values():  # one topic read for several signals: share its data
            if other.topic == topic:
                if other.msgtype != msgtype:
                    raise ValidationError(
                        f"topic {topic} is mapped to both {other.msgtype} and {msgtype}; "
                        "give each signal its own topic in the topic map"
                    )
                stream.stamps, stream.raws = other.stamps, other.raws
        streams[key] = stream

    for arm in ARMS:
        want(f"ep/{arm}", tm.topic("endpoint_state", arm), baxter.EndpointState)
        want(f"grip/{arm}", tm.topic("gripper_state", arm), baxter.EndEffectorState)
        want(f"cmd/{arm}", tm.topic("gripper_command", arm), baxter.EndEffectorCommand, True)
        for k, topic in enumerate(tm.activation_buttons[arm]):
            want(f"btn/{arm}/{k}", topic, baxter.DigitalIOState)
    if action_point is None:
        want("markers", tm.markers, baxter.AlvarMarkers)
    want("joints", tm.joint_states, baxter.JointState, True)
    want("tf", tm.tf_static, baxter.TFMessage, True)

    by_topic: dict[str, list[Any]] = {}
    for c in bag.reader.connections:
        by_topic.setdefault(c.topic, []).append(c)
    conn_key: dict[int, str] = {}
    missing = []
    for key, s in streams.items():
        conns = by_topic.get(s.topic, [])
        if not conns:
            if not s.optional:
                missing.append(f"{s.topic} ({s.msgtype})")
            continue
        for c in conns:
            if c.msgtype != s.msgtype:
                raise BagError(
                    f"topic {s.topic} in {str(bag.path)!r} carries {c.msgtype}, not "
                    f"{s.msgtype}; map the right topic with a topic map (--topic-map)"
                )
            if bag.ros_version == 1 and s.msgtype.startswith(("baxter_core_msgs", "ar_track")):
                want_md5 = baxter.md5sum(s.msgtype)
                if c.digest != want_md5:
                    raise BagError(
                        f"topic {s.topic} carries {s.msgtype} with MD5 {c.digest}, but the "
                        f"Baxter SDK's definition has MD5 {want_md5}; the bag was recorded "
                        "with another version of the message"
                    )
            conn_key.setdefault(c.id, key)
    if missing:
        raise BagError(
            f"bag {str(bag.path)!r} lacks the topic(s) {', '.join(missing)}; {_listing(bag)}. "
            "Map other names with --topic-map, or pass the action point if there are no markers"
        )

    conns = [c for c in bag.reader.connections if c.id in conn_key]
    total = int(sum(c.msgcount for c in conns))
    sinks = {c.id: streams[conn_key[c.id]] for c in conns}
    try:
        if bag.ros_version != 1 or not _read_ros1_chunks(bag.reader, sinks, total, progress):
            _read_generic(bag.reader, sinks, total, progress)
    except ToolUseError:
        raise
    except Exception as exc:
        raise _fail(bag.path, exc) from exc
    silent_buttons = sorted({s.topic for k, s in streams.items()
                             if k.startswith("btn/") and not s.raws})
    for key, s in streams.items():
        if not s.raws and not s.optional and not key.startswith("btn/"):
            raise BagError(
                f"topic {s.topic} in {str(bag.path)!r} has no messages; record the "
                "demonstration again, or map another topic with --topic-map"
            )

    cdr = bag.cdr
    fallback: list[str] = []
    metadata: dict[str, Any] = {}

    def times_of(s: _Stream, header: NDArray[np.int64] | None) -> NDArray[np.int64]:
        recv = np.asarray(s.stamps, dtype=np.int64)
        if time_source == "receive" or header is None:
            return recv
        if not np.any(header):
            fallback.append(s.topic)
            return recv
        return header

    # ---- time base: the tool arm's endpoint states
    poses: dict[str, tuple[NDArray[np.int64], NDArray[np.float64]]] = {}
    for arm in ARMS:
        s = streams[f"ep/{arm}"]
        stamps, values = _decode_endpoint(s.topic, s.raws, cdr)
        poses[arm] = (times_of(s, stamps), values)
    base_raw = poses[tool_arm][0]
    base_t, first = np.unique(base_raw, return_index=True)
    base_t, first = _drop_near_duplicates(base_t, first)
    dropped = len(base_raw) - len(base_t)
    if len(base_t) < 2:
        raise BagError(
            f"{streams[f'ep/{tool_arm}'].topic} has {len(base_t)} distinct time stamp(s); "
            "a demonstration needs at least 2 (are the header stamps all equal? try "
            "time_source='receive' / --time receive)"
        )

    arms: dict[str, ArmRecording] = {}
    blips: list[ButtonBlip] = []
    for arm in ARMS:
        t_arm, values = poses[arm]
        pose = values[first] if arm == tool_arm else _hold(t_arm, values, base_t)
        gs = streams[f"grip/{arm}"]
        g_stamps, g_pos = _decode_gripper(gs.topic, gs.raws, cdr)
        g_t = times_of(gs, g_stamps)
        gripper = _hold(g_t, g_pos, base_t) / 100.0
        command = _gripper_command(streams[f"cmd/{arm}"], bag.ros_version)
        if command is None:
            gripper_command = gripper.copy()
        else:
            c_t, c_v = command
            gripper_command = _hold(c_t, c_v, base_t)
            before = base_t < c_t.min()
            gripper_command[before] = gripper[before]
        presses = []
        for k in range(len(tm.activation_buttons[arm])):
            bs = streams[f"btn/{arm}/{k}"]
            if not bs.raws:
                continue  # a button that never published was never pressed
            pressed = _decode_button(bs.topic, bs.raws, cdr)
            edges, ignored = _debounced_press_edges(
                np.asarray(bs.stamps, dtype=np.int64), pressed, min_press, int(base_t[-1]),
                bs.topic)
            presses.append(edges)
            blips.extend(ignored)
        arms[arm] = ArmRecording(
            positions=pose[:, :3],
            quaternions=pose[:, 3:7],
            gripper=gripper,
            gripper_command=gripper_command,
            activation=_toggles(presses, base_t),
        )

    # ---- action point
    if action_point is not None:
        ap_p, ap_q = action_point.position, action_point.quaternion
        metadata["action_point_source"] = "given"
    else:
        tf_msgs = _deserialize_all(streams["tf"], bag.ros_version)
        ap_p, ap_q, info = _markers(streams["markers"], bag, marker_id, time_source, tm,
                                    base_from_camera, _tf_edges(tf_msgs), base_t)
        metadata.update(info)

    # ---- joints
    joint_names: tuple[str, ...] = ()
    joint_positions = None
    js = streams["joints"]
    if js.raws:
        j_stamps, joint_names, j_pos = _decode_joints(js.topic, js.raws, cdr, bag.ros_version)
        joint_positions = _hold(times_of(js, j_stamps), j_pos, base_t)

    metadata.update({
        "bag": str(bag.path),
        "bag_format": bag.kind,
        "time_source": time_source,
        "receive_time_topics": sorted(set(fallback)),
        "t0_ns": int(base_t[0]),
        "dropped_duplicate_stamps": int(dropped),
        "silent_button_topics": silent_buttons,
        "min_press": min_press,
        "ignored_button_blips": [b.to_dict(int(base_t[0]))
                                 for b in sorted(blips, key=lambda b: (b.t_ns, b.topic))],
        "topics": tm.to_dict(),
        "message_counts": {s.topic: len(s.raws) for s in streams.values() if s.raws},
    })
    try:
        return Demonstration(
            times=(base_t - base_t[0]).astype(np.float64) / _NS,
            arms=arms,
            action_point_positions=ap_p,
            action_point_quaternions=ap_q,
            tool=tool,
            tool_arm=tool_arm,
            source=f"rosbag:{bag.path.name}",
            joint_names=joint_names,
            joint_positions=joint_positions,
            metadata=metadata,
        )
    except DemonstrationError as exc:
        raise DemonstrationError(f"bag {str(bag.path)!r}: {exc}") from exc


def _deserialize_all(s: _Stream, ros_version: int) -> list[Any]:
    store = baxter.typestore(ros_version)
    decode = store.deserialize_cdr if ros_version == 2 else store.deserialize_ros1
    out = []
    for i, raw in enumerate(s.raws):
        try:
            out.append(decode(raw, s.msgtype))
        except Exception as exc:
            raise _fail_msg(s.topic, i, exc) from exc
    return out


def _gripper_command(s: _Stream, ros_version: int
                     ) -> tuple[NDArray[np.int64], NDArray[np.float64]] | None:
    """Commanded openings 0..1 from EndEffectorCommand: go {"position"}, grip, release."""
    times, values = [], []
    for t, msg in zip(s.stamps, _deserialize_all(s, ros_version), strict=True):
        cmd = msg.command
        if cmd == "grip":
            value = 0.0
        elif cmd == "release":
            value = 1.0
        elif cmd == "go":
            try:
                args = json.loads(msg.args) if msg.args else {}
                value = float(args["position"]) / 100.0
            except (ValueError, KeyError, TypeError):
                continue
        else:
            continue
        times.append(t)
        values.append(min(max(value, 0.0), 1.0))
    if not times:
        return None
    return np.asarray(times, dtype=np.int64), np.asarray(values, dtype=np.float64)


def _markers(
    s: _Stream,
    bag: _Bag,
    marker_id: int | None,
    time_source: TimeSource,
    tm: TopicMap,
    base_from_camera: Pose | None,
    tf_edges: Mapping[tuple[str, str], Pose],
    base_t: NDArray[np.int64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], dict[str, Any]]:
    seen: set[int] = set()
    times: list[int] = []
    rows: list[list[float]] = []
    frames: set[str] = set()
    msgs = []
    for i, raw in enumerate(s.raws):
        try:
            msgs.append(_decode_alvar(raw, bag.cdr))
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            raise _fail_msg(s.topic, i, exc) from exc
    if marker_id is None:
        ids = {m[0] for msg in msgs for m in msg[2]}
        if len(ids) != 1:
            raise BagError(
                f"{s.topic} shows marker ids {sorted(ids)}; pass the action point's marker "
                "with marker_id / --marker-id" if ids else
                f"{s.topic} has no marker detections; pass the action point instead"
            )
        marker_id = ids.pop()
    for recv, (msg_stamp, msg_frame, markers) in zip(s.stamps, msgs, strict=True):
        for mid, m_stamp, m_frame, p_stamp, p_frame, pose in markers:
            seen.add(mid)
            if mid != marker_id:
                continue
            t = recv
            if time_source == "header":
                t = m_stamp or p_stamp or msg_stamp or recv
            times.append(t)
            rows.append(list(pose))
            frames.add((p_frame or m_frame or msg_frame).lstrip("/"))
    if not rows:
        raise BagError(
            f"marker {marker_id} never appears on {s.topic} (ids seen: {sorted(seen)}); "
            "pass the id of the action point's marker with --marker-id"
        )
    if len(frames) > 1:
        raise BagError(
            f"marker {marker_id} on {s.topic} is reported in several frames {sorted(frames)}; "
            "record it in one frame"
        )
    frame = frames.pop() or tm.base_frame
    if frame == tm.base_frame:
        camera = Pose.identity()
        how = "base frame"
    elif base_from_camera is not None:
        camera = base_from_camera
        how = "given"
    else:
        found = _chain(tf_edges, tm.base_frame, frame)
        if found is None:
            raise BagError(
                f"marker {marker_id} is in frame {frame!r}, and {tm.tf_static} has no static "
                f"transform chain from {tm.base_frame!r} to it; pass base_from_camera "
                "(--camera-pose x,y,z,qx,qy,qz,qw)"
            )
        camera = found
        how = "tf_static"
    arr = np.asarray(rows, dtype=np.float64)
    norms = np.linalg.norm(arr[:, 3:], axis=1)
    good = np.isfinite(arr).all(axis=1) & (norms > 0.5)
    if not np.any(good):
        raise BagError(f"marker {marker_id} on {s.topic} has no valid pose")
    t_arr = np.asarray(times, dtype=np.int64)[good]
    arr = arr[good]
    arr[:, 3:] /= np.linalg.norm(arr[:, 3:], axis=1)[:, None]
    from tooluse.frames import compose

    if how == "base frame":
        pos, quat = arr[:, :3], arr[:, 3:]
    else:
        pos, quat = compose(camera.position.copy(), camera.quaternion.copy(), arr[:, :3],
                            arr[:, 3:].copy())
    held = _hold(t_arr, np.hstack([pos, quat]), base_t)
    info = {"marker_id": int(marker_id), "marker_frame": frame, "base_from_camera": how,
            "base_from_camera_pose": camera.to_dict()}
    return held[:, :3], held[:, 3:], info


def parse_pose(text: str) -> Pose:
    """Parse ``x,y,z,qx,qy,qz,qw`` (the CLI form of a pose; quaternion xyzw)."""
    parts = [p for p in text.replace(" ", "").split(",") if p]
    try:
        vals = [float(p) for p in parts]
    except ValueError as exc:
        raise ValidationError(f"pose {text!r} must be 7 numbers x,y,z,qx,qy,qz,qw") from exc
    if len(vals) != 7 or not all(math.isfinite(v) for v in vals):
        raise ValidationError(f"pose {text!r} must be 7 finite numbers x,y,z,qx,qy,qz,qw")
    return Pose(np.array(vals[:3]), np.array(vals[3:]))


__all__ = [
    "DEFAULT_MIN_PRESS",
    "MAX_MIN_PRESS",
    "ButtonBlip",
    "ProgressCallback",
    "TimeSource",
    "TopicMap",
    "bag_topics",
    "check_min_press",
    "parse_pose",
    "read_bag",
]
