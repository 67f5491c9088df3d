"""Shared helpers for the benchmarks: robust timing and a small result table."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any


def time_call(
    fn: Callable[[], Any], *, min_time: float = 0.2, repeat: int = 5
) -> tuple[float, float]:
    """Median and best seconds per call of ``fn`` over ``repeat`` batches (>= ``min_time`` total).

    The batch size is calibrated once. The median is what a loaded machine gives; the best
    batch is the cost of the code itself (other processes only ever add time).
    """
    fn()  # warm-up (imports, caches)
    number = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        elapsed = time.perf_counter() - t0
        if elapsed >= min_time / repeat or number >= 1 << 20:
            break
        number *= 2
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples), min(samples)


def fmt_time(seconds: float) -> str:
    """``12.3 us`` / ``1.23 ms`` / ``1.23 s``."""
    if seconds != seconds:  # NaN
        return "-"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    if seconds < 1.0:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def print_table(title: str, columns: list[str], rows: list[list[str]]) -> None:
    """A rich table when rich is installed, plain aligned text otherwise."""
    try:
        from rich.console import Console
        from rich.table import Table
    except ImportError:  # pragma: no cover - rich is a core dependency
        widths = [max(len(c), *(len(r[i]) for r in rows)) for i, c in enumerate(columns)]
        print(title)
        print("  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True)))
        for r in rows:
            print("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)))
        return
    table = Table(title=title)
    for i, c in enumerate(columns):
        table.add_column(c, justify="left" if i == 0 else "right")
    for r in rows:
        table.add_row(*r)
    Console(width=220).print(table)
