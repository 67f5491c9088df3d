"""Bag import hardening (issue 11): the cuff buttons are debounced, the arguments of
read_bag and TopicMap are validated, messages stay one line, export sizes are bounded."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from bagfactory import PRESSES, write_synthetic_bag

from tooluse.cli import main
from tooluse.errors import BagError, SegmentationError, ToolUseError, ValidationError
from tooluse.io.export import MAX_EXPORT_RATE, export_demonstration, export_plan
from tooluse.io.rosbag import (
    DEFAULT_MIN_PRESS,
    TopicMap,
    _debounced_press_edges,
    read_bag,
)
from tooluse.model import ToolUseModel
from tooluse.model.checks import check_tool_use
from tooluse.segment import SegmentOptions, segment
from tooluse.synthetic import synthetic_demo

BLIP = ("left", 2.013, 0.03)  # a worn left cuff button chatters once: 30 ms 0/1/0
READ = {"tool": "glue-pen", "tool_arm": "right", "marker_id": 7}


@pytest.fixture(scope="module")
def blip_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("blip") / "blip.bag"
    write_synthetic_bag(path, "ros1", blips=(BLIP,))
    return path


@pytest.fixture(scope="module")
def clean_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("clean") / "clean.bag"
    write_synthetic_bag(path, "ros1")
    return path


def test_a_blip_is_not_a_press(blip_bag: Path, clean_bag: Path) -> None:
    demo = read_bag(blip_bag, **READ)
    clean = read_bag(clean_bag, **READ)
    for arm in ("left", "right"):
        np.testing.assert_array_equal(demo.arms[arm].activation, clean.arms[arm].activation)
    blips = demo.metadata["ignored_button_blips"]
    assert len(blips) == 1
    assert blips[0]["topic"] == "/robot/digital_io/left_lower_button/state"
    assert blips[0]["kind"] == "press"
    assert blips[0]["t"] == pytest.approx(BLIP[1], abs=1e-6)
    assert blips[0]["duration"] == pytest.approx(BLIP[2], abs=1e-6)
    assert demo.metadata["min_press"] == DEFAULT_MIN_PRESS
    assert clean.metadata["ignored_button_blips"] == []
    assert ToolUseModel.learn(demo).to_dict()["segments"] == \
        ToolUseModel.learn(clean).to_dict()["segments"]


def test_without_the_debounce_the_blip_spoils_the_recording(blip_bag: Path) -> None:
    """The issue's reproducer: the blip toggles the left arm on until its next press."""
    demo = read_bag(blip_bag, **READ, min_press=0.0)
    t = demo.times
    assert demo.arms["left"].activation[(t > 2.1) & (t < 3.5)].all()
    with pytest.raises(SegmentationError, match="both arms are active"):
        ToolUseModel.learn(demo)
    split = ToolUseModel.learn(demo, segmentation=segment(demo, SegmentOptions(overlap="split")))
    kinds = {i.kind for i in check_tool_use(split, demo)}
    assert "no-press" in kinds


def test_a_bounce_inside_a_press_does_not_end_it() -> None:
    ms = 1_000_000
    #            press ...     bounce    ... released
    t = np.array([0, 100, 180, 182, 260, 300]) * ms
    p = np.array([0, 1, 0, 1, 1, 0], dtype=bool)
    edges, blips = _debounced_press_edges(t, p, 0.05, None, "b")
    assert edges.tolist() == [100 * ms]
    assert [(b.kind, b.t_ns) for b in blips] == [("release", 180 * ms)]
    assert _debounced_press_edges(t, p, 0.0)[0].tolist() == [100 * ms, 182 * ms]


def test_the_last_press_counts_to_the_end_of_the_recording() -> None:
    t = np.array([0, 10, 20]) * 1_000_000
    p = np.array([0, 0, 1], dtype=bool)
    assert _debounced_press_edges(t, p, 0.05, 200_000_000)[0].tolist() == [20_000_000]
    assert _debounced_press_edges(t, p, 0.05, 30_000_000)[0].tolist() == []


@pytest.mark.parametrize("value", [-0.01, float("nan"), "0.05", True, 1e9])
def test_min_press_is_validated(clean_bag: Path, value: object) -> None:
    with pytest.raises(ValidationError, match="min_press"):
        read_bag(clean_bag, **READ, min_press=value)  # type: ignore[arg-type]


