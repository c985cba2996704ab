"""Impact mechanics map from the simulator's stance: the model's own consistency, the paper's point."""

import math

import numpy as np
import pytest

from mhrtrajopt.control import impact_map, stance_from_touchdown
from mhrtrajopt.model import R1


def test_energy_balance_and_symmetry():
    for angle_deg, speed in [(0.0, 4.4), (3.0, 2.0), (10.0, 6.0), (14.0, 3.0)]:
        o = stance_from_touchdown(R1, math.radians(angle_deg), speed)
        assert o.ok
        # shares of the touchdown KE: liftoff KE + dissipated + potential change = 100 % (trapezoidal
        # integration of the stance damping on 0.1 ms samples: ~1e-6)
        assert abs(o.balance_residual) < 1e-5, (angle_deg, speed)
        assert math.isclose(o.vertical + o.horizontal + o.rotational + o.lost, 1.0, rel_tol=1e-12)
    zero = stance_from_touchdown(R1, 0.0, 6.0)
    assert zero.horizontal < 1e-20 and zero.rotational < 1e-20 and zero.liftoff_angle == 0.0
    assert zero.mu_required < 1e-9


def test_friction_and_sideways_energy_grow_with_the_angle():
    outs = [stance_from_touchdown(R1, math.radians(a), 6.0) for a in (1.0, 2.0, 5.0, 10.0)]
    mus = [o.mu_required for o in outs]
    horiz = [o.horizontal for o in outs]
    lo = [o.liftoff_angle for o in outs]
    assert all(b > a for a, b in zip(mus, mus[1:]))
    assert all(b > a for a, b in zip(horiz, horiz[1:]))
    assert all(b > a for a, b in zip(lo, lo[1:]))
    # the liftoff angle exceeds the touchdown angle (the stance tips the leg further over)
    assert all(o.liftoff_angle > o.angle for o in outs)


def test_paper_reference_point_is_reproduced_qualitatively():
    # paper, Impact Mechanics: 6 m/s and 10 deg give a liftoff angle of ~45 deg and mu ~1
    # (the split 35/44/4/17 % depends on the loss model; the model's own split is reported, not asserted)
    o = stance_from_touchdown(R1, math.radians(10.0), 6.0)
    assert 35.0 < math.degrees(o.liftoff_angle) < 55.0
    assert 0.7 < o.mu_required < 1.5
    assert o.horizontal > o.vertical  # most of the energy goes sideways, as in the paper


def test_map_grid_plot_and_files(tmp_path):
    import matplotlib.pyplot as plt

    m = impact_map(R1, np.radians([0.0, 5.0]), [3.0, 6.0], tolerance=math.radians(2.0))
    assert m.field("vertical").shape == (2, 2)
    fig = m.plot()
    plt.close(fig)
    paths = m.save(tmp_path)
    assert paths["json"].exists() and paths["plot"].stat().st_size > 0
    with pytest.raises(ValueError, match="unknown field 'energy'"):
        m.field("energy")
    with pytest.raises(ValueError, match="speed"):
        stance_from_touchdown(R1, 0.0, -1.0)
