"""The fuzz suite's session: shared inputs built once, and the count of cases run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from fuzz_helpers import CASES, PROFILE


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if CASES:
        total = sum(CASES.values())
        terminalreporter.write_line(
            f"fuzz ({PROFILE}): {total} generated cases in {len(CASES)} tests"
        )


@pytest.fixture(scope="session")
def demo() -> Any:
    from tooluse.synthetic import synthetic_demo

    return synthetic_demo("drill").demo


@pytest.fixture(scope="session")
def model(demo: Any) -> Any:
    from tooluse.model import ToolUseModel

    return ToolUseModel.learn(demo)


@pytest.fixture(scope="session")
def files(tmp_path_factory: pytest.TempPathFactory, demo: Any, model: Any) -> dict[str, Path]:
    """A demonstration (Parquet and CSV), its model and a plan, written once."""
    root = tmp_path_factory.mktemp("fuzz-inputs")
    paths = {
        "demo": root / "demo.parquet",
        "csv": root / "demo.csv",
        "model": root / "model.json",
        "plan": root / "plan.parquet",
    }
    demo.to_parquet(paths["demo"])
    demo.to_csv(paths["csv"])
    model.save(paths["model"])
    model.plan(demo.action_point()).to_parquet(paths["plan"])
    return paths