def test_import_lists_the_ignored_blips(
    blip_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "d.parquet"
    main_args = ["import", str(blip_bag), "-o", str(out), "--tool", "glue-pen", "--tool-arm",
                 "right", "--marker-id", "7", "--no-progress"]
    with pytest.raises(SystemExit) as exc:
        main(main_args)
    assert exc.value.code in (0, None)
    printed = capsys.readouterr().out
    assert "ignored 1 cuff-button blip" in printed and "2.013 s" in printed
    assert "left_lower_button" in printed
    with pytest.raises(SystemExit) as exc:
        main([*main_args, "--min-press", "0"])
    assert exc.value.code in (0, None)
    assert "cuff-button blip" not in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["learn", str(out), "-o", str(tmp_path / "m.json")])
    assert exc.value.code == 2
    assert "both arms are active" in capsys.readouterr().err


def test_learn_warns_and_strict_refuses(
    blip_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    demo = tmp_path / "d.parquet"
    read_bag(blip_bag, **READ, min_press=0.0).to_parquet(demo)
    model = tmp_path / "m.json"
    with pytest.raises(SystemExit) as exc:
        main(["learn", str(demo), "-o", str(model), "--overlap", "split"])
    assert exc.value.code in (0, None)
    assert "warning: the button arm (left) has no press cycle" in capsys.readouterr().out
    assert model.exists()
    model.unlink()
    with pytest.raises(SystemExit) as exc:
        main(["learn", str(demo), "-o", str(model), "--overlap", "split", "--strict"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "does not look like a tool use" in err
    assert len(err.strip().splitlines()) == 1 and not model.exists()


def test_exported_presses_survive_the_debounce(tmp_path: Path) -> None:
    d = synthetic_demo("tacker").demo
    back = read_bag(export_demonstration(d, tmp_path / "rec.bag"), tool="tacker",
                    tool_arm="right")
    for arm in ("left", "right"):
        np.testing.assert_array_equal(back.arms[arm].activation, d.arms[arm].activation)
    assert back.metadata["ignored_button_blips"] == []


def test_cli_default_matches_the_library() -> None:
    import inspect

    from tooluse.cli.io import import_bag

    default = inspect.signature(import_bag).parameters["min_press"].default
    assert default == DEFAULT_MIN_PRESS


@pytest.mark.parametrize("topics", ["x", 5, ["/a"]])
def test_read_bag_topics_must_be_a_topic_map(clean_bag: Path, topics: object) -> None:
    with pytest.raises(ValidationError, match="topics must be a TopicMap"):
        read_bag(clean_bag, **READ, topics=topics)  # type: ignore[arg-type]


def test_read_bag_accepts_a_dict_of_topics(clean_bag: Path) -> None:
    demo = read_bag(clean_bag, **READ, topics={"markers": "/ar_pose_marker"})
    assert demo.n_samples > 0


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"tool": 3}, "tool"), ({"tool_arm": ["right"]}, "tool_arm"),
        ({"marker_id": "7"}, "marker_id"), ({"marker_id": -1}, "marker_id"),
        ({"time_source": 1}, "time_source"), ({"action_point": (0.7, 0, 0)}, "action_point"),
        ({"progress": "yes"}, "progress"),
    ],
)
def test_read_bag_arguments_are_validated(clean_bag: Path, kwargs: dict, needle: str) -> None:
    with pytest.raises(ValidationError, match=needle):
        read_bag(clean_bag, **{**READ, **kwargs})


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"activation_buttons": 5}, "activation_buttons"),
        ({"activation_buttons": {"left": 5}}, "activation_buttons"),
        ({"activation_buttons": {"left": ["/a", 3]}}, "activation_buttons"),
        ({"activation_buttons": "/robot/{side}/button"}, "{side}"),
        ({"endpoint_state": "/robot/limb/{side}/endpoint_state"}, "{side}"),
        ({"gripper_state": "/robot/{arm}/{0}"}, "topic template"),
        ({"markers": 7}, "markers"),
        ({"base_frame": ""}, "base_frame"),
        ({"joint_states": "/js/{arm"}, "joint_states"),
    ],
)
def test_topic_map_is_validated(kwargs: dict, needle: str) -> None:
    with pytest.raises(ValidationError, match=needle.replace("{", r"\{").replace("}", r"\}")):
        TopicMap(**kwargs)


