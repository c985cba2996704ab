"""``mhrtrajopt map``: design maps (equilibrium, critical TWR) as parallel, cached sweeps."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``map`` command to the ``mhrtrajopt`` subparsers; returns its parser."""
    from mhrtrajopt.analysis.maps import MAP_KINDS

    kinds = "; ".join(f"{name}: {spec.help}" for name, spec in MAP_KINDS.items())
    grids = "; ".join(f"{name}: {spec.grid_help}" for name, spec in MAP_KINDS.items())
    p = sub.add_parser("map", help="design maps over many cases (equilibrium, critical TWR)",
                       description=("Run a design map as a parallel sweep with an on-disk cache and write "
                                    "<kind>.csv (one row per case), <kind>.json (inputs) and <kind>.png. "
                                    + kinds).replace("%", "%%"))
    p.add_argument("kind", choices=list(MAP_KINDS), help="map kind")
    p.add_argument("--robot", action="append", metavar="ROBOT",
                   help="preset R1|R2 or a robot .toml file; repeat for several (default: R1 R2 for "
                        "equilibrium, R1 for critical)")
    p.add_argument("--grid", metavar="GRID", help=grids.replace("%", "%%"))
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: all CPUs; 1: serial)")
    p.add_argument("--out", type=Path, default=Path("out/map"), help="output folder (default out/map)")
    p.add_argument("--cache", type=Path, metavar="DIR",
                   help="per-case cache folder (default OUT/cache); a re-run recomputes only missing cases")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the per-case cache")
    p.add_argument("--ideal-motors", action="store_true", help="motor lag 0 for every robot (the paper's model)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt map`` with the parsed ``args``; returns the exit status."""
    from mhrtrajopt.analysis.maps import run_map

    cache = None if args.no_cache else (args.cache if args.cache is not None else args.out / "cache")
    result, paths = run_map(args.kind, robots=args.robot, grid=args.grid, ideal_motors=args.ideal_motors,
                            out_dir=args.out, workers=args.workers, cache_dir=cache, progress=not args.no_progress)
    print(result.summary())
    for path in paths.values():
        print(f"wrote {path}")
    return 0
