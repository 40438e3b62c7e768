#!/usr/bin/env python3
"""Line plots for wbhold experiment reports (called by `wbhold experiment ...`).

    plot.py --csv FILE --out FILE.png --x COL --y COL [--y COL ...] [--group COL]
            [--title T] [--xlabel L] [--ylabel L] [--equal] [--style-by-y]

One line per (group value, y column). Runs in the project venv (.deps/venv, made by
scripts/setup.py), which has matplotlib.
"""
import argparse
import csv
import sys
from collections import OrderedDict


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--csv", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--x", required=True)
    ap.add_argument("--y", action="append", required=True)
    ap.add_argument("--group")
    ap.add_argument("--title", default="")
    ap.add_argument("--xlabel")
    ap.add_argument("--ylabel")
    ap.add_argument("--equal", action="store_true", help="equal axis scales (paths)")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(args.csv, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        print(f"plot.py: {args.csv} has no rows", file=sys.stderr)
        return 1
    for col in [args.x] + args.y + ([args.group] if args.group else []):
        if col not in rows[0]:
            print(f"plot.py: {args.csv} has no column {col!r}; columns: {list(rows[0])}", file=sys.stderr)
            return 1
    groups = OrderedDict()
    for r in rows:
        groups.setdefault(r[args.group] if args.group else "", []).append(r)
    fig, ax = plt.subplots(figsize=(7, 5), dpi=120)
    styles = ["-", "--", ":", "-."]
    for gname, grows in groups.items():
        xs = [float(r[args.x]) for r in grows]
        for k, ycol in enumerate(args.y):
            ys = [float(r[ycol]) for r in grows]
            label = " ".join(s for s in (gname, ycol if len(args.y) > 1 else "") if s)
            ax.plot(xs, ys, styles[k % len(styles)], label=label or None, linewidth=1.2)
    ax.set_title(args.title)
    ax.set_xlabel(args.xlabel or args.x)
    ax.set_ylabel(args.ylabel or ", ".join(args.y))
    if args.equal:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    if len(groups) > 1 or len(args.y) > 1:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
