"""python scripts/labworld OUT --case LABEL [--runs 6] [--seed 0] [--sensor]"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    import labworld
else:
    import labworld


def main(argv=None) -> int:
    labels = [row[0] for row in labworld.CASES]
    ap = argparse.ArgumentParser(
        prog="labworld", description="write another lab's run set"
    )
    ap.add_argument("out", type=Path, help="output directory (new or empty)")
    ap.add_argument("--case", required=True, choices=labels)
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sensor", choices=["ur5e", "quiet"], default="ur5e")
    ap.add_argument(
        "--scale", type=float, default=1.0, help="effect magnitude factor"
    )
    args = ap.parse_args(argv)
    _, truth, spec = labworld.case(args.case)
    if args.scale != 1.0:
        spec = labworld.scaled(spec, args.scale)
    paths = labworld.make_set(
        args.out, spec, runs=args.runs, seed=args.seed, sensor=args.sensor
    )
    print(f"{args.case} (truth {truth}): {len(paths)} runs in {args.out}")
    for p in paths:
        print(f"  {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
