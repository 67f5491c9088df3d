"""LeRobot datasets: export of demonstrations and simulated runs, import, the round trip."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from tooluse.cli import app
from tooluse.demo import Demonstration
from tooluse.errors import FileFormatError, ValidationError
from tooluse.io.lerobot import (
    TASKS,
    VIDEO_KEY,
    DatasetMapping,
    export_dataset,
    read_episode,
)
from tooluse.model import learn
from tooluse.synthetic import synthetic_demo

runner = CliRunner()


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A simulated-teacher demonstration (with joints) and its executed run + plan."""
    from tooluse.sim.teacher import seen_action_point, teach_run

    root = tmp_path_factory.mktemp("sim")
    run = teach_run("glue-pen", seen_action_point("glue-pen"), seed=0)
    demo = root / "demo.parquet"
    run.demonstration.to_parquet(demo)
    runs = root / "runs"
    runs.mkdir()
    run.episode.to_parquet(runs / "teach.episode.parquet")
    run.script.plan.to_parquet(runs / "teach.plan.parquet")
    return {"demo": demo, "runs": runs, "episode": runs / "teach.episode.parquet",
            "plan": runs / "teach.plan.parquet"}


# ---------------------------------------------------------------------- the format
def check_lerobot_v3(root: Path) -> dict[str, Any]:
    """Check ``root`` against LeRobot's dataset format v3.0, as its reader uses it."""
    info = json.loads((root / "meta/info.json").read_text())
    for key in ("codebase_version", "robot_type", "total_episodes", "total_frames",
                "total_tasks", "chunks_size", "fps", "splits", "data_path", "video_path",
                "features"):
        assert key in info, key
    assert info["codebase_version"] == "v3.0"
    assert isinstance(info["fps"], int)
    feats = info["features"]
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert feats[key]["shape"] == [1]
    assert all("/" not in k for k in feats)
    # tasks: a pandas frame indexed by the task string, column task_index
    tasks = pq.read_table(root / "meta/tasks.parquet")
    pandas_meta = json.loads(tasks.schema.metadata[b"pandas"])
    assert pandas_meta["index_columns"] == ["task"]
    task_list = tasks["task"].to_pylist()
    assert tasks["task_index"].to_pylist() == list(range(len(task_list)))
    assert info["total_tasks"] == len(task_list)
    episodes = pq.read_table(sorted((root / "meta/episodes").glob("*/*.parquet"))[0])
    assert episodes.num_rows == info["total_episodes"]
    stats = json.loads((root / "meta/stats.json").read_text())
    total = 0
    video_keys = [k for k, f in feats.items() if f["dtype"] == "video"]
    for row in episodes.to_pylist():
        e = row["episode_index"]
        data = pq.read_table(root / info["data_path"].format(
            chunk_index=row["data/chunk_index"], file_index=row["data/file_index"]))
        assert set(data.column_names) == {k for k, f in feats.items() if f["dtype"] != "video"}
        mask = np.asarray(data["episode_index"].to_numpy()) == e
        n = int(mask.sum())
        assert n == row["length"]
        assert row["dataset_from_index"] == total and row["dataset_to_index"] == total + n
        idx = np.asarray(data["index"].to_numpy())[mask]
        np.testing.assert_array_equal(idx, np.arange(total, total + n))
        fi = np.asarray(data["frame_index"].to_numpy())[mask]
        np.testing.assert_array_equal(fi, np.arange(n))
        ts = np.asarray(data["timestamp"].to_numpy())[mask]
        assert data.schema.field("timestamp").type == "float"
        assert np.max(np.abs(ts - fi / info["fps"])) < 1e-4  # LeRobot's tolerance_s
        for k, f in feats.items():
            if f["dtype"] in ("video", "string") or f["shape"] == [1]:
                continue
            col = np.asarray(data[k].to_pylist())
            assert col.shape == (len(data), f["shape"][0]), k
            arrow_type = data.schema.field(k).type
            assert arrow_type.list_size == f["shape"][0], k
            assert str(arrow_type.value_type) == {"float32": "float", "float64": "double"}[
                f["dtype"]], k
            assert len(f["names"]) == f["shape"][0], k
            assert f"stats/{k}/mean" in row
        assert all(task_list[t] in row["tasks"]
                   for t in set(data["task_index"].to_pylist()))
        for vk in video_keys:
            import imageio.v2 as imageio

            path = root / info["video_path"].format(
                video_key=vk, chunk_index=row[f"videos/{vk}/chunk_index"],
                file_index=row[f"videos/{vk}/file_index"])
            reader = imageio.get_reader(path)
            try:
                frames = [f for f in reader]
                assert reader.get_meta_data()["fps"] == info["fps"]
            finally:
                reader.close()
            assert len(frames) == n
            assert frames[0].shape == tuple(feats[vk]["shape"])
            assert row[f"videos/{vk}/to_timestamp"] == pytest.approx(n / info["fps"])
        total += n
    assert total == info["total_frames"]
    for k, f in feats.items():
        if f["dtype"] != "string":
            assert {"min", "max", "mean", "std", "count"} <= set(stats[k]), k
            assert stats[k]["count"] == [total]
    return info


