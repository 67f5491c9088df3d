"""``atomic_outputs``: all outputs of one command succeed together, or none is changed."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tooluse._atomic import atomic_outputs, check_outputs
from tooluse.errors import OutputPathError


def _state(root: Path) -> dict[str, bytes | str]:
    """Every entry under ``root``: file bytes, 'dir' or the target of a link."""
    out: dict[str, bytes | str] = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if p.is_symlink():
            out[rel] = "-> " + os.readlink(p)
        elif p.is_dir():
            out[rel] = "dir"
        else:
            out[rel] = p.read_bytes()
    return out


@pytest.fixture
def existing(tmp_path: Path) -> tuple[Path, Path, Path]:
    """An earlier run's outputs: a folder (a bag) and two files."""
    bag = tmp_path / "t"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("old bag\n")
    a = tmp_path / "t.left.goal.yaml"
    b = tmp_path / "t.right.goal.yaml"
    a.write_text("old left\n")
    b.write_text("old right\n")
    return bag, a, b


def _write(temps: list[Path]) -> None:
    temps[0].mkdir()
    (temps[0] / "metadata.yaml").write_text("new bag\n")
    temps[1].write_text("new left\n")
    temps[2].write_text("new right\n")


def test_all_outputs_are_replaced_together(tmp_path: Path, existing: tuple[Path, ...]) -> None:
    bag, a, b = existing
    with atomic_outputs([bag, a, b], folders=[bag]) as temps:
        assert [t.name for t in temps] == [bag.name, a.name, b.name]
        assert all(t.parent.parent == tmp_path for t in temps)  # beside their targets
        _write(temps)
    assert (bag / "metadata.yaml").read_text() == "new bag\n"
    assert a.read_text() == "new left\n" and b.read_text() == "new right\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([bag.name, a.name, b.name])


@pytest.mark.parametrize("fail_at", [1, 2, 3, 4, 5, 6])
def test_a_rename_that_fails_mid_commit_restores_everything(
    tmp_path: Path, existing: tuple[Path, ...], monkeypatch: pytest.MonkeyPatch, fail_at: int
) -> None:
    """Each commit is two renames (old aside, new in); fail at each in turn."""
    bag, a, b = existing
    before = _state(tmp_path)
    real = os.replace
    calls = {"n": 0}

    def flaky(src: os.PathLike[str] | str, dst: os.PathLike[str] | str) -> None:
        calls["n"] += 1
        if calls["n"] == fail_at:
            raise OSError(28, "No space left on device", str(dst))
        real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(OutputPathError, match="nothing was changed"), \
            atomic_outputs([bag, a, b], folders=[bag]) as temps:
        _write(temps)
    monkeypatch.setattr(os, "replace", real)
    assert _state(tmp_path) == before


def test_keyboard_interrupt_mid_write_leaves_everything(tmp_path: Path,
                                                        existing: tuple[Path, ...]) -> None:
    bag, a, b = existing
    before = _state(tmp_path)
    with pytest.raises(KeyboardInterrupt), atomic_outputs([bag, a, b], folders=[bag]) as temps:
        temps[0].mkdir()
        (temps[0] / "metadata.yaml").write_text("half")
        raise KeyboardInterrupt
    assert _state(tmp_path) == before


def test_keyboard_interrupt_during_the_commit_restores(
    tmp_path: Path, existing: tuple[Path, ...], monkeypatch: pytest.MonkeyPatch
) -> None:
    bag, a, b = existing
    before = _state(tmp_path)
    real = os.replace
    calls = {"n": 0}

    def interrupted(src: os.PathLike[str] | str, dst: os.PathLike[str] | str) -> None:
        calls["n"] += 1
        if calls["n"] == 4:  # the second output's new file, after the first is in
            raise KeyboardInterrupt
        real(src, dst)

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt), atomic_outputs([bag, a, b], folders=[bag]) as temps:
        _write(temps)
    monkeypatch.setattr(os, "replace", real)
    assert _state(tmp_path) == before


def test_new_outputs_that_fail_leave_nothing(tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    real = os.replace
    calls = {"n": 0}

    def flaky(src: os.PathLike[str] | str, dst: os.PathLike[str] | str) -> None:
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(5, "Input/output error", str(dst))
        real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    outs = [tmp_path / "x", tmp_path / "x.left.goal.yaml", tmp_path / "x.right.goal.yaml"]
    with pytest.raises(OutputPathError, match="Input/output error"), \
            atomic_outputs(outs, folders=[outs[0]]) as temps:
        _write(temps)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["folder", "dangling"])
def test_a_bad_second_output_is_refused_before_anything(
    tmp_path: Path, existing: tuple[Path, ...], kind: str
) -> None:
    bag, a, b = existing
    b.unlink()
    if kind == "folder":
        b.mkdir()
    else:
        b.symlink_to(tmp_path / "nowhere" / "x")
    before = _state(tmp_path)
    entered = False
    with pytest.raises(OutputPathError, match=r"t\.right\.goal\.yaml"), \
            atomic_outputs([bag, a, b], folders=[bag]):
        entered = True
    assert not entered
    assert _state(tmp_path) == before


def test_an_output_that_is_an_input_is_refused(tmp_path: Path) -> None:
    plan = tmp_path / "t.left.goal.yaml"
    plan.write_text("the plan")
    link = tmp_path / "link.yaml"
    link.symlink_to(plan)
    for out in (plan, link):
        with pytest.raises(OutputPathError, match="is the input"):
            check_outputs([tmp_path / "t", out], inputs=[plan], folders=[tmp_path / "t"])
    assert plan.read_text() == "the plan"


def test_a_folder_output_holding_an_input_is_refused(tmp_path: Path) -> None:
    bag = tmp_path / "t"
    (bag / "sub").mkdir(parents=True)
    plan = bag / "sub" / "plan.parquet"
    plan.write_text("p")
    with pytest.raises(OutputPathError, match="contains the input"):
        check_outputs([bag], inputs=[plan], folders=[bag])


def test_the_same_output_twice_is_refused(tmp_path: Path) -> None:
    with pytest.raises(OutputPathError, match="the same file"):
        check_outputs([tmp_path / "a.yaml", tmp_path / "." / "a.yaml"])


def test_an_output_not_written_commits_nothing(tmp_path: Path,
                                               existing: tuple[Path, ...]) -> None:
    bag, a, b = existing
    before = _state(tmp_path)
    with pytest.raises(OutputPathError, match="was not written"), \
            atomic_outputs([bag, a, b], folders=[bag]) as temps:
        temps[1].write_text("only one")
    assert _state(tmp_path) == before


def test_folders_made_for_outputs_are_removed_on_failure(tmp_path: Path) -> None:
    outs = [tmp_path / "a" / "b" / "t", tmp_path / "a" / "b" / "t.left.goal.yaml",
            tmp_path / "c" / "u.yaml"]
    with pytest.raises(RuntimeError), atomic_outputs(outs, folders=[outs[0]]) as temps:
        temps[0].mkdir()
        raise RuntimeError("the writer failed")
    assert list(tmp_path.iterdir()) == []
    with atomic_outputs(outs, folders=[outs[0]]) as temps:
        temps[0].mkdir()
        temps[1].write_text("l")
        temps[2].write_text("u")
    assert outs[1].read_text() == "l" and outs[2].read_text() == "u" and outs[0].is_dir()
