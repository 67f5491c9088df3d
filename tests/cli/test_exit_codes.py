"""Exit codes: 2 and one line for user errors (ToolUseError, OSError on a path), 1 and the
traceback for bugs, so that scripts and tests can tell the two apart (issue 11)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tooluse.cli import main
from tooluse.errors import FileFormatError
from tooluse.synthetic import synthetic_demo


def _run(capsys: pytest.CaptureFixture[str], args: list[str]) -> tuple[int, str]:
    with pytest.raises(SystemExit) as exc:
        main(args)
    code = exc.value.code
    return (0 if code is None else int(code)), capsys.readouterr().err


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("codes") / "demo.parquet"
    synthetic_demo("drill").demo.to_parquet(path)
    return path


def test_a_tooluse_error_is_exit_2_and_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    demo_file: Path,
) -> None:
    from tooluse import demo as demo_module

    def fail(*_: object, **__: object) -> None:
        raise FileFormatError("first line\nsecond line\r\n\tthird")

    monkeypatch.setattr(demo_module, "load_demonstration", fail)
    code, err = _run(capsys, ["learn", str(demo_file), "-o", str(tmp_path / "m.json")])
    assert code == 2
    assert err == "error: first line second line third\n"


def test_an_os_error_is_exit_2_and_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    demo_file: Path,
) -> None:
    from tooluse import demo as demo_module

    def fail(*_: object, **__: object) -> None:
        raise PermissionError(13, "Permission denied", str(demo_file))

    monkeypatch.setattr(demo_module, "load_demonstration", fail)
    code, err = _run(capsys, ["learn", str(demo_file), "-o", str(tmp_path / "m.json")])
    assert code == 2
    assert "Permission denied" in err and str(demo_file) in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_bug_is_exit_1_with_the_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    demo_file: Path,
) -> None:
    from tooluse import demo as demo_module

    def fail(*_: object, **__: object) -> None:
        raise ZeroDivisionError("a bug inside")

    monkeypatch.setattr(demo_module, "load_demonstration", fail)
    code, err = _run(capsys, ["learn", str(demo_file), "-o", str(tmp_path / "m.json")])
    assert code == 1
    assert "Traceback" in err and "ZeroDivisionError: a bug inside" in err
    assert not (tmp_path / "m.json").exists()


def test_bad_options_are_exit_2(capsys: pytest.CaptureFixture[str], demo_file: Path) -> None:
    code, _ = _run(capsys, ["learn", str(demo_file)])  # -o is required
    assert code == 2


def test_a_missing_input_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _run(capsys, ["inspect", str(tmp_path / "nothing.parquet")])
    assert code == 2 and "does not exist" in err and len(err.strip().splitlines()) == 1


def test_learn_n_basis_too_large_is_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], demo_file: Path
) -> None:
    code, err = _run(capsys, ["learn", str(demo_file), "-o", str(tmp_path / "m.json"),
                              "--n-basis", "10000000"])
    assert code == 2 and "n_basis" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "m.json").exists()


@pytest.mark.parametrize(
    "args",
    [["learn"], ["learn", "d.parquet", "-o", "m.json", "--nope"],
     ["plan", "m.json", "-o", "p.parquet", "--action-point", "1", "2"],
     ["plan", "m.json", "-o", "p.parquet", "--action-point", "1", "2", "3", "--dt", "abc"]],
)
def test_a_usage_error_is_exit_2_and_one_line(
    capsys: pytest.CaptureFixture[str], args: list[str]
) -> None:
    code, err = _run(capsys, args)
    assert code == 2 and err.startswith("error: ") and "--help" in err
    assert len(err.strip().splitlines()) == 1


def test_help_is_exit_0(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["learn", "--help"])
    assert exc.value.code == 0
    assert "--strict" in capsys.readouterr().out
