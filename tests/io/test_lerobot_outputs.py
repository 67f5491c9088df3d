"""export-dataset and import-dataset never lose data: issue 26's reproducers, each a
regression test. An existing non-empty folder that is not an earlier export is refused, an
output that is, contains or lies inside an input is refused, and replacing an earlier
export swaps whole folders (a failure leaves the old one)."""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
from pathlib import Path

import pytest

from tooluse._atomic import swap_in_folder
from tooluse.cli import main
from tooluse.errors import OutputPathError, ValidationError
from tooluse.io.lerobot import export_dataset, read_episode
from tooluse.synthetic import synthetic_demo


def tree(root: Path) -> dict[str, str]:
    """Every file below ``root`` (links not followed) with a digest of its bytes."""
    out: dict[str, str] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = p.relative_to(root).as_posix()
            if p.is_symlink():
                out[rel] = "link:" + os.readlink(p)
            elif p.is_file():
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
            else:
                out[rel] = "dir"
    return out


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working folder holding demo.parquet and a subfolder with notes; cwd is it."""
    synthetic_demo("drill", rate=50.0).demo.to_parquet(tmp_path / "demo.parquet")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "notes.txt").write_text("mine\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def cli(*args: str) -> tuple[int, str]:
    """``tooluse ARGS`` in-process through the real entry point: exit code, stderr (or
    stdout when it succeeds)."""
    out, err = io.StringIO(), io.StringIO()
    code = 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(list(args))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return code, err.getvalue() if code else out.getvalue()


@pytest.mark.parametrize("out", [".", "", "..", "./", "sub/..", "sub/."])
def test_export_into_the_current_or_parent_folder_is_refused(work: Path, out: str) -> None:
    """`export-dataset demo.parquet -o .` emptied the working folder (also '' and '..')."""
    before = tree(work.parent)
    code, text = cli("export-dataset", "demo.parquet", "-o", out)
    assert code == 2, text
    assert "error:" in text and "folder" in text
    assert tree(work.parent) == before


def test_export_from_a_subfolder_into_dot_is_refused(work: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """The issue's exact reproducer: `tooluse export-dataset ../demo.parquet -o .`."""
    monkeypatch.chdir(work / "sub")
    before = tree(work)
    code, text = cli("export-dataset", "../demo.parquet", "-o", ".")
    assert code == 2, text
    code, text = cli("export-dataset", "../demo.parquet", "-o", str(work / "sub"))
    assert code == 2, text
    assert tree(work) == before


def test_export_into_a_folder_of_the_users_is_refused(work: Path) -> None:
    mine = work / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("x\n")
    before = tree(work)
    code, text = cli("export-dataset", "demo.parquet", "-o", "mine")
    assert code == 2, text
    assert "not empty" in text and "notes.txt" in text
    assert tree(work) == before


def test_export_onto_its_input_file_is_refused(work: Path) -> None:
    """`-o demo.parquet` turned the input into a folder."""
    before = tree(work)
    code, text = cli("export-dataset", "demo.parquet", "-o", "demo.parquet")
    assert code == 2, text
    assert tree(work) == before


def test_export_of_a_folder_into_itself_or_around_it_is_refused(work: Path) -> None:
    """`export-dataset results -o results` deleted the inputs."""
    results = work / "results"
    (results / "paper").mkdir(parents=True)
    synthetic_demo("tacker", rate=50.0).demo.to_parquet(results / "paper" / "d.parquet")
    before = tree(work)
    for out in ("results", "results/ds", "results/paper"):
        code, text = cli("export-dataset", "results", "-o", out)
        assert code == 2, (out, text)
        assert "input" in text
    code, text = cli("export-dataset", "results/paper", "-o", "results")
    assert code == 2, text
    assert "contains the input" in text
    assert tree(work) == before


def test_export_into_a_symlinked_folder_is_refused(work: Path) -> None:
    (work / "empty").mkdir()
    (work / "link").symlink_to(work / "empty")
    code, text = cli("export-dataset", "demo.parquet", "-o", "link")
    assert code == 2, text
    assert "symbolic link" in text
    assert list((work / "empty").iterdir()) == []


def test_export_replaces_an_earlier_export_and_an_empty_folder(work: Path) -> None:
    (work / "empty").mkdir()
    assert cli("export-dataset", "demo.parquet", "-o", "empty")[0] == 0
    assert cli("export-dataset", "demo.parquet", "-o", "ds")[0] == 0
    first = tree(work / "ds")
    code, text = cli("export-dataset", "demo.parquet", "-o", "ds", "--fps", "25")
    assert code == 0, text
    assert tree(work / "ds") != first
    assert read_episode(work / "ds", 0).n_samples > 1
    # no temporary or backup folder is left beside it
    assert sorted(p.name for p in work.iterdir()) == ["demo.parquet", "ds", "empty", "sub"]


def test_an_earlier_export_with_a_file_of_the_users_is_refused(work: Path) -> None:
    assert cli("export-dataset", "demo.parquet", "-o", "ds")[0] == 0
    (work / "ds" / "README.md").write_text("my notes\n")
    before = tree(work)
    code, text = cli("export-dataset", "demo.parquet", "-o", "ds")
    assert code == 2, text
    assert "README.md" in text
    assert tree(work) == before