def _flat(x: Any, path: str = "") -> dict[str, Any]:
    if isinstance(x, dict):
        return {k2: v for k, val in x.items() for k2, v in _flat(val, f"{path}/{k}").items()}
    if isinstance(x, list):
        return {k2: v for i, val in enumerate(x) for k2, v in _flat(val, f"{path}[{i}]").items()}
    return {path: x}


def _model_diff(a: Demonstration, b: Demonstration) -> tuple[set[str], float]:
    """Keys that differ in kind and the largest numeric difference of two learned models."""
    fa = _flat(json.loads(learn(a).to_json()))
    fb = _flat(json.loads(learn(b).to_json()))
    keys = set(fa) ^ set(fb)
    worst = 0.0
    for k in set(fa) & set(fb):
        if k in ("/source",):
            continue
        if isinstance(fa[k], float) or isinstance(fb[k], float):
            worst = max(worst, abs(float(fa[k]) - float(fb[k])) / max(1.0, abs(float(fa[k]))))
        elif fa[k] != fb[k]:
            keys.add(k)
    return keys, worst


# ---------------------------------------------------------------------- acceptance
def test_sim_demonstration_round_trip_learns_the_same_model(
    sim: dict[str, Path], tmp_path: Path
) -> None:
    demo = Demonstration.from_parquet(sim["demo"])
    assert demo.joint_positions is not None
    out = export_dataset([sim["demo"]], tmp_path / "ds", dtype="float64")
    info = check_lerobot_v3(out)
    assert info["fps"] == 100 and info["total_frames"] == demo.n_samples
    assert info["features"]["observation.state"]["names"][:8] == [
        "left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2",
        "left_gripper"]
    back = read_episode(out, 0)
    assert back.tool == demo.tool and back.tool_arm == demo.tool_arm
    assert back.metadata == json.loads(json.dumps(demo.metadata))
    np.testing.assert_allclose(back.times, demo.times, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(back.joint_positions, demo.joint_positions)
    for arm in ("left", "right"):
        np.testing.assert_array_equal(back.arms[arm].positions, demo.arms[arm].positions)
        np.testing.assert_array_equal(back.arms[arm].activation, demo.arms[arm].activation)
        np.testing.assert_array_equal(back.arms[arm].gripper_command,
                                      demo.arms[arm].gripper_command)
    keys, worst = _model_diff(demo, back)
    assert not keys
    # the times come back within 1e-12 s, not bit for bit, and the DMP fit is ill-conditioned
    # (the float32 test below): weights agree to ~1e-9 relative, by the demonstration's
    # conditioning (1.1e-9 seen on one machine's teacher episode)
    assert worst < 1e-7


def test_float32_round_trip_learns_a_model_that_plans_the_same_within_float32(
    sim: dict[str, Path], tmp_path: Path
) -> None:
    """float32 (LeRobot's usual dtype) rounds the inputs to ~1e-7: the DMP weights fitted to
    a tremor-laden demonstration move (they are ill-conditioned), the plans they give do not."""
    demo = Demonstration.from_parquet(sim["demo"])
    out = export_dataset([sim["demo"]], tmp_path / "ds")
    assert check_lerobot_v3(out)["features"]["action"]["dtype"] == "float32"
    back = read_episode(out, 0)
    keys, _ = _model_diff(demo, back)
    assert not keys  # same segments and structure
    a, b = learn(demo), learn(back)
    assert [s.label for s in a.segments] == [s.label for s in b.segments]
    pa, pb = a.plan(demo.action_point()), b.plan(demo.action_point())
    np.testing.assert_allclose(pa.times, pb.times, atol=1e-9)
    for arm in ("left", "right"):
        np.testing.assert_allclose(pa.arms[arm].positions, pb.arms[arm].positions, atol=1e-5)
        np.testing.assert_allclose(pa.arms[arm].quaternions, pb.arms[arm].quaternions,
                                   atol=1e-5)


def test_segment_labels_and_tasks_per_frame(sim: dict[str, Path], tmp_path: Path) -> None:
    from tooluse.segment import segment

    demo = Demonstration.from_parquet(sim["demo"])
    out = export_dataset([sim["demo"]], tmp_path / "ds")
    data = pq.read_table(out / "data/chunk-000/file-000.parquet")
    labels = data["annotation.segment"].to_pylist()
    index = data["annotation.segment_index"].to_pylist()
    for s in segment(demo).segments:  # a boundary sample shared by two takes the later
        assert set(labels[s.start_index + 1:s.end_index]) == {s.label}
        assert set(index[s.start_index + 1:s.end_index]) == {s.index}
        assert labels[s.end_index] in (s.label, "") or index[s.end_index] == s.index + 1
    tasks = pq.read_table(out / "meta/tasks.parquet")["task"].to_pylist()
    assert tasks == [TASKS["glue-pen"]]
    # action = next frame's joints + commanded gripper
    state = np.asarray(data["observation.state"].to_pylist())
    action = np.asarray(data["action"].to_pylist())
    np.testing.assert_array_equal(action[:-1, :7], state[1:, :7])
    command = np.asarray(data["observation.gripper_command"].to_pylist())
    np.testing.assert_array_equal(action[:, [7, 15]], command)


def test_simulated_run_with_plan_labels_and_head_camera_video(
    sim: dict[str, Path], tmp_path: Path
) -> None:
    from tooluse.plan import Plan

    plan = Plan.from_parquet(sim["plan"])
    out = export_dataset([sim["runs"]], tmp_path / "ds", fps=5, video=True,
                         video_size=(64, 48))
    info = check_lerobot_v3(out)
    assert info["features"][VIDEO_KEY]["shape"] == [48, 64, 3]
    assert info["video_path"] is not None
    data = pq.read_table(out / "data/chunk-000/file-000.parquet")
    labels = set(data["annotation.segment"].to_pylist()) - {""}
    assert labels <= {s.label for s in plan.steps} and "mp1.during" in labels
    act = np.asarray(data["observation.activation"].to_pylist())
    assert act[:, 0].any() and act[:, 1].any()
    stats = json.loads((out / "meta/stats.json").read_text())
    assert np.asarray(stats[VIDEO_KEY]["mean"]).shape == (3, 1, 1)


def test_several_sources_make_several_episodes(sim: dict[str, Path], tmp_path: Path) -> None:
    synth = tmp_path / "synth.parquet"
    synthetic_demo("drill", rate=100.0).demo.to_parquet(synth)
    out = export_dataset([sim["demo"], synth, sim["episode"]], tmp_path / "ds", state="pose")
    info = check_lerobot_v3(out)
    assert info["total_episodes"] == 3 and info["total_tasks"] == 2
    assert info["features"]["observation.state"]["names"][:3] == ["left_x", "left_y", "left_z"]
    for k in range(3):
        d = read_episode(out, k)
        assert d.joint_positions is None
    assert read_episode(out, 1).tool == "drill"


# ---------------------------------------------------------------------- without joints
def test_demonstration_without_joints_writes_pose_state_and_round_trips(tmp_path: Path) -> None:
    demo = synthetic_demo("tacker", rate=50.0).demo
    src = tmp_path / "demo.parquet"
    demo.to_parquet(src)
    with pytest.raises(ValidationError, match="no joint states"):
        export_dataset([src], tmp_path / "bad", state="joints")
    out = export_dataset([src], tmp_path / "ds", dtype="float64")
    info = check_lerobot_v3(out)
    assert info["fps"] == 50
    assert info["features"]["observation.state"]["names"][7] == "left_gripper"
    back = read_episode(out, 0)
    keys, worst = _model_diff(demo, back)
    assert not keys and worst < 1e-9


def test_irregular_samples_are_resampled_onto_the_frame_grid(tmp_path: Path) -> None:
    demo = synthetic_demo("glue-pen", rate=100.0, jitter=0.5, seed=3).demo
    src = tmp_path / "demo.parquet"
    demo.to_parquet(src)
    out = export_dataset([src], tmp_path / "ds", fps=100)
    check_lerobot_v3(out)
    meta = json.loads((out / "meta/tooluse.json").read_text())
    assert meta["episodes"][0]["resampled"] is True
    back = read_episode(out, 0)
    np.testing.assert_allclose(np.diff(back.times), 0.01, atol=1e-12)
    k = len(back.times) // 2
    np.testing.assert_allclose(
        back.arms["right"].positions[k],
        [np.interp(back.times[k], demo.times - demo.times[0], demo.arms["right"].positions[:, j])
         for j in range(3)], atol=1e-6)


# ---------------------------------------------------------------------- foreign datasets
def _foreign(sim: dict[str, Path], tmp_path: Path) -> Path:
    out = export_dataset([sim["demo"]], tmp_path / "foreign", dtype="float64")
    (out / "meta/tooluse.json").unlink()
    return out


def test_foreign_dataset_needs_a_mapping(sim: dict[str, Path], tmp_path: Path) -> None:
    out = _foreign(sim, tmp_path)
    with pytest.raises(ValidationError, match="mapping"):
        read_episode(out, 0)


MAPPING = """
tool = "glue-pen"
tool_arm = "right"
[left]
pose = { feature = "observation.ee_pose", columns = [
    "left_x", "left_y", "left_z", "left_qx", "left_qy", "left_qz", "left_qw"] }
joints = { feature = "observation.state", columns = [0, 1, 2, 3, 4, 5, 6] }
gripper = { feature = "observation.state", columns = ["left_gripper"] }
gripper_command = { feature = "action", columns = ["left_gripper"] }
activation = { feature = "observation.activation", columns = ["left"] }
[right]
pose = { feature = "observation.ee_pose", columns = [7, 8, 9, 10, 11, 12, 13] }
joints = { feature = "observation.state", columns = [8, 9, 10, 11, 12, 13, 14] }
gripper = { feature = "observation.state", columns = [15] }
gripper_command = { feature = "action", columns = ["right_gripper"] }
activation = { feature = "observation.activation", columns = [1] }
[action_point]
feature = "observation.action_point"
"""


def test_foreign_dataset_through_a_mapping_file(sim: dict[str, Path], tmp_path: Path) -> None:
    demo = Demonstration.from_parquet(sim["demo"])
    out = _foreign(sim, tmp_path)
    mfile = tmp_path / "map.toml"
    mfile.write_text(MAPPING)
    back = read_episode(out, 0, DatasetMapping.from_file(mfile))
    np.testing.assert_array_equal(back.arms["right"].positions, demo.arms["right"].positions)
    np.testing.assert_array_equal(back.joint_positions, demo.joint_positions)
    np.testing.assert_array_equal(back.arms["left"].activation, demo.arms["left"].activation)
    # the CLI does the same
    res = runner.invoke(app, ["import-dataset", str(out), "--episode", "0", "--mapping",
                              str(mfile), "-o", str(tmp_path / "d.parquet")])
    assert res.exit_code == 0, res.output
    assert Demonstration.from_parquet(tmp_path / "d.parquet").n_samples == demo.n_samples


def test_mapping_poses_from_forward_kinematics_and_moving_activation(
    sim: dict[str, Path], tmp_path: Path
) -> None:
    import tomllib

    demo = Demonstration.from_parquet(sim["demo"])
    out = _foreign(sim, tmp_path)
    data = tomllib.loads(MAPPING)
    data["pose_from"] = "fk"
    data["activation"] = {"rule": "moving", "moving_speed": 0.02}
    for arm in ("left", "right"):
        del data[arm]["pose"], data[arm]["activation"]
    back = read_episode(out, 0, DatasetMapping.from_dict(data))
    for arm in ("left", "right"):
        err = np.linalg.norm(back.arms[arm].positions - demo.arms[arm].positions, axis=1)
        assert err.max() < 1e-3
    moving = back.arms[demo.tool_arm].activation
    assert moving.any() and not moving.all()
    # the hand moves (almost) only while the teacher has the arm activated
    assert np.mean(moving & ~demo.arms[demo.tool_arm].activation) < 0.02


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d.pop("tool"), "needs 'tool'"),
    (lambda d: d["left"].pop("pose"), "needs 'pose'"),
    (lambda d: d["left"].pop("activation"), "needs 'activation'"),
    (lambda d: d["right"].update(gripper={"feature": "observation.state",
                                          "columns": ["nope"]}), "no column named 'nope'"),
    (lambda d: d["right"].update(gripper={"feature": "observation.missing"}),
     "'observation.missing' is not in the dataset"),
    (lambda d: d.update(quaternion="wzyx"), "quaternion"),
    (lambda d: d.pop("action_point"), "action_point"),
])
def test_mapping_errors_name_the_fix(sim: dict[str, Path], tmp_path: Path, edit: Any,
                                     message: str) -> None:
    import tomllib

    out = _foreign(sim, tmp_path)
    data = tomllib.loads(MAPPING)
    edit(data)
    with pytest.raises(ValidationError, match=message):
        read_episode(out, 0, DatasetMapping.from_dict(data))


