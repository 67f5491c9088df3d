"""The speed work leaves every row of the default (collision-aware) execution as it was:
a small protocol's rows, frozen from the code before the optimisations (commit 339ae6d),
come out the same, details and simulated durations included, on the local pool (and on a
Ray cluster: tests/experiment/test_experiment_ray_cluster.py).

Refreeze (``python tests/experiment/test_experiment_identity.py``) only with a deliberate
change of the scene, tools, teacher or execution, and say so in the commit.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path
from typing import Any

import pytest

from tooluse.experiment import run_protocol
from tooluse.experiment.trial import sim_available

HAVE_SIM, MISSING = sim_available()
FROZEN = Path(__file__).parent / "data" / "aware_rows_339ae6d.json"
#: what is compared of each row (the wall time differs from run to run)
COLUMNS = ("success", "failure_reason", "first_failed_stage", "details", "sim_duration",
           "stage_positioned", "stage_pressed", "stage_released", "stage_neutral")


def small_protocol(out: Path, **kw: Any) -> dict[str, dict[str, Any]]:
    """Glue pen, 4 of its configurations x both methods, collision-aware execution as it was
    frozen (before replanning: ``aware-noreplan``)."""
    result = run_protocol("paper", out, tools=["glue-pen"], configs=["c00", "c01", "c02", "c06"],
                          execution="aware-noreplan", progress=False, video=False,
                          timelines=False, **kw)
    return {r["key"]: {c: r[c] for c in COLUMNS} for r in result.rows}


@pytest.mark.skipif(not HAVE_SIM, reason=f"the simulator pieces are not all built: {MISSING}")
def test_aware_rows_are_identical_to_the_frozen_ones(tmp_path: Path) -> None:
    want = json.loads(FROZEN.read_text())["rows"]
    got = small_protocol(tmp_path, workers=2)
    assert sorted(got) == sorted(want)
    for key in want:
        assert got[key] == want[key], key


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        rows = small_protocol(Path(tmp), workers=2)
    FROZEN.write_text(json.dumps({"note": "tests/experiment/test_experiment_identity.py",
                                  "rows": rows}, indent=1, sort_keys=True) + "\n")
    print(f"wrote {FROZEN} ({len(rows)} rows)")
    sys.exit(0)
