"""The ``rotflow`` command line.

``main(argv=None) -> int`` is the console script's entry point and is called directly by the tests.
Exit codes: 0 success, 2 bad input (one line on stderr naming the file and the problem).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from . import __version__

__all__ = ["main"]


class InputError(Exception):
    """A problem with the user's input, reported as one line and exit code 2."""


def _comparison_rows(pair_points0, pair_points1, faces, times):
    from .interpolate import flow_between
    from .metrics import summarize

    rows = {}
    for method in ("rotational", "straight"):
        flow = flow_between(pair_points0, pair_points1, faces=faces, method=method)
        rows[method] = summarize(flow, times, faces=faces)
    return rows


def format_table(results: dict) -> str:
    """A plain-text table: one line per (example, method)."""
    head = f"{'example':18s} {'method':11s} {'max FA':>8s} {'FA excess':>9s} {'size dev':>8s} {'folds':>6s} {'closest':>8s}"
    lines = [head, "-" * len(head)]
    for name, rows in results.items():
        for method, r in rows.items():
            lines.append(
                f"{name:18s} {method:11s} {r['max_fa']:8.4f} {r['fa_excess']:9.4f} {r['size_dev']:8.4f} "
                f"{r['folds']:6d} {r['closest']:8.3f}"
            )
    return "\n".join(lines)


def cmd_demo(args) -> int:
    from .examples import example_pairs

    times = np.linspace(0.0, 1.0, 41)
    results = {}
    for pair in example_pairs():
        results[pair.name] = _comparison_rows(pair.points0, pair.points1, pair.faces, times)
    if not args.quiet:
        print("rotational flow vs straight line on built-in shapes (41 times in [0, 1])")
        print("max FA: max_t FA of S[0] -> S[t] (0 = shape kept); size dev: area/volume off its linear")
        print("trend; folds: elements that flip; closest: nearest vertex pair vs at the ends")
        print(format_table(results))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rotflow",
        description="Interpolate between corresponding shapes along rotational flows (arcs in 2D, helices in 3D).",
    )
    parser.add_argument("--version", action="version", version=f"rotflow {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser(
        "demo",
        help="run the rotational flow and the straight line on built-in shapes and compare them",
        description="Run rotational flows and the straight-line baseline on built-in example shapes "
        "(2D similar contours, bent ellipses, a congruent 3D pair turned by 160 degrees, bent surfaces) and "
        "print a table of shape metrics.",
    )
    demo.add_argument("-q", "--quiet", action="store_true", help="print nothing")
    demo.set_defaults(func=cmd_demo)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except InputError as exc:
        print(f"rotflow: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