def test_reader_errors(sim: dict[str, Path], tmp_path: Path) -> None:
    out = export_dataset([sim["demo"]], tmp_path / "ds")
    with pytest.raises(ValidationError, match="out of range"):
        read_episode(out, 3)
    with pytest.raises(FileFormatError, match="not a LeRobot dataset"):
        read_episode(tmp_path, 0)
    info = json.loads((out / "meta/info.json").read_text())
    info["codebase_version"] = "v2.1"
    (out / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(FileFormatError, match=r"v2\.1"):
        read_episode(out, 0)


def test_export_errors(sim: dict[str, Path], tmp_path: Path) -> None:
    with pytest.raises(FileFormatError, match="plan"):
        export_dataset([sim["plan"]], tmp_path / "x")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileFormatError, match="no demonstration or episode"):
        export_dataset([empty], tmp_path / "x")
    with pytest.raises(ValidationError, match="no head-camera images"):
        export_dataset([sim["demo"]], tmp_path / "x", video=True)


def test_cli_export_dataset(sim: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "ds"
    res = runner.invoke(app, ["export-dataset", str(sim["demo"]), "-o", str(out),
                              "--dtype", "float64"])
    assert res.exit_code == 0, res.output
    assert "1 episode(s)" in res.output
    check_lerobot_v3(out)
    res = runner.invoke(app, ["import-dataset", str(out), "-o", str(tmp_path / "d.parquet")])
    assert res.exit_code == 0, res.output
    from tooluse.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["export-dataset", str(sim["demo"]), "-o", str(out), "--state", "bogus"])
    assert exc.value.code == 2


