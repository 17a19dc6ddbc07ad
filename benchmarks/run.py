"""Run the benchmark suite: kinedyn and its anchors side by side, one process.

    python benchmarks/run.py [--quick] [--only AREA ...] [--json FILE]

Each ``bench_<area>.py`` module exposes ``run(quick) -> list[dict]``. Rows with ``kinedyn_us``
and ``anchor_us`` print the ratio kinedyn / anchor (below 1: kinedyn is faster); other rows
print their own columns.

Areas run only when named with ``--only`` (``EXTRA``): ``versions``, every batched function
now against 0.1.0's, alternately in two worker processes (``bench_versions.py``: a
``git worktree`` of 0.1.0, so it needs the repository's history, and two warm-ups with empty
caches: 20 s idle, about a minute under load).
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
AREAS = ("kinematics", "dynamics", "derivatives", "ik", "ik_analytic", "symbolic", "certify",
         "simulation", "coldstart")
EXTRA = ("versions",)  # not in the default run: needs git history, up to a minute


def print_table(rows: list[dict]) -> None:
    timed = [r for r in rows if "kinedyn_us" in r]
    other = [r for r in rows if "kinedyn_us" not in r]
    if timed:
        # Columns as wide as their longest cell. A second anchor (the Python loop over
        # Pinocchio beside its parallel batch) gets two more, printed only when some row
        # has one.
        w = {k: max(len(h), *(len(str(r[k])) for r in timed))
             for k, h in (("robot", "robot"), ("algorithm", "algorithm"), ("mode", "mode"),
                          ("anchor", "anchor"))}
        second = any("loop_us" in r for r in timed)
        print(f"{'robot':<{w['robot']}} {'algorithm':<{w['algorithm']}} "
              f"{'mode':<{w['mode']}} {'kinedyn [us]':>12} {'anchor':<{w['anchor']}} "
              f"{'anchor [us]':>11} {'ratio':>7}"
              + (f" {'pin loop [us]':>13} {'ratio':>7}" if second else ""))
        for r in timed:
            a = "-" if r["anchor_us"] is None else f"{r['anchor_us']:.3f}"
            ratio = "-" if r["ratio"] is None else f"{r['ratio']:.2f}"
            loop = (f" {r['loop_us']:>13.3f} {r['loop_ratio']:>7.2f}" if "loop_us" in r
                    else "")
            print(f"{r['robot']:<{w['robot']}} {r['algorithm']:<{w['algorithm']}} "
                  f"{r['mode']:<{w['mode']}} {r['kinedyn_us']:>12.3f} "
                  f"{r['anchor']:<{w['anchor']}} {a:>11} {ratio:>7}{loop}")
    if other:
        keys = list(dict.fromkeys(k for r in other for k in r))
        cells = [[f"{r.get(k, ''):.4g}" if isinstance(r.get(k), float) else str(r.get(k, ""))
                  for k in keys] for r in other]
        # Text left-aligned, numbers right-aligned, each column as wide as its cells.
        left = [all(not isinstance(r.get(k), (int, float)) for r in other) for k in keys]
        w = [max(len(k), *(len(c[j]) for c in cells)) for j, k in enumerate(keys)]
        for line in [keys] + cells:
            print("  ".join(f"{c:<{w[j]}}" if left[j] else f"{c:>{w[j]}}"
                            for j, c in enumerate(line)).rstrip())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="smaller batches and samples")
    p.add_argument("--only", nargs="+", choices=AREAS + EXTRA,
                   help=f"areas to run (default all but {', '.join(EXTRA)})")
    p.add_argument("--json", help="write all rows to this JSON file")
    p.add_argument("--skip-missing", action="store_true",
                   help="skip an area whose anchor is not installed (default: fail)")
    args = p.parse_args(argv)
    sys.path.insert(0, str(HERE.parent))
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    everything = {}
    missing = []
    for area in args.only or AREAS:
        print(f"\n[{area}]")
        try:
            mod = importlib.import_module(f"benchmarks.bench_{area}")
            rows = mod.run(quick=args.quick)
        except ModuleNotFoundError as exc:
            # Without its anchor a benchmark compares nothing: say so loudly.
            print(f"  not run: {exc} (install the extra: pip install -e '.[bench]')")
            missing.append(area)
            continue
        print_table(rows)
        everything[area] = rows
    if args.json:
        Path(args.json).write_text(json.dumps(everything, indent=2))
    if missing and not args.skip_missing:
        print(f"\nfailed: no anchor for {', '.join(missing)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
