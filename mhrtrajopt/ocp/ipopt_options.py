"""IPOPT options a user gives (``[solver.ipopt]`` of a problem file), checked by IPOPT itself before any build."""

from __future__ import annotations

import re
from typing import Any

import casadi as ca

from mhrtrajopt.errors import InvalidInput

__all__ = ["check_ipopt_options"]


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