# ---------------------------------------------------------------------- LeRobot's reader
READER_PYTHON = "TOOLUSE_LEROBOT_PYTHON"
READER_SCRIPT = Path(__file__).with_name("lerobot_reader.py")


def _reader_python() -> str:
    python = os.environ.get(READER_PYTHON)
    if not python:
        pytest.skip(f"LeRobot's reader runs in its own venv: `make lerobot-venv`, then set "
                    f"{READER_PYTHON}=.venv-lerobot/bin/python (.ci/run does both)")
    assert Path(python).exists(), f"{READER_PYTHON}={python} does not exist"
    return python


def _lerobot_read(python: str, root: Path, frames: list[int], tmp_path: Path) -> dict[str, Any]:
    """What LeRobot's ``LeRobotDataset`` sees in ``root``, from the reader venv (JSON)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env.update(HF_HUB_OFFLINE="1", HF_DATASETS_OFFLINE="1", HF_HOME=str(tmp_path / "hf"))
    res = subprocess.run([python, str(READER_SCRIPT), str(root), "tooluse/test",
                          *map(str, frames)], capture_output=True, text=True, env=env,
                         timeout=600, check=False)
    assert res.returncode == 0, f"LeRobot's reader failed:\n{res.stderr[-4000:]}"
    out: dict[str, Any] = json.loads(res.stdout.strip().splitlines()[-1])
    return out


def _written(root: Path) -> tuple[dict[str, Any], dict[str, list[Any]]]:
    info = json.loads((root / "meta" / "info.json").read_text())
    rows = pa.concat_tables(
        [pq.read_table(f) for f in sorted((root / "data").rglob("*.parquet"))]
    ).sort_by("index").to_pydict()
    return info, rows


def _check_read(got: dict[str, Any], root: Path, frames: list[int]) -> None:
    """LeRobot's view of ``root`` equals the files: counts, fps, features, frame values."""
    info, written = _written(root)
    tasks = pq.read_table(root / "meta" / "tasks.parquet").to_pydict()
    assert got["len"] == got["num_frames"] == info["total_frames"] == len(written["index"])
    assert got["num_episodes"] == info["total_episodes"]
    assert got["fps"] == info["fps"]
    assert got["codebase_version"] == "v3.0"
    assert got["features"] == {k: {"dtype": f["dtype"], "shape": f["shape"],
                                   "names": f.get("names")}
                               for k, f in info["features"].items()}
    assert sorted(got["tasks"]) == sorted(tasks["task"])
    task_of = dict(zip(tasks["task_index"], tasks["task"], strict=True))
    for i in frames:
        item = got["frames"][str(i)]
        for k, f in info["features"].items():
            if f["dtype"] == "string":
                assert item[k] == written[k][i], (i, k)
                continue
            v = item[k]
            shape = [] if f["shape"] == [1] else f["shape"]
            # LeRobot hands float64 features out as float32 tensors too (docs/lerobot.md).
            dtype = "float32" if f["dtype"].startswith("float") else f["dtype"]
            assert v["torch_dtype"] == dtype and v["shape"] == shape, (i, k, v)
            np.testing.assert_array_equal(np.asarray(v["value"], dtype=dtype),
                                          np.asarray(written[k][i]).astype(dtype),
                                          err_msg=f"frame {i}, {k}")
        assert item["task"] == task_of[written["task_index"][i]]