def test_a_failed_swap_keeps_the_earlier_export(work: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    assert cli("export-dataset", "demo.parquet", "-o", "ds")[0] == 0
    before = tree(work)
    real = Path.rename
    calls = {"n": 0}

    def flaky(self: Path, target: str | os.PathLike[str]) -> Path:
        calls["n"] += 1
        if calls["n"] == 2:  # the new folder's move into place
            raise OSError(28, "No space left on device")
        return real(self, target)

    monkeypatch.setattr(Path, "rename", flaky)
    with pytest.raises(OSError):
        export_dataset([work / "demo.parquet"], work / "ds", fps=25)
    monkeypatch.setattr(Path, "rename", real)
    assert tree(work) == before


def test_swap_in_folder_interrupted_restores(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    old, new = tmp_path / "out", tmp_path / "new"
    old.mkdir()
    (old / "a").write_text("old")
    new.mkdir()
    (new / "b").write_text("new")
    real = Path.rename

    def interrupted(self: Path, target: str | os.PathLike[str]) -> Path:
        if self == new:
            raise KeyboardInterrupt
        return real(self, target)

    monkeypatch.setattr(Path, "rename", interrupted)
    with pytest.raises(KeyboardInterrupt):
        swap_in_folder(new, old)
    monkeypatch.setattr(Path, "rename", real)
    assert (old / "a").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new", "out"]
    swap_in_folder(new, old)
    assert sorted(p.name for p in old.iterdir()) == ["b"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("args", [
    ["--fps", "1000000000"], ["--fps", "0"], ["--fps", "-5"],
    ["--video", "--video-size", "0x0"], ["--video", "--video-size", "100000x100000"],
    ["--video", "--video-size", "321x240"], ["--video-size", "abc"],
    ["--video", "--fps", "1000"],
])
def test_export_sizes_are_bounded_before_allocation(work: Path, args: list[str]) -> None:
    """`--fps 1e9` asked for 74 GiB; `--video-size 0x0` / `100000x100000` crashed."""
    before = tree(work)
    code, text = cli("export-dataset", "demo.parquet", "-o", "ds", *args)
    assert code == 2, text
    assert text.count("\n") == 1 and text.startswith("error:")
    assert tree(work) == before


@pytest.mark.parametrize("call", [
    lambda w: export_dataset("demo.parquet", w / "ds"),  # a str, not a list
    lambda w: export_dataset([3], w / "ds"),
    lambda w: export_dataset([w / "demo.parquet"], 7),
    lambda w: export_dataset([w / "demo.parquet"], w / "ds", fps=2.5),
    lambda w: export_dataset([w / "demo.parquet"], w / "ds", fps=True),
    lambda w: export_dataset([w / "demo.parquet"], w / "ds", state="x"),
    lambda w: export_dataset([w / "demo.parquet"], w / "ds", dtype=["float32"]),
    lambda w: export_dataset([w / "demo.parquet"], w / "ds", video=True, video_size=(1, 2, 3)),
    lambda w: export_dataset([w / "demo.parquet"], w / "ds", progress=5),
])
def test_export_dataset_arguments_of_the_wrong_type(work: Path, call: object) -> None:
    with pytest.raises(ValidationError):
        call(work)  # type: ignore[operator]
    assert not (work / "ds").exists()


@pytest.fixture
def dataset(work: Path) -> Path:
    assert cli("export-dataset", "demo.parquet", "-o", "ds")[0] == 0
    (work / "map.toml").write_text('tool = "drill"\ntool_arm = "right"\n')
    return work / "ds"


@pytest.mark.parametrize("out", ["map.toml", "ds/meta/info.json", "ds/new.parquet", "ds",
                                 "demo.parquet"])
def test_import_dataset_never_writes_over_or_into_its_inputs(dataset: Path, out: str) -> None:
    """`import-dataset ds --mapping map.toml -o map.toml` replaced the mapping with Parquet;
    `-o ds/meta/info.json` destroyed the dataset."""
    work = dataset.parent
    before = tree(work)
    args = ["import-dataset", "ds", "-o", out]
    if out == "map.toml":
        args += ["--mapping", "map.toml"]
    if out == "demo.parquet":  # an unrelated existing file is replaced: that is fine
        assert cli(*args)[0] == 0
        return
    code, text = cli(*args)
    assert code == 2, text
    assert tree(work) == before


def test_output_inside_an_input_folder_is_refused_by_every_writer(tmp_path: Path) -> None:
    from tooluse._paths import check_output_path

    (tmp_path / "bag").mkdir()
    with pytest.raises(OutputPathError, match="inside the input folder"):
        check_output_path(tmp_path / "bag" / "x.parquet", inputs=[tmp_path / "bag"])
    with pytest.raises(OutputPathError, match="contains the input"):
        check_output_path(tmp_path, inputs=[tmp_path / "bag"], folder=True)
    assert check_output_path(tmp_path / "x.parquet", inputs=[tmp_path / "bag"])
