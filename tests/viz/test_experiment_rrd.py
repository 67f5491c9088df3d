"""``tooluse experiment`` writes one Rerun recording per tool for the run it keeps."""

from __future__ import annotations

from pathlib import Path

import pytest

rr = pytest.importorskip("rerun")

from tooluse.experiment import run_protocol  # noqa: E402
from tooluse.experiment.trial import sim_available  # noqa: E402

HAVE_SIM, MISSING = sim_available()


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_SIM, reason=f"the simulator pieces are not all built: {MISSING}")
def test_the_experiment_writes_a_recording_per_tool_and_no_rrd_turns_it_off(
        tmp_path: Path) -> None:
    result = run_protocol("paper", tmp_path / "on", tools=["glue-pen"], configs=["c00"],
                          workers=1, progress=False, video=False, timelines=True)
    path = result.files["recording_glue-pen"]
    assert path == result.out_dir / "recording_glue-pen.rrd" and path.is_file()
    entities = {c.entity_path for c in rr.chunk.RrdReader(path).stream()}
    roots = {"/".join(e.split("/")[:3]) for e in entities if e.count("/") >= 3}
    assert {r.split("/")[1] for r in roots} == {"demonstration", "plan", "episode"}
    assert "/demonstration/glue-pen" in roots
    # the worker wrote it beside the run's files; the parent only moved it
    assert not list((result.out_dir / "artifacts").glob("recording_*"))
    # resumed (every run done already): the parent writes it again from the kept files
    path.unlink()
    again = run_protocol("paper", tmp_path / "on", tools=["glue-pen"], configs=["c00"],
                         workers=1, progress=False, video=False, timelines=True)
    assert again.files["recording_glue-pen"] == path and path.is_file()
    off = run_protocol("paper", tmp_path / "off", tools=["glue-pen"], configs=["c00"],
                       workers=1, progress=False, video=False, timelines=True, rrd=False)
    assert not any(k.startswith("recording_") for k in off.files)
    assert not list(off.out_dir.glob("*.rrd"))