def test_lerobots_own_reader_loads_the_dataset(sim: dict[str, Path], tmp_path: Path) -> None:
    """LeRobot's ``LeRobotDataset(repo_id, root=DIR)`` (lerobot-dataset, in the venv of
    constraints-lerobot.txt) reads back the frames, fps, features and values we wrote."""
    python = _reader_python()
    demo = Demonstration.from_parquet(sim["demo"])
    assert demo.joint_positions is not None
    out = export_dataset([sim["demo"], sim["episode"]], tmp_path / "ds")
    info, _ = _written(out)
    n = info["total_frames"]
    n0 = demo.n_samples
    assert info["total_episodes"] == 2 and n > n0
    frames = [0, 10, n0 - 1, n0, n - 1]
    got = _lerobot_read(python, out, frames, tmp_path)

    assert got["len"] == n and got["num_episodes"] == 2 and got["fps"] == 100
    assert got["features"]["observation.state"]["shape"] == [16]
    assert got["features"]["observation.state"]["names"][:7] == [
        "left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"]
    assert got["tasks"] == [TASKS["glue-pen"]]
    _check_read(got, out, frames)
    for i in frames:
        assert got["frames"][str(i)]["task"] == TASKS["glue-pen"]
    # ... and those are the source's numbers (float32).
    np.testing.assert_allclose(got["frames"]["10"]["observation.state"]["value"][:7],
                               demo.joint_positions[10, :7], atol=1e-6)
    assert got["frames"][str(n0)]["episode_index"]["value"] == 1
    assert got["frames"][str(n0)]["frame_index"]["value"] == 0
    assert got["frames"][str(n0 - 1)]["timestamp"]["value"] == pytest.approx((n0 - 1) / 100,
                                                                            abs=1e-4)


