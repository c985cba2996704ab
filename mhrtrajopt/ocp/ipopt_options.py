"""IPOPT options a user gives (``[solver.ipopt]`` of a problem file), checked by IPOPT itself before any build."""

from __future__ import annotations

import functools
import json
import re
import subprocess
import sys
from typing import Any

import casadi as ca

from mhrtrajopt.errors import InvalidInput

__all__ = ["check_ipopt_options", "linear_solver_problem"]


def check_ipopt_options(options: dict[str, Any], *, source: str = "solver.ipopt") -> None:
    """Raise :class:`~mhrtrajopt.errors.InvalidInput` with IPOPT's message if an option is unknown or mistyped.

    The options are checked on a one-variable problem (a few milliseconds).

    Parameters
    ----------
    options : dict of str to Any
        IPOPT options without the ``ipopt.`` prefix (nothing is checked when empty).
    source : str, optional
        How the caller names the options, for messages.

    Raises
    ------
    InvalidInput
        IPOPT refuses an option (unknown, wrong type, or a linear solver this build does not have).
    """
    if not options:
        return
    x = ca.SX.sym("x")
    opts = {f"ipopt.{k}": v for k, v in options.items()}
    opts.update({"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
    try:
        solver = ca.nlpsol("check_options", "ipopt", {"x": x, "f": x**2}, opts)
        solver(x0=1.0)
        status = solver.stats().get("return_status")
    except RuntimeError as err:
        lines = str(err).strip().splitlines() or [str(err)]
        reason = re.sub(r"^.*?\.cpp:\d+:\s*", "", lines[-1]).strip()
        raise InvalidInput(f"{source} = {options!r}: IPOPT refuses it: {reason}") from None
    if status == "Invalid_Option":
        raise InvalidInput(f"{source} = {options!r}: IPOPT refuses it (Invalid_Option: e.g. a linear solver "
                           "this IPOPT build does not have; HSL solvers need the HSL library)")


#: a one-variable IPOPT solve with the given options, in a child process: prints IPOPT's return status
_PROBE = """
import json, sys
import casadi as ca
x = ca.SX.sym("x")
opts = {"ipopt." + k: v for k, v in json.loads(sys.argv[1]).items()}
opts.update({"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
try:
    solver = ca.nlpsol("probe", "ipopt", {"x": x, "f": x**2}, opts)
    solver(x0=1.0)
    print(solver.stats().get("return_status"))
except RuntimeError as err:
    print("error: " + (str(err).strip().splitlines() or [""])[-1])
"""


def linear_solver_problem(name: str, options: dict[str, Any] | None = None) -> str | None:
    """Why IPOPT cannot use the linear solver ``name`` with ``options`` here, or None when it can.

    The check solves a one-variable problem in a child process (about half a second): loading a linear
    solver IPOPT cannot use may leave IPOPT broken in the process that tried (measured: a failed ``ma97``
    crashes the interpreter at its next IPOPT call or at exit), so it is never tried in this one.

    Parameters
    ----------
    name : str
        IPOPT's ``linear_solver`` value.
    options : dict of str to Any, optional
        Further IPOPT options (without the ``ipopt.`` prefix), e.g. ``hsllib`` with the HSL library's path.

    Returns
    -------
    str or None
    """
    return _probe(json.dumps({**(options or {}), "linear_solver": name}, sort_keys=True))


@functools.lru_cache(maxsize=32)
def _probe(options_json: str) -> str | None:
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE, options_json], capture_output=True, text=True,
                             timeout=120)
    except (OSError, subprocess.SubprocessError) as err:
        return f"the check could not run ({err})"
    if out.returncode != 0:
        return f"IPOPT crashed trying it (exit status {out.returncode})"
    status = (out.stdout.strip().splitlines() or [""])[-1]
    if status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        return None
    if status.startswith("error: "):
        return "IPOPT refuses it: " + re.sub(r"^.*?\.cpp:\d+:\s*", "", status[len("error: "):]).strip()
    return f"IPOPT returned {status}"
