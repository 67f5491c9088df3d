"""Import: synthetic Baxter bags (ROS 1, ROS 2 sqlite3 and mcap) read back exactly."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from bagfactory import (
    CAMERA_FRAME,
    COMMANDS,
    JOINTS,
    MARKER_ID,
    PRESSES,
    T0,
    Source,
    write_synthetic_bag,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tooluse.errors import BagError, DemonstrationError, ValidationError
from tooluse.frames import Pose
from tooluse.io import baxter
from tooluse.io.rosbag import TopicMap, _hold, _press_edges, _toggles, bag_topics, read_bag


def _read(path: Path, **kw: object) -> object:
    return read_bag(path, tool="glue-pen", tool_arm="right", marker_id=MARKER_ID, **kw)


def _expected_active(src: Source, arm: str, base_t: np.ndarray) -> np.ndarray:
    """Active between the first button sample at/after each press and the next press."""
    on_off = [src.button_t[np.searchsorted(src.button_t, T0 + round(p * 1e9))]
              for p in PRESSES[arm]]
    return (base_t >= on_off[0]) & (base_t < on_off[1])


def _same_rotation(q1: np.ndarray, q2: np.ndarray, tol: float = 1e-9) -> bool:
    ang = (Rotation.from_quat(q1.copy()).inv() * Rotation.from_quat(q2.copy())).magnitude()
    return bool(np.max(ang) < tol)


def test_reads_every_signal_exactly(synthetic_bag: tuple[Path, Source]) -> None:
    path, src = synthetic_bag
    demo = _read(path)
    base = src.right_t
    assert demo.n_samples == len(base)
    np.testing.assert_array_equal(demo.times, (base - base[0]) / 1e9)
    # tool arm: its own samples; other arm: last sample at or before (it lags by 3 ms)
    right = src.poses["right"]
    np.testing.assert_array_equal(demo.arms["right"].positions, right[:, :3])
    np.testing.assert_allclose(demo.arms["right"].quaternions, right[:, 3:], rtol=0, atol=1e-15)
    left_idx = np.maximum(np.arange(len(base)) - 1, 0)
    np.testing.assert_array_equal(demo.arms["left"].positions, src.poses["left"][left_idx, :3])
    # grippers at 50 Hz, 1 ms after every other base sample: held, 0..100 -> 0..1
    g_idx = np.clip(np.searchsorted(src.grip_t, base, side="right") - 1, 0, None)
    for arm in ("left", "right"):
        np.testing.assert_allclose(demo.arms[arm].gripper, src.grip[arm][g_idx] / 100,
                                   rtol=0, atol=1e-12)
        np.testing.assert_array_equal(demo.arms[arm].activation, _expected_active(src, arm, base))
    # commands: measured before the first command, then 0 from 6.0 s and 1 from 7.0 s
    cmd = demo.arms["left"].gripper_command
    t = demo.times
    (t_close, _), (t_open, _) = COMMANDS["left"]
    first = t < t_close
    np.testing.assert_array_equal(cmd[first], demo.arms["left"].gripper[first])
    assert np.all(cmd[(t >= t_close) & (t < t_open)] == 0.0)
    assert np.all(cmd[t >= t_open] == 1.0)
    np.testing.assert_array_equal(demo.arms["right"].gripper_command, demo.arms["right"].gripper)
    # joints: published 5 ms after each base sample -> the previous one is held
    assert demo.joint_names == JOINTS
    np.testing.assert_array_equal(demo.joint_positions, src.joints[left_idx])
    # the marker went through /tf_static: base -> head -> camera
    ap = src.action_point
    np.testing.assert_allclose(demo.action_point_positions, np.tile(ap.position, (len(base), 1)),
                               rtol=0, atol=1e-12)
    assert _same_rotation(demo.action_point_quaternions, np.tile(ap.quaternion, (len(base), 1)))
    assert demo.metadata["marker_frame"] == CAMERA_FRAME
    assert demo.metadata["base_from_camera"] == "tf_static"
    assert demo.source == f"rosbag:{path.name}"


def test_segments_as_generated(synthetic_bag: tuple[Path, Source]) -> None:
    segment = pytest.importorskip("tooluse.segment", reason="tooluse.segment not built yet")
    path, _ = synthetic_bag
    seg = segment.segment(_read(path))
    got = [(s.arm, s.label) for s in seg.segments]
    assert got == [("right", "mp0"), ("left", "mp1.before"), ("left", "mp1.during"),
                   ("left", "mp1.after")]
    during = seg.segments[2]
    # the left gripper is commanded closed at 6.0 s and open at 7.0 s
    assert during.t_start == pytest.approx(6.0, abs=0.011)
    assert during.t_end == pytest.approx(7.0, abs=0.011)
    assert during.gripper_command == 0.0


@pytest.mark.parametrize("compression", ["bz2", "lz4"])
def test_compressed_ros1_and_generic_reader_agree(tmp_path: Path, compression: str,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    plain, packed = tmp_path / "plain.bag", tmp_path / "packed.bag"
    write_synthetic_bag(plain, "ros1")
    write_synthetic_bag(packed, "ros1", compression=compression)
    fast = _read(plain)
    assert _same_demo(_read(packed), fast)
    from tooluse.io import rosbag as module

    monkeypatch.setattr(module, "_read_ros1_chunks", lambda *a: False)
    assert _same_demo(_read(plain), fast)  # rosbags' own message reader gives the same


def _same_demo(a: object, b: object) -> bool:
    ca, cb = a.to_columns(), b.to_columns()  # type: ignore[attr-defined]
    return ca.keys() == cb.keys() and all(np.array_equal(ca[k], cb[k]) for k in ca)


def test_joint_states_in_another_order(tmp_path: Path) -> None:
    path = tmp_path / "shuffled.bag"
    src = write_synthetic_bag(path, "ros1", shuffle_joint_names=True)
    demo = _read(path)
    idx = np.maximum(np.arange(len(src.right_t)) - 1, 0)
    assert demo.joint_names == JOINTS
    np.testing.assert_array_equal(demo.joint_positions, src.joints[idx])


def test_receive_time_and_zero_stamps(tmp_path: Path) -> None:
    path = tmp_path / "nostamps.bag"
    src = write_synthetic_bag(path, "ros1", stamps=False)
    demo = _read(path)  # all header stamps zero -> the bag's receive times are used
    np.testing.assert_array_equal(demo.times, (src.right_t - src.right_t[0]) / 1e9)
    assert "/robot/limb/right/endpoint_state" in demo.metadata["receive_time_topics"]
    by_receive = _read(path, time_source="receive")
    np.testing.assert_array_equal(by_receive.arms["left"].positions, demo.arms["left"].positions)


def test_camera_pose_given_instead_of_tf(tmp_path: Path) -> None:
    path = tmp_path / "notf.bag"
    src = write_synthetic_bag(path, "ros1", skip=("/tf_static",))
    with pytest.raises(BagError, match="camera-pose"):
        _read(path)
    from bagfactory import BASE_FROM_HEAD, HEAD_FROM_CAMERA

    demo = _read(path, base_from_camera=BASE_FROM_HEAD @ HEAD_FROM_CAMERA)
    np.testing.assert_allclose(demo.action_point().position, src.action_point.position,
                               atol=1e-12)
    fixed = Pose.from_xyz_rpy([0.7, 0.0, 0.1])
    demo = read_bag(path, tool="drill", tool_arm="right", action_point=fixed)
    np.testing.assert_array_equal(demo.action_point_positions[0], fixed.position)


def test_marker_choice(tmp_path: Path) -> None:
    path = tmp_path / "demo.bag"
    write_synthetic_bag(path, "ros1")
    with pytest.raises(BagError, match=r"marker ids \[3, 7\]"):
        read_bag(path, tool="glue-pen", tool_arm="right")
    with pytest.raises(BagError, match="marker 99 never appears"):
        read_bag(path, tool="glue-pen", tool_arm="right", marker_id=99)
    with pytest.raises(ValidationError, match="tool must be a tool name"):
        read_bag(path, tool="Hammer", tool_arm="right", marker_id=99)
    with pytest.raises(ValidationError, match="time_source"):
        read_bag(path, tool="glue-pen", tool_arm="right", marker_id=7,
                 time_source="wall")  # type: ignore[arg-type]
    other = read_bag(path, tool="glue-pen", tool_arm="right", marker_id=3)
    assert other.metadata["marker_id"] == 3


def test_missing_topic_lists_what_the_bag_has(tmp_path: Path, bag_kind: str) -> None:
    path = tmp_path / ("m.bag" if bag_kind == "ros1" else "m")
    write_synthetic_bag(path, bag_kind, skip=("/robot/limb/left/endpoint_state",))
    with pytest.raises(BagError) as info:
        _read(path)
    msg = str(info.value)
    assert "lacks the topic(s) /robot/limb/left/endpoint_state" in msg
    assert "/robot/limb/right/endpoint_state (baxter_core_msgs/msg/EndpointState)" in msg


def test_custom_topic_map_names_the_topics(tmp_path: Path) -> None:
    path = tmp_path / "demo.bag"
    write_synthetic_bag(path, "ros1")
    tm = TopicMap(endpoint_state="/my/{arm}/ee")
    with pytest.raises(BagError, match="/my/left/ee"):
        _read(path, topics=tm)
    tm = TopicMap(activation_buttons={"left": ("/robot/digital_io/left_lower_button/state",),
                                      "right": ["/robot/digital_io/left_lower_button/state"]})
    demo = _read(path, topics=tm)  # the left button now toggles both arms
    np.testing.assert_array_equal(demo.arms["right"].activation, demo.arms["left"].activation)


def test_topic_map_files(tmp_path: Path) -> None:
    j = tmp_path / "map.json"
    j.write_text(json.dumps({"markers": "/markers", "activation_buttons": [
        "/robot/digital_io/{arm}_upper_button/state"]}))
    tm = TopicMap.from_file(j)
    assert tm.markers == "/markers"
    assert tm.activation_buttons["right"] == ("/robot/digital_io/right_upper_button/state",)
    t = tmp_path / "map.toml"
    t.write_text('endpoint_state = "/x/{arm}"\n[activation_buttons]\nleft = ["/a"]\n'
                 'right = ["/b", "/c"]\n')
    tm = TopicMap.from_file(t)
    assert tm.topic("endpoint_state", "left") == "/x/left"
    assert tm.activation_buttons == {"left": ("/a",), "right": ("/b", "/c")}
    assert TopicMap.from_dict(tm.to_dict()) == tm
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"endpoint": "/x"}))
    with pytest.raises(ValidationError, match="unknown keys"):
        TopicMap.from_file(bad)
    bad.write_text("{not json")
    with pytest.raises(ValidationError, match="not valid"):
        TopicMap.from_file(bad)


def test_wrong_type(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Writer

    path = tmp_path / "wrong.bag"
    store = baxter.typestore(1)
    T = store.types
    msg = T["geometry_msgs/msg/PoseStamped"](
        header=T["std_msgs/msg/Header"](seq=0, stamp=T["builtin_interfaces/msg/Time"](1, 0),
                                        frame_id="base"),
        pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](0, 0, 0),
                                         orientation=T["geometry_msgs/msg/Quaternion"](0, 0, 0,
                                                                                       1)))
    with Writer(path) as w:
        c = w.add_connection("/robot/limb/left/endpoint_state", "geometry_msgs/msg/PoseStamped",
                             typestore=store)
        w.write(c, 1, store.serialize_ros1(msg, "geometry_msgs/msg/PoseStamped"))
    with pytest.raises(BagError, match="carries geometry_msgs/msg/PoseStamped, not "
                                       "baxter_core_msgs/msg/EndpointState"):
        _read(path)


def test_other_message_definition(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Writer

    path = tmp_path / "md5.bag"
    with Writer(path) as w:
        c = w.add_connection("/robot/limb/left/endpoint_state", baxter.EndpointState,
                             msgdef="float64 x\n", md5sum="0" * 32)
        w.write(c, 1, b"\0" * 8)
    with pytest.raises(BagError, match=r"MD5 0{32}"):
        _read(path)


def test_corrupt_message(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Writer

    path = tmp_path / "short.bag"
    good = tmp_path / "good.bag"
    write_synthetic_bag(good, "ros1")
    from rosbags.rosbag1 import Reader

    with Reader(good) as r, Writer(path) as w:
        conns = {}
        for conn, ts, raw in r.messages():
            if conn.topic not in conns:
                conns[conn.topic] = w.add_connection(conn.topic, conn.msgtype,
                                                     msgdef=conn.msgdef.data, md5sum=conn.digest)
            if conn.topic == "/robot/limb/right/endpoint_state" and ts > T0 + 10**9:
                raw = raw[:-8]
            w.write(conns[conn.topic], ts, raw)
    want = "message 101 on /robot/limb/right/endpoint_state has 164 bytes where its type needs 172"
    with pytest.raises(BagError, match=want):
        _read(path)


def test_truncated_and_empty(tmp_path: Path, bag_kind: str) -> None:
    path = tmp_path / ("t.bag" if bag_kind == "ros1" else "t")
    write_synthetic_bag(path, bag_kind)
    target = path if bag_kind == "ros1" else next(p for p in path.iterdir()
                                                   if p.suffix in {".db3", ".mcap"})
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match=r"cannot be read|corrupt"):
        _read(path)
    target.write_bytes(b"")
    with pytest.raises(BagError):
        _read(path)


def test_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="does not exist"):
        _read(tmp_path / "nope.bag")
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V1.2\nnonsense")
    with pytest.raises(BagError, match="cannot be read"):
        _read(junk)
    folder = tmp_path / "folder"
    folder.mkdir()
    with pytest.raises(BagError, match="cannot be read"):
        _read(folder)


def _copy_without(good: Path, path: Path, dropped: str) -> None:
    """Copy a ROS 1 bag, keeping the connection of ``dropped`` but none of its messages."""
    from rosbags.rosbag1 import Reader, Writer

    with Reader(good) as r, Writer(path) as w:
        conns = {c.topic: w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                           md5sum=c.digest) for c in r.connections}
        for conn, ts, raw in r.messages():
            if dropped not in conn.topic:
                w.write(conns[conn.topic], ts, raw)


def test_topic_without_messages(tmp_path: Path) -> None:
    good = tmp_path / "good.bag"
    write_synthetic_bag(good, "ros1")
    path = tmp_path / "silent.bag"
    _copy_without(good, path, "left_gripper/state")
    with pytest.raises(BagError, match=r"left_gripper/state .* has no messages"):
        _read(path)
    # a button that never published was never pressed: that arm stays inactive
    _copy_without(good, tmp_path / "nobutton.bag", "left_lower_button")
    demo = _read(tmp_path / "nobutton.bag")
    assert not demo.arms["left"].activation.any()
    assert demo.arms["right"].activation.any()
    assert demo.metadata["silent_button_topics"] == ["/robot/digital_io/left_lower_button/state"]


def test_never_activated_names_the_bag(tmp_path: Path) -> None:
    path = tmp_path / "idle.bag"
    write_synthetic_bag(path, "ros1")
    tm = TopicMap(activation_buttons=("/robot/digital_io/{arm}_lower_button/state",) * 2)
    with pytest.raises(DemonstrationError, match=r"idle\.bag.*no arm is ever activated"):
        _read(path, topics=tm)  # each press counted twice: toggles cancel


def test_bag_topics(tmp_path: Path) -> None:
    path = tmp_path / "sq"
    src = write_synthetic_bag(path, "sqlite3")
    topics = bag_topics(path)
    assert topics["/robot/joint_states"] == ("sensor_msgs/msg/JointState", len(src.joint_t))
    db = next(path.glob("*.db3"))
    assert read_bag(db, tool="glue-pen", tool_arm="right", marker_id=MARKER_ID).n_samples


def test_progress_reports_all_messages(tmp_path: Path) -> None:
    path = tmp_path / "demo.bag"
    src = write_synthetic_bag(path, "ros1")
    calls: list[tuple[int, int]] = []
    _read(path, progress=lambda d, t: calls.append((d, t)))
    assert calls[-1][0] == calls[-1][1] == src.messages


def test_export_demonstration_round_trip(tmp_path: Path, bag_kind: str) -> None:
    synthetic = pytest.importorskip("tooluse.synthetic", reason="tooluse.synthetic not built yet")
    from tooluse.io.export import export_demonstration

    demo = synthetic.synthetic_demo("tacker", tool_arm="left", jitter=0.2, seed=3).demo
    path = tmp_path / ("d.bag" if bag_kind == "ros1" else "d")
    export_demonstration(demo, path, ros2=bag_kind != "ros1",
                         storage="mcap" if bag_kind == "mcap" else "sqlite3")
    back = read_bag(path, tool="tacker", tool_arm="left")
    np.testing.assert_allclose(back.times, demo.times - demo.times[0], rtol=0, atol=1e-9)
    for arm in ("left", "right"):
        a, b = back.arms[arm], demo.arms[arm]
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.activation, b.activation)
        np.testing.assert_allclose(a.gripper, b.gripper, atol=1e-6)  # float32 on the wire
        np.testing.assert_allclose(a.gripper_command, b.gripper_command, atol=1e-6)
    np.testing.assert_array_equal(back.action_point_positions, demo.action_point_positions)
    shutil.rmtree(path, ignore_errors=True)


# ---------------------------------------------------------------- properties of the alignment
times_st = st.lists(st.integers(0, 10_000), min_size=1, max_size=40)


@settings(max_examples=60, deadline=None)
@given(src=times_st, base=times_st)
def test_hold_is_last_value_at_or_before(src: list[int], base: list[int]) -> None:
    s = np.array(src, dtype=np.int64)
    b = np.array(sorted(base), dtype=np.int64)
    values = np.arange(len(s), dtype=np.float64)
    got = _hold(s, values, b)
    for k, t in enumerate(b):
        before = [i for i in range(len(s)) if s[i] <= t]
        if before:
            latest = max(s[i] for i in before)
            # among equal stamps the later message wins
            want = max(i for i in before if s[i] == latest)
        else:
            earliest = min(s)
            want = min(i for i in range(len(s)) if s[i] == earliest)
        assert got[k] == values[want]


@settings(max_examples=60, deadline=None)
@given(states=st.lists(st.booleans(), min_size=1, max_size=50))
def test_each_press_toggles(states: list[bool]) -> None:
    t = np.arange(len(states), dtype=np.int64) * 10
    pressed = np.array(states)
    edges = _press_edges(t, pressed)
    active = _toggles([edges], t)
    count = 0
    prev = False
    for k, p in enumerate(states):
        if p and not prev:
            count += 1
        prev = p
        assert active[k] == (count % 2 == 1)


def test_parse_pose() -> None:
    from tooluse.io.rosbag import parse_pose

    pose = parse_pose("0.1, 0.2,0.3,0,0,0,1")
    np.testing.assert_array_equal(pose.position, [0.1, 0.2, 0.3])
    for bad in ("1,2,3", "a,b,c,d,e,f,g", "0,0,0,0,0,0,nan"):
        with pytest.raises(ValidationError, match="x,y,z,qx,qy,qz,qw"):
            parse_pose(bad)


def test_corrupt_marker_message(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Reader, Writer

    good, path = tmp_path / "good.bag", tmp_path / "bad_marker.bag"
    write_synthetic_bag(good, "ros1")
    with Reader(good) as r, Writer(path) as w:
        conns = {c.topic: w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                           md5sum=c.digest) for c in r.connections}
        markers = 0
        for conn, ts, raw in r.messages():
            if conn.topic == "/ar_pose_marker":
                markers += 1
                if markers == 3:
                    raw = raw[: len(raw) // 2]
            w.write(conns[conn.topic], ts, raw)
    with pytest.raises(BagError, match="message 2 on /ar_pose_marker cannot be decoded"):
        _read(path)


def test_a_burst_of_near_duplicate_stamps_is_one_sample() -> None:
    """Receive times written in a burst (5 us apart at 100 Hz) are one sample: the DMP fit
    refuses samples closer than MIN_SAMPLE_SPACING of the median step, the reader keeps the
    first of a burst instead of handing such a pair on."""
    import numpy as np

    from tooluse._validate import MIN_SAMPLE_SPACING
    from tooluse.io.rosbag import _drop_near_duplicates

    stamps = np.arange(0, 1_000_000_000, 10_000_000, dtype=np.int64)
    burst = np.sort(np.concatenate([stamps, stamps[[10, 40]] + 5_000]))
    index = np.arange(len(burst))
    kept, kept_index = _drop_near_duplicates(burst, index)
    assert np.array_equal(kept, stamps)
    assert np.all(np.diff(kept) >= MIN_SAMPLE_SPACING * np.median(np.diff(kept)))
    assert np.array_equal(burst[kept_index], kept)
    same, same_index = _drop_near_duplicates(stamps, np.arange(len(stamps)))
    assert np.array_equal(same, stamps) and np.array_equal(same_index, np.arange(len(stamps)))