def test_lerobots_own_reader_loads_a_pose_state_float64_dataset_of_two_tasks(
    tmp_path: Path,
) -> None:
    """Demonstrations without joints (pose state), two tools, float64, fps resampled."""
    python = _reader_python()
    srcs = []
    for tool, seed in (("drill", 1), ("glue-pen", 2)):
        srcs.append(tmp_path / f"{tool}.parquet")
        synthetic_demo(tool, rate=100.0, jitter=0.3, seed=seed).demo.to_parquet(srcs[-1])
    out = export_dataset(srcs, tmp_path / "ds", dtype="float64", fps=50)
    info, written = _written(out)
    n = info["total_frames"]
    n0 = written["episode_index"].index(1)
    frames = [0, n0 - 1, n0, n - 1]
    got = _lerobot_read(python, out, frames, tmp_path)
    _check_read(got, out, frames)
    assert got["fps"] == 50 and got["num_episodes"] == 2
    assert got["features"]["observation.state"]["dtype"] == "float64"
    assert got["features"]["observation.state"]["names"][:7] == [
        "left_x", "left_y", "left_z", "left_qx", "left_qy", "left_qz", "left_qw"]
    assert sorted(got["tasks"]) == sorted([TASKS["drill"], TASKS["glue-pen"]])
    assert got["frames"]["0"]["task"] == TASKS["drill"]
    assert got["frames"][str(n - 1)]["task"] == TASKS["glue-pen"]


def test_a_tool_that_is_not_built_in_exports_and_round_trips(tmp_path: Path) -> None:
    """Any tool name (issue 15) goes through the dataset: a generic task string, built-in
    tools first in the task table, and the tool name back on import."""
    import dataclasses

    drill = synthetic_demo("drill", rate=50.0).demo
    screw = dataclasses.replace(synthetic_demo("drill", rate=50.0, seed=1).demo,
                                tool="screwdriver")
    drill.to_parquet(tmp_path / "d.parquet")
    screw.to_parquet(tmp_path / "s.parquet")
    out = export_dataset([tmp_path / "s.parquet", tmp_path / "d.parquet"], tmp_path / "ds",
                         dtype="float64")
    tasks = pq.read_table(out / "meta/tasks.parquet").to_pylist()
    texts = [str(next(v for v in row.values() if isinstance(v, str))) for row in tasks]
    assert texts[0] == TASKS["drill"]
    assert "screwdriver" in texts[1]
    assert {read_episode(out, k).tool for k in (0, 1)} == {"drill", "screwdriver"}
