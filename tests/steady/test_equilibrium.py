"""Fixed points of the apex map: brackets that survive failed trial hops; the paper's high-hop equilibria."""

import math

import numpy as np
import pytest

from mhrtrajopt.steady.apex import _RTOL
from mhrtrajopt.steady.equilibrium import _root, _scan
from mhrtrajopt.studies.map_cases import EQUILIBRIUM_OPTIONS
from mhrtrajopt.studies.maps import equilibrium_map
from mhrtrajopt.steady.steady_state import equilibrium_height
from mhrtrajopt.model import R1, R2


def _fake_map(h_star: float, fail: tuple[float, float]):
    """log(delta_rd) of a map with a stable fixed point at h_star; hops 'fail' (nan) on the interval fail."""
    calls = []

    def g(h: float) -> float:
        calls.append(h)
        if fail[0] <= h <= fail[1]:
            return math.nan
        return -0.5 * math.log(h / h_star)

    return g, calls


def test_a_failed_region_next_to_the_fixed_point_keeps_its_bracket():
    # the fixed point at 14 m, hops fail from 15 to 30 m: the grid point above 14 m lands in the failures,
    # which used to leave the fixed point without a bracket
    g, _ = _fake_map(14.0, (15.0, 30.0))
    pts = _scan(g, 0.05, 40.0)
    assert all(not math.isnan(v) for _, v in pts)
    brackets = [(a, b) for (a, va), (b, vb) in zip(pts, pts[1:]) if (va > 0) != (vb > 0)]
    assert len(brackets) == 1 and brackets[0][0] < 14.0 < brackets[0][1]
    assert _root(g, *brackets[0]) == pytest.approx(14.0, rel=2 * _RTOL)  # the finder's tolerance


def test_the_root_finder_steps_around_failed_probes_and_gives_up_only_when_all_fail():
    g, calls = _fake_map(14.0, (16.0, 18.5))  # Brent's first steps land in the failures
    assert _root(g, 10.0, 30.0) == pytest.approx(14.0, rel=2 * _RTOL)
    g_bad, _ = _fake_map(14.0, (10.5, 29.5))  # everything inside the bracket fails
    assert _root(g_bad, 10.0, 30.0) is None


@pytest.mark.slow
def test_r1_c1_at_99_percent_holds_the_papers_high_hop():
    # the paper: 30.7 m at alpha_r* = 99 %, TWR_cyc 83.7 % (ideal motors, default damping). The linear band law
    # made this hop end in a foot unloading; the tension-only band gives about 32.2 m at 83.4 %
    robot = R1.replace(tau_motor=0.0)
    eq = equilibrium_height(robot, "C1", 0.99, options=EQUILIBRIUM_OPTIONS)
    assert eq.stable
    assert abs(eq.height - 30.7) <= 0.10 * 30.7
    assert abs(eq.twr_cyc - 0.837) <= 0.02
    # the stroke of that hop is above the toolbox's default 0.30 m limit (an assumption, not the paper's):
    # the equilibrium options record it instead of ending the hop
    assert max(eq.hop.phase("stance").r) > R1.r_max
    assert "stroke_limit" in {v.kind for v in eq.hop.violations}
    assert abs(eq.hop.ledger.residual) < 1e-6


@pytest.mark.slow
def test_the_fig2a_curve_has_no_failed_point_from_50_to_99_percent():
    alpha = [0.5, 0.7, 0.9, 0.95, 0.99]
    m = equilibrium_map(["R1", "R2"], alpha, ideal_motors=True, workers=1, progress=False)
    rows = m.sweep.records
    statuses = [r.status.value for r in rows]
    assert statuses == ["ok"] * (2 * len(alpha)), statuses
    heights = np.array([r.outputs["height"] for r in rows]).reshape(2, len(alpha))
    assert np.all(np.diff(heights, axis=1) > 0)  # more thrust, a higher equilibrium
