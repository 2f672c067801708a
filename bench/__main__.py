"""Run every benchmark in this folder, or those named: ``python -m bench [name ...]``.

Each benchmark records its figures and targets (bench/results.py); they are merged into
bench/results.json. The exit status is non-zero when a benchmark fails or misses a target.
Regenerate README's table from the file afterwards with ``python -m bench.readme``.
"""

from __future__ import annotations

import importlib
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from bench import results


def main(argv: list[str], run: Callable[[str], None] | None = None, out: Path | None = None) -> int:
    """Run the named benchmarks (all without names); ``run`` and ``out`` are for tests."""
    here = Path(__file__).parent
    names = sorted(p.stem for p in here.glob("bench_*.py"))
    wanted = [n if n.startswith("bench_") else f"bench_{n}" for n in argv] or names
    failed: list[str] = []
    for name in wanted:
        if name not in names:
            print(f"unknown benchmark {name!r}; have: {', '.join(names)}", file=sys.stderr)
            return 2
    run = run or (lambda name: importlib.import_module(f"bench.{name}").main())
    for name in wanted:
        print(f"\n=== {name} ===", flush=True)
        t0 = time.perf_counter()
        try:
            run(name)
        except Exception:  # a failing benchmark must not hide the others; it fails the run
            failed.append(name)
            traceback.print_exc()
        print(f"({name}: {time.perf_counter() - t0:.1f} s wall)", flush=True)
    recs = [results.recorder(n) for n in wanted if n not in failed]
    results.save([r for r in recs if r.figures], out or results.RESULTS)
    missed = [f"{r.bench}:{f.key}" for r in recs for f in r.missed]
    print(f"\nwrote {out or results.RESULTS}")
    if failed:
        print(f"FAILED benchmarks: {', '.join(failed)}", file=sys.stderr)
    if missed:
        print(f"MISSED targets: {', '.join(missed)}", file=sys.stderr)
    return 1 if failed or missed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