def test_topic_map_file_errors_are_validation_errors(tmp_path: Path) -> None:
    f = tmp_path / "map.json"
    f.write_text("[" * 100_000)
    with pytest.raises(ValidationError, match="not valid"):
        TopicMap.from_file(f)
    f.write_text('{"endpoint_state": "/x/{side}"}')
    with pytest.raises(ValidationError, match="side"):
        TopicMap.from_file(f)
    f.write_text("[1, 2]")
    with pytest.raises(ValidationError, match="one table"):
        TopicMap.from_file(f)


def test_a_yaml_error_in_metadata_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                              ) -> None:
    bag = tmp_path / "ros2bag"
    write_synthetic_bag(bag, "sqlite3")
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text() + "\n  broken: [unclosed\n    - : :\n")
    with pytest.raises(BagError) as exc:
        read_bag(bag, **READ)
    assert "\n" not in str(exc.value) and str(bag) in str(exc.value)
    with pytest.raises(SystemExit) as sys_exit:
        main(["import", str(bag), "-o", str(tmp_path / "d.parquet"), "--tool", "glue-pen",
              "--tool-arm", "right", "--no-progress"])
    err = capsys.readouterr().err
    assert sys_exit.value.code == 2 and len(err.strip().splitlines()) == 1, err


@pytest.fixture(scope="module")
def plan_and_file(tmp_path_factory: pytest.TempPathFactory) -> tuple[object, Path]:
    d = synthetic_demo("drill").demo
    plan = ToolUseModel.learn(d).plan(d.action_point(), dt=0.05)
    path = tmp_path_factory.mktemp("exp") / "plan.parquet"
    plan.to_parquet(path)
    return plan, path


@pytest.mark.parametrize("rate", [1e9, MAX_EXPORT_RATE * 1.01, float("inf"), 0.0, -5.0, "10"])
def test_export_rate_is_bounded_before_allocating(
    plan_and_file: tuple[object, Path], tmp_path: Path, rate: object
) -> None:
    plan, _ = plan_and_file
    with pytest.raises(ValidationError, match="rate"):
        export_plan(plan, tmp_path / "p.bag", poses_only=True, rate=rate)  # type: ignore[arg-type]
    assert not (tmp_path / "p.bag").exists()


def test_export_rate_on_the_cli_is_exit_2(
    plan_and_file: tuple[object, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, path = plan_and_file
    with pytest.raises(SystemExit) as exc:
        main(["export", str(path), "-o", str(tmp_path / "p.bag"), "--poses-only", "--rate",
              "1e9", "--no-progress"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "rate" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("kwargs", [{"start_time": 1e300}, {"start_time": -1.0},
                                    {"gripper_id": -3}, {"storage": "zip", "ros2": True}])
def test_export_arguments_are_validated(
    plan_and_file: tuple[object, Path], tmp_path: Path, kwargs: dict
) -> None:
    plan, _ = plan_and_file
    with pytest.raises(ValidationError):
        export_plan(plan, tmp_path / "p.bag", poses_only=True, **kwargs)  # type: ignore[arg-type]


def test_a_ros2_export_never_replaces_a_folder_that_is_not_a_bag(
    plan_and_file: tuple[object, Path], tmp_path: Path
) -> None:
    plan, _ = plan_and_file
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "thesis.tex").write_text("precious")
    with pytest.raises(ToolUseError, match="not a ROS 2 bag"):
        export_plan(plan, folder, ros2=True, poses_only=True)  # type: ignore[arg-type]
    assert (folder / "thesis.tex").read_text() == "precious"
    bag = export_plan(plan, tmp_path / "b", ros2=True, poses_only=True)  # type: ignore[arg-type]
    again = export_plan(plan, bag, ros2=True, poses_only=True)  # type: ignore[arg-type]
    assert (again / "metadata.yaml").is_file()


def test_press_times_of_the_factory_are_unchanged(clean_bag: Path) -> None:
    """The factory's presses (0.1 s) are far above the debounce: all of them count."""
    demo = read_bag(clean_bag, **READ)
    t = demo.times
    on = demo.arms["right"].activation
    start, stop = PRESSES["right"]
    assert on[(t > start + 0.05) & (t < stop - 0.05)].all() and not on[t > stop + 0.05].any()
