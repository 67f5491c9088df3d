"""The speed work leaves every row of the default (collision-aware) execution as it was:
a small protocol's rows, frozen from the code before the optimisations (commit 339ae6d),
come out the same, details and simulated durations included, on the local pool (a Ray
cluster gives the local pool's rows: tests/experiment/test_experiment_ray_cluster.py).

The rows are stored per machine arithmetic (``tests/frozen_arithmetic.py``), each set
computed by the frozen code (339ae6d, with the test of a995b5b) on its machine. Refreeze
(``python tests/experiment/test_experiment_identity.py --freeze NOTE`` replaces this
machine's set) only with a deliberate change of the scene, tools, teacher or execution,
refreeze every set, and say so in the commit.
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from frozen_arithmetic import add_set, check_frozen

HAVE_SIM, MISSING = sim_available()
#: the row sets: [{"probe", "machine", "frozen_from", "rows": {key: {column: value}}}]
FROZEN = Path(__file__).parent / "data" / "aware_rows_frozen.json"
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
    sets = json.loads(FROZEN.read_text())["sets"]
    got = small_protocol(tmp_path, workers=2)
    assert sorted(got) == sorted(sets[0]["rows"])
    check_frozen(got, sets, "rows", "the small protocol's rows")


if __name__ == "__main__":  # with --freeze NOTE: store this machine's rows
    with tempfile.TemporaryDirectory() as tmp:
        rows = small_protocol(Path(tmp), workers=2)
    if len(sys.argv) > 2 and sys.argv[1] == "--freeze":
        add_set(FROZEN, "rows", rows, sys.argv[2])
        print(f"stored this machine's {len(rows)} rows in {FROZEN}")
    else:
        print(json.dumps(rows, indent=1, sort_keys=True))
    sys.exit(0)
