"""The experiment films its kept runs without antialiasing (half the rendering time);
``tooluse sim run --video`` keeps the default (antialiased)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("mujoco")

from tooluse.experiment import _video
from tooluse.experiment.scenarios import paper_protocol
from tooluse.experiment.trial import TrialArtifacts, TrialSetup, save_artifacts


class _Stored:
    def to_parquet(self, path: Path) -> None:
        Path(path).write_bytes(b"")


@pytest.fixture
def calls(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    from tooluse.sim import render

    seen: list[dict[str, Any]] = []

    def fake(scene: Any, episode: Any, path: Any, **kw: Any) -> Path:
        seen.append(kw)
        return Path(path)

    monkeypatch.setattr(render, "render_episode", fake)
    return seen


def test_the_experiments_videos_are_not_antialiased(calls, tmp_path: Path) -> None:
    notes: list[str] = []
    assert _video(None, None, tmp_path / "run.mp4", notes) == tmp_path / "run.mp4"
    spec = paper_protocol(tools=("drill",))[0]
    setup = TrialSetup(artifact_keys=(spec.key,), artifact_dir=str(tmp_path), video=True)
    save_artifacts(spec, TrialArtifacts(plan=_Stored(), episode=_Stored()), setup)
    assert calls == [{"antialias": False}, {"antialias": False}]
    assert not notes


def test_render_episode_antialiases_by_default() -> None:
    """What ``tooluse sim run --video`` gets (it passes no ``antialias``)."""
    import inspect

    from tooluse.sim.render import render_episode

    assert inspect.signature(render_episode).parameters["antialias"].default is True
