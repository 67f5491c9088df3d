"""Fixtures of the io tests: synthetic Baxter bags in every storage format."""

from __future__ import annotations

from pathlib import Path

import pytest
from bagfactory import Source, write_synthetic_bag


@pytest.fixture(params=["ros1", "sqlite3", "mcap"])
def bag_kind(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture
def synthetic_bag(tmp_path: Path, bag_kind: str) -> tuple[Path, Source]:
    path = tmp_path / ("demo.bag" if bag_kind == "ros1" else f"demo_{bag_kind}")
    return path, write_synthetic_bag(path, bag_kind)
