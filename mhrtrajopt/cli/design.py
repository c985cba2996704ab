"""``mhrtrajopt design``: leg buckling, touchdown loads and energy storage of a robot."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run"]


def register(sub) -> argparse.ArgumentParser:
    """Add the ``design`` command to the ``mhrtrajopt`` subparsers; returns its parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the ``mhrtrajopt`` parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    p = sub.add_parser(
        "design", help="leg buckling, touchdown loads and energy storage of a robot (paper's Robot Design)",
        description="Design numbers of a robot: Euler buckling of the leg tube and its scaling table (R_CBF, "
                    "R_m, equal-mass trade), touchdown speed with drag, peak leg load and buckling safety factor "
                    "over drop height up to terminal velocity, band energy over stroke with the design strain, "
                    "the stroke and energy the model reaches per hop height (passive drops in the simulator) and "
                    "specific energies of band, steel spring and robot. Prints them and writes design.json, "
                    "design_strokes.csv, design_scaling.csv, design.md and PNG figures into --out. "
                    "All options are SI (m, Pa).")
    p.add_argument("--robot", default="R1", help="preset R1|R2 or a robot .toml file (default R1)")
    p.add_argument("--out", type=Path, default=Path("out/design"), help="output folder (default out/design)")
    p.add_argument("--tube-od", type=float, default=None, metavar="M",
                   help="leg tube outer diameter [m] (default 0.016, the paper's tube)")
    p.add_argument("--tube-wall", type=float, default=None, metavar="M",
                   help="leg tube wall thickness [m], 0 < wall < OD/2 (default 0.001)")
    p.add_argument("--tube-length", type=float, default=None, metavar="M",
                   help="unsupported leg tube length [m] (default 0.368)")
    p.add_argument("--youngs-modulus", type=float, default=None, metavar="PA",
                   help="axial Young's modulus of the tube [Pa] (default 150e9)")
    p.add_argument("--length-factor", type=float, default=None, metavar="K",
                   help="Euler effective-length factor [-] (default 2: fixed-free)")
    p.add_argument("--tube-density", type=float, default=None, metavar="KG_M3",
                   help="tube material density [kg/m^3] (default 1560, a CFRP estimate)")
    p.add_argument("--foot-compression", type=float, default=0.005, metavar="M",
                   help="peak compression of the foot contact at touchdown [m] (default 0.005)")
    p.add_argument("--band-rest-length", type=float, default=None, metavar="M",
                   help="unstretched band length for strains [m] (default: design strain 2.1 at r_max)")
    p.add_argument("--hop-heights", type=float, nargs="+", default=None, metavar="M",
                   help="hop heights of the passive-drop stroke table [m] (default 0.5 1 2 3 4 6 8 12 16 20 30.7)")
    return p


_TUBE_OPTIONS = {"tube_od": "outer_diameter", "tube_wall": "wall_thickness", "tube_length": "length",
                 "youngs_modulus": "youngs_modulus", "length_factor": "length_factor", "tube_density": "density"}


def run(args: argparse.Namespace) -> int:
    """Run ``mhrtrajopt design`` with the parsed ``args``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (see :mod:`mhrtrajopt.cli`).
    """
    from mhrtrajopt.design.sizing import DEFAULT_HOP_HEIGHTS, design_analysis
    from mhrtrajopt.design.leg import LegTube
    from mhrtrajopt.errors import InvalidInput
    from mhrtrajopt.io import check_output_dir

    check_output_dir(args.out, "--out")  # before the passive-drop simulations
    try:
        tube = LegTube(**{field: getattr(args, opt) for opt, field in _TUBE_OPTIONS.items()
                          if getattr(args, opt) is not None})
    except (TypeError, ValueError) as err:  # name the option the field came from
        text = str(err)
        option = next((f"--{opt.replace('_', '-')}" for opt, field in _TUBE_OPTIONS.items()
                       if text.startswith(f"{field} ")), None)
        raise InvalidInput(f"{option}: {text}" if option else text) from None
    report = design_analysis(args.robot, tube=tube, foot_compression=args.foot_compression,
                             band_rest_length=args.band_rest_length,
                             hop_heights=tuple(args.hop_heights) if args.hop_heights else DEFAULT_HOP_HEIGHTS)
    print(report.summary())
    for path in report.save(args.out).values():
        print(f"wrote {path}")
    return 0
