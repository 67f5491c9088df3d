"""Reduced protocols end to end: Table I, summary.json, Markdown and plots agree."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tooluse.experiment import ExtendedDesign, run_protocol
from tooluse.experiment.report import (
    PAPER_TABLE_I,
    SYNTHETIC_WARNING,
    table_i,
    table_i_markdown,
    table_i_rich,
)

PNG = b"\x89PNG\r\n\x1a\n"


def test_reduced_paper_protocol_synthetic(tmp_path: Path) -> None:
    result = run_protocol(
        "paper", tmp_path, tools=["glue-pen"], configs=["c08", "c09", "c10"],
        trial="synthetic", workers=1, progress=False,
    )
    rows = result.rows
    assert len(rows) == 6 and result.trial == "synthetic"
    out = tmp_path / "paper"
    for name in ("summary.json", "table_i.md", "top_view.png", "runs.parquet"):
        assert (out / name).is_file(), name
    assert (out / "top_view.png").read_bytes()[:8] == PNG
    summary = json.loads((out / "summary.json").read_text())
    assert summary["synthetic"] is True
    for method in ("dmp", "sequential-joint"):
        mine = [r for r in rows if r["method"] == method]
        cell = summary["tools"]["glue-pen"]["methods"][method]
        assert cell["trials"] == 3
        assert cell["successes"] == sum(r["success"] for r in mine)
        assert cell["stages"]["positioned"] == sum(r["stage_positioned"] for r in mine)
        assert cell["successes"] <= cell["stages"]["neutral"] <= cell["stages"]["positioned"]
        lo, hi = cell["wilson95"]
        assert 0 <= lo <= cell["successes"] / 3 <= hi <= 1
    t = table_i(rows)[0]
    md = (out / "table_i.md").read_text()
    assert SYNTHETIC_WARNING in md
    k, n = t["ours_dmp"]
    assert f"({k}/{n})" in md and "(12/12)" in md  # ours beside the paper's
    assert t["paper_baseline"] == PAPER_TABLE_I["glue-pen"]["baseline"]
    assert summary["tools"]["glue-pen"]["mcnemar_dmp_vs_baseline"]["n_pairs"] == 3
    # rerun: nothing new is run, the same table comes out
    again = run_protocol("paper", tmp_path, tools=["glue-pen"], configs=["c08", "c09", "c10"],
                         trial="synthetic", workers=1, progress=False)
    assert table_i_markdown(again.rows) == md


def test_rich_table_lists_every_tool() -> None:
    from rich.console import Console

    rows = [
        {"tool": tool, "method": m, "success": ok, "pair_key": f"{tool}/{i}", "trial": "sim"}
        for tool in ("drill", "tacker")
        for i, ok in enumerate([True, False])
        for m in ("dmp", "sequential-joint")
    ]
    console = Console(record=True, width=160)
    console.print(table_i_rich(rows))
    text = console.export_text()
    assert "drill" in text and "tacker" in text and "glue-pen" not in text
    assert "50.0% (1/2)" in text and "33.3% (4/12)" in text
    assert "SYNTHETIC" not in text


def test_reduced_extended_protocol_synthetic(tmp_path: Path) -> None:
    design = ExtendedDesign(n_points=4, n_noise_points=4, n_tau_points=1, n_moving_points=1)
    result = run_protocol("extended", tmp_path, tools=["tacker"], design=design,
                          trial="synthetic", workers=1, progress=False)
    out = tmp_path / "extended"
    for name in ("summary.json", "extended.md", "success_vs_noise.png",
                 "success_vs_distance.png", "top_view.png"):
        assert (out / name).is_file(), name
    for name in ("success_vs_noise.png", "success_vs_distance.png"):
        assert (out / name).read_bytes()[:8] == PNG
    summary = json.loads((out / "summary.json").read_text())
    conds = summary["conditions"]["tacker"]
    assert set(conds) == {"noise-0mm-0deg", "noise-2mm-1deg", "noise-5mm-2deg", "tau-0.5",
                          "tau-2", "moving-3cm"}
    assert conds["noise-0mm-0deg"]["dmp"]["trials"] == 4
    assert sum(c["dmp"]["trials"] for c in conds.values()) == len(result.rows) // 2
    md = (out / "extended.md").read_text()
    assert "McNemar" in md and "Wilson" in md and "Failure taxonomy" in md


def test_unknown_protocol_or_tool(tmp_path: Path) -> None:
    from tooluse.errors import ValidationError

    with pytest.raises(ValidationError, match="protocol"):
        run_protocol("nope", tmp_path, trial="synthetic", progress=False)
    with pytest.raises(ValidationError, match="tools"):
        run_protocol("paper", tmp_path, tools=["hammer"], trial="synthetic", progress=False)
    with pytest.raises(ValidationError, match="trial"):
        run_protocol("paper", tmp_path, trial="dream", progress=False)


def test_replanned_counts_runs_with_transits_per_tool_and_method() -> None:
    from tooluse.experiment.report import replanned

    def row(tool: str, method: str, success: bool, details: object) -> dict[str, object]:
        return {"tool": tool, "method": method, "success": success, "details": details}

    rows = [
        row("drill", "dmp", True, json.dumps({"transits": 1, "transit_delay": 2.5})),
        row("drill", "dmp", False, {"transits": 2}),
        row("drill", "dmp", True, "{}"),
        row("tacker", "dmp", True, "not json"),
        row("drill", "sequential-joint", False, None),
        row("tacker", "dmp", True, {"transits": 1, "refused_before": "predicted_collision"}),
        row("tacker", "dmp", False, {"transits": 1, "refused_before": "unreachable"}),
        row("tacker", "dmp", True, {"transits": 1}),
    ]
    assert replanned(rows) == {
        "drill/dmp": {"runs": 2, "successes": 1, "wider": 0, "wider_successes": 0},
        "tacker/dmp": {"runs": 3, "successes": 2, "wider": 2, "wider_successes": 1},
    }
    assert replanned(rows[2:5]) == {}


def test_table_i_says_who_demonstrated() -> None:
    from tooluse.experiment.report import table_i_markdown

    base = {"protocol": "paper", "config_id": "c00", "tool": "drill", "success": True,
            "trial": "sim", "failure_reason": "", "key": "k", "pair_key": "p"}
    rows = [dict(base, method=m, key=f"k{m}") for m in ("dmp", "sequential-joint")]
    assert "one scripted demonstration" in table_i_markdown(rows)
    human = [dict(r, teacher="human", teacher_label="high") for r in rows]
    assert "one human-like (high) demonstration" in table_i_markdown(human)
