"""Test-suite settings and shared fixtures.

Property tests draw the same examples on every run (a CI run is reproducible).
The optimum most tests start from (R1, periodic, 1 m, the default problem) is
solved once per session: an :class:`~mhrtrajopt.ocp.solution.OCPSolution` is
immutable, so sharing it changes nothing a test can see.
"""

import pytest
from hypothesis import settings

settings.register_profile("reproducible", derandomize=True, print_blob=True)
settings.load_profile("reproducible")


@pytest.fixture(scope="session")
def r1_periodic_1m():
    """The verified optimum of ``HopProblem(kind="periodic", robot=R1, height=1.0)`` (solved once per session)."""
    from mhrtrajopt.model import R1
    from mhrtrajopt.ocp import HopProblem, solve

    return solve(HopProblem(kind="periodic", robot=R1, height=1.0))
