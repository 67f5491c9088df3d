"""Output paths of every writing command (issue 11): an output that is one of the inputs,
or that cannot be written, is one line and exit 2, and nothing the user had is changed."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tooluse.cli import main
from tooluse.io.export import export_demonstration
from tooluse.model import ToolUseModel
from tooluse.synthetic import synthetic_demo


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The issue's set-up: demo.parquet, model.json, plan.parquet (and a bag)."""
    r = tmp_path_factory.mktemp("outputs")
    d = synthetic_demo("drill").demo
    d.to_parquet(r / "demo.parquet")
    m = ToolUseModel.learn(d)
    m.save(r / "model.json")
    m.plan(d.action_point()).to_parquet(r / "plan.parquet")
    export_demonstration(d, r / "rec.bag")
    (r / "afile").write_text("not a folder")
    return r


def _fails(capsys: pytest.CaptureFixture[str], args: list[str], *needles: str) -> str:
    with pytest.raises(SystemExit) as exc:
        main(args)
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


def _snapshot(root: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in root.iterdir() if p.is_file()}


def _commands(root: Path, out: str) -> dict[str, list[str]]:
    return {
        "learn": ["learn", f"{root}/demo.parquet", "-o", out],
        "plan": ["plan", f"{root}/model.json", "--action-point", "0.72", "0", "-0.05", "-o", out],
        "import": ["import", f"{root}/rec.bag", "-o", out, "--tool", "drill", "--tool-arm",
                   "right", "--no-progress"],
        "export": ["export", f"{root}/plan.parquet", "-o", out, "--poses-only",
                   "--no-progress"],
        "plot-demo": ["plot-demo", f"{root}/demo.parquet", "-o", out],
    }


@pytest.mark.parametrize(
    ("command", "input_name"),
    [("learn", "demo.parquet"), ("plan", "model.json"), ("import", "rec.bag"),
     ("export", "plan.parquet"), ("plot-demo", "demo.parquet")],
)
def test_an_output_that_is_the_input_is_refused(
    root: Path, capsys: pytest.CaptureFixture[str], command: str, input_name: str
) -> None:
    before = _snapshot(root)
    args = _commands(root, str(root / input_name))[command]
    _fails(capsys, args, "is the input", input_name)
    assert _snapshot(root) == before


def test_the_same_file_through_a_link_is_refused(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = _snapshot(root)
    link = tmp_path / "link.parquet"
    link.symlink_to(root / "demo.parquet")
    hard = tmp_path / "hard.parquet"
    os.link(root / "demo.parquet", hard)
    for out in (link, hard, Path(f"{root}/../{root.name}/demo.parquet")):
        _fails(capsys, ["learn", f"{root}/demo.parquet", "-o", str(out)], "is the input")
    assert _snapshot(root) == before


@pytest.mark.parametrize("command", ["learn", "plan", "import", "export", "plot-demo"])
@pytest.mark.parametrize(
    ("out", "needle"),
    [
        ("{root}/afile/m.json", "is a file, not a folder"),
        ("{tmp}", "existing folder"),
        ("{tmp}/" + "n" * 250 + ".json", "file name of"),
        ("{tmp}/" + "n" * 300 + ".json", "file name of"),
        ("{tmp}/" + "d" * 300 + "/m.json", "folder name of"),
        ("", "empty"),
        ("{tmp}/dangling", "symbolic link"),
        ("{tmp}/gone/deeper/m.json", "symbolic link"),
    ],
)
def test_an_output_that_cannot_be_written_is_one_line(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, out: str,
    needle: str,
) -> None:
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere" / "x.json")
    (tmp_path / "gone").symlink_to(tmp_path / "no-such-folder")
    before = _snapshot(root)
    target = out.format(root=root, tmp=tmp_path)
    _fails(capsys, _commands(root, target)[command], needle)
    assert _snapshot(root) == before
    assert not (tmp_path / "nowhere").exists() and not (tmp_path / "no-such-folder").exists()


def test_a_read_only_folder_is_one_line(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        if os.access(ro, os.W_OK):  # root ignores the mode: make the check see it read-only
            real = os.access
            monkeypatch.setattr(os, "access", lambda p, m, **k: False if Path(p) == ro
                                else real(p, m, **k))
        _fails(capsys, ["learn", f"{root}/demo.parquet", "-o", str(ro / "m.json")],
               "not writable", str(ro))
    finally:
        ro.chmod(0o755)
    assert list(ro.iterdir()) == []


@pytest.mark.parametrize("name", ["x.xyz", "demo.parquet", "figure.json"])
def test_plot_demo_refuses_an_unknown_image_extension(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    _fails(capsys, ["plot-demo", f"{root}/demo.parquet", "-o", str(tmp_path / name)],
           "extension", ".png")
    assert not (tmp_path / name).exists()


def test_sim_outputs_are_checked_before_simulating(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["sim", "run", f"{root}/model.json", "--action-point", "0.72", "0", "-0.05"]
    _fails(capsys, [*base, "--video", str(tmp_path / "v.avi")], "--video", ".mp4")
    _fails(capsys, [*base, "--episode", f"{root}/model.json"], "is the input")
    _fails(capsys, ["sim", "render", "-o", str(tmp_path / "r.jpg")], ".png")
    _fails(capsys, ["sim", "teach", "--tool", "drill", "-o", str(tmp_path)], "existing folder")


def test_paths_with_brackets_are_printed_as_they_are(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """rich markup in a file name ("[/x]") used to crash the summary after writing."""
    model, plan = tmp_path / "[/x].json", tmp_path / "[bold]p.parquet"
    for args in (["learn", f"{root}/demo.parquet", "-o", str(model)],
                 ["plan", str(model), "--action-point", "0.72", "0", "-0.05", "-o", str(plan)],
                 ["inspect", str(plan)],
                 ["export", str(plan), "-o", str(tmp_path / "[/b].bag"), "--poses-only",
                  "--no-progress"],
                 ["import", f"{root}/rec.bag", "-o", str(tmp_path / "[/d].parquet"), "--tool",
                  "drill", "--tool-arm", "right", "--no-progress"]):
        with pytest.raises(SystemExit) as exc:
            main(args)
        out = capsys.readouterr()
        assert exc.value.code == 0, out.err
        if args[0] == "learn":
            assert f"to {model}" in out.out.replace("\n", "")


def test_ros2_bag_folder_with_a_users_file_is_not_replaced(
        root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An earlier ROS 2 bag is replaced as a whole; one holding a file of the user's is not
    (the export removed it with the old bag)."""
    out = tmp_path / "plan_bag"
    args = ["export", str(root / "plan.parquet"), "-o", str(out), "--ros2", "--poses-only",
            "--no-progress"]
    main_ok(args)
    main_ok(args)  # an earlier bag: replaced
    (out / "notes.txt").write_text("mine")
    _fails(capsys, args, "notes.txt")
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "metadata.yaml").is_file()


def main_ok(args: list[str]) -> None:
    try:
        main(args)
    except SystemExit as exc:
        assert exc.code in (0, None), exc.code
