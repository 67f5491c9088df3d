"""Fuzz the ROS bag reader: bags cut short and bit-flipped (ROS 1, ROS 2 sqlite3 and mcap,
and their ``metadata.yaml``), and ``read_bag`` / ``TopicMap`` given junk arguments. A bag
either reads into a demonstration with no NaN, or the reader raises a ToolUseError with one
line."""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

import pytest
from fuzz_helpers import assert_finite, count, fuzz_settings, junk, library_call, mostly
from hypothesis import given
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
from bagfactory import MARKER_ID, write_synthetic_bag

KINDS = ("ros1", "sqlite3", "mcap")


@pytest.fixture(scope="session")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("fuzz-bags")
    out = {}
    for kind in KINDS:
        path = root / ("demo.bag" if kind == "ros1" else f"demo_{kind}")
        write_synthetic_bag(path, kind)
        out[kind] = path
    return out


def _check_demo(demo: Any) -> None:
    assert_finite("demo.times", demo.times)
    for arm in ("left", "right"):
        assert_finite(f"demo.{arm}", demo.arms[arm])


@st.composite
def damage(draw: Any) -> tuple[str, str, list[tuple[int, int]], float]:
    """(kind, which file: data or metadata.yaml, bit flips (fraction * 2**20, bit), cut)."""
    kind = draw(st.sampled_from(KINDS))
    target = "data" if kind == "ros1" else draw(st.sampled_from(["data", "data", "yaml"]))
    flips = draw(st.lists(st.tuples(st.integers(0, 2**20), st.integers(0, 7)), max_size=6))
    cut = draw(st.one_of(st.just(1.0), st.floats(0.0, 1.0)))
    return kind, target, flips, cut


@fuzz_settings(40)
@given(how=damage())
def test_damaged_bags(bags: dict[str, Path], how: tuple[str, str, list[tuple[int, int]],
                                                         float]) -> None:
    count("bag cut/bit-flipped")
    from tooluse.io.rosbag import read_bag

    kind, target, flips, cut = how
    with tempfile.TemporaryDirectory() as tmp:
        src = bags[kind]
        path = Path(tmp) / src.name
        if src.is_dir():
            shutil.copytree(src, path)
            victim = path / "metadata.yaml" if target == "yaml" else next(
                p for p in path.iterdir() if p.suffix in {".db3", ".mcap"})
        else:
            shutil.copyfile(src, path)
            victim = path
        data = bytearray(victim.read_bytes())
        for where, bit in flips:
            i = int(where / 2**20 * (len(data) - 1))
            data[i] ^= 1 << bit
        victim.write_bytes(bytes(data[: int(len(data) * cut)]))
        demo, err = library_call(lambda: read_bag(path, tool="glue-pen", tool_arm="right",
                                                  marker_id=MARKER_ID))
        if err is None:
            _check_demo(demo)


topic_names = mostly(st.sampled_from(["/robot/limb/{arm}/endpoint_state", "/x/{arm}", "/a"]),
                     st.sampled_from(["", " ", "{side}", "/x/{arm", "{0}", "{arm}{arm}", "{}",
                                      "/x/{arm.real}"]) | junk, 0.5)


@fuzz_settings(100)
@given(endpoint=topic_names, buttons=st.one_of(st.none(), junk, topic_names,
                                               st.dictionaries(st.sampled_from(["left", "right",
                                                                                "both"]),
                                                               st.lists(topic_names, max_size=2),
                                                               max_size=2)),
       base=mostly(st.just("base"), junk, 0.5))
def test_topic_maps(endpoint: Any, buttons: Any, base: Any) -> None:
    count("bag topic map")
    from tooluse.io.rosbag import TopicMap

    kwargs: dict[str, Any] = {"endpoint_state": endpoint, "base_frame": base}
    if buttons is not None:
        kwargs["activation_buttons"] = buttons
    library_call(lambda: TopicMap(**kwargs))
    library_call(lambda: TopicMap.from_dict(kwargs))


@fuzz_settings(40)
@given(kind=st.sampled_from(KINDS),
       tool=mostly(st.just("glue-pen"), junk),
       arm=mostly(st.just("right"), junk),
       marker=mostly(st.sampled_from([MARKER_ID, None, 3]), junk | st.integers(-5, 2**40)),
       topics=mostly(st.none(), junk),
       time_source=mostly(st.sampled_from(["header", "receive"]), junk),
       min_press=mostly(st.sampled_from([0.05, 0.0, 0.2]), junk),
       camera=mostly(st.none(), junk), action_point=mostly(st.none(), junk))
def test_read_bag_arguments(bags: dict[str, Path], kind: str, tool: Any, arm: Any, marker: Any,
                            topics: Any, time_source: Any, min_press: Any, camera: Any,
                            action_point: Any) -> None:
    count("bag read arguments")
    from tooluse.io.rosbag import read_bag

    demo, err = library_call(lambda: read_bag(
        bags[kind], tool=tool, tool_arm=arm, marker_id=marker, topics=topics,
        time_source=time_source, min_press=min_press, base_from_camera=camera,
        action_point=action_point))
    if err is None:
        _check_demo(demo)
