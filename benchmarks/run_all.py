"""Run every benchmark in this folder (``make bench``): us and our peers in the same run.

Each ``benchmarks/<name>.py`` exposes ``main()``; they run in a fixed order and print their
own tables with ratios. ``python benchmarks/run_all.py dmp io`` runs a subset.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ("dmp", "model", "io", "sim", "perception", "experiment")


def _load(name: str):  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(f"bench_{name}", HERE / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    spec.loader.exec_module(module)
    return module


def main(argv: list[str]) -> int:
    wanted = argv or [n for n in ORDER if (HERE / f"{n}.py").exists()]
    failed = []
    for name in wanted:
        print(f"\n=== benchmarks/{name}.py ===", flush=True)
        t0 = time.perf_counter()
        argv, sys.argv = sys.argv, [str(HERE / f"{name}.py")]  # each runs on its defaults
        try:
            _load(name).main()
        except Exception as exc:  # keep going: one broken benchmark must not hide the others
            failed.append(name)
            print(f"benchmark {name} failed: {type(exc).__name__}: {exc}", flush=True)
        finally:
            sys.argv = argv
        print(f"--- {name}: {time.perf_counter() - t0:.1f} s", flush=True)
    if failed:
        print(f"\nfailed benchmarks: {', '.join(failed)}")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
