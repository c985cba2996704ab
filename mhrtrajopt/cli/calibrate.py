"""``mhrtrajopt calibrate``: least-squares fit of the unpublished robot parameters to the paper's experiments."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``calibrate`` command to the ``mhrtrajopt`` subparsers; returns its parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``mhrtrajopt`` parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    p = sub.add_parser(
        "calibrate", help="fit b_stance, tau_motor and k_drag to the paper's experiment table",
        description="Fit the unpublished parameters of R1/R2 by least squares to the paper's constant-height "
                    "experiments and passive height-ratio band; write <robot>_residuals.csv, "
                    "<robot>_calibration.md/.json and README.md into --out and <robot>_calibrated.toml into "
                    "--robots-dir. A fit that does not converge within --max-nfev writes its report (status "
                    "not_converged) but no robot file, and the exit status is 1.")
    p.add_argument("--robot", choices=("R1", "R2", "both"), default="both", help="robot to calibrate (default both)")
    p.add_argument("--out", type=Path, default=Path("results/calibration"), help="results folder")
    p.add_argument("--robots-dir", type=Path, default=Path("problems/robots"),
                   help="folder for the calibrated robot files (default problems/robots)")
    p.add_argument("--max-nfev", type=int, default=40, help="optimizer evaluation limit per robot (default 40)")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt calibrate`` with the parsed ``args``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (see :mod:`mhrtrajopt.cli`).
    """
    from mhrtrajopt.studies.calibration_run import run_calibration
    from mhrtrajopt.io import check_output_dir

    if args.max_nfev < 1:
        raise ValueError(f"--max-nfev = {args.max_nfev} is not allowed: it must be >= 1")
    check_output_dir(args.out, "--out")  # both folders before the fit
    check_output_dir(args.robots_dir, "--robots-dir")
    robots = ("R1", "R2") if args.robot == "both" else (args.robot,)
    results = run_calibration(robots, out=args.out, robots_dir=args.robots_dir, max_nfev=args.max_nfev)
    for res in results:
        fitted = ", ".join(f"{p} = {res.values[p]:.4g} +- {res.sigma[p]:.2g}" for p in res.parameters)
        if not res.converged:
            print(f"{res.robot_name}: NOT CONVERGED: {res.stop_reason()} Last iterate: {fitted}; "
                  f"no calibrated robot written")
            continue
        print(f"{res.robot_name}: {fitted}; {res.n_matched}/{res.n_rows} rows within 2 sd; "
              f"cost {res.cost_start:.4g} -> {res.cost_final:.4g}; {res.runtime:.0f} s")
    calibrated = [r for r in results if r.converged]
    robots_note = (f" and {len(calibrated)} robot file(s) to {args.robots_dir}" if calibrated else
                   "; no robot file written")
    print(f"wrote the reports to {args.out}{robots_note}")
    failed = [r.robot_name for r in results if not r.converged]
    if failed:
        print(f"status: not_converged ({', '.join(failed)})")
        return 1
    return 0
