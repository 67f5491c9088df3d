import importlib.util
from pathlib import Path

import pytest

RUN_ALL = Path(__file__).resolve().parents[1] / "benchmarks" / "run_all.py"


def test_run_all_loads_benchmarks_with_dataclasses_and_default_argv(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Regression: benchmarks/perception.py (a dataclass, argparse) failed under `make bench`."""
    spec = importlib.util.spec_from_file_location("run_all_under_test", RUN_ALL)
    assert spec is not None and spec.loader is not None
    run_all = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(run_all)
    (tmp_path / "probe.py").write_text(
        "import sys\nfrom dataclasses import dataclass\n\n"
        "@dataclass(frozen=True)\nclass Config:\n    n: int = 1\n\n"
        "def main():\n    assert sys.argv[1:] == [], sys.argv\n    Config()\n"
    )
    monkeypatch.setattr(run_all, "HERE", tmp_path)
    assert run_all.main(["probe"]) == 0
