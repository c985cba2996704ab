"""The hop-level apex-height loop: its law on a known hop map, its table, and the simulator."""

import numpy as np
import pytest

from mhrtrajopt.control import (
    ApexLoopDesign,
    ApexPoint,
    C1Knob,
    CascadeGains,
    HopTable,
    PDGains,
    command_schedule,
    default_spec,
    design_apex_loop,
    run_closed_loop,
)
from mhrtrajopt.control.apex import RegulatorState
from mhrtrajopt.control.spec import RegulationSpec
from mhrtrajopt.model import R1

GAINS = CascadeGains(PDGains(4.2916, 0.6414), PDGains(0.262, 0.3159))


def _linear_design(a=0.6, b=2.0, nominal=0.5, pole=0.3, integral=True, heights=(1.0, 2.0)):
    """A loop on the known map h+ = r + a (h - r) + b (u - u*(r)), tabulated exactly (u* the same at every r)."""
    knob = C1Knob(kind=C1Knob.for_robot(R1).kind, name="u", unit="-", lower=-5.0, upper=5.0, weight=1.0)
    H = np.linspace(0.2, 4.0, 39)
    U = np.linspace(-5.0, 5.0, 201)
    tables = {}
    for r in heights:
        nxt = np.array([[r + a * (h - r) + b * (u - nominal) for u in U] for h in H])
        tables[r] = HopTable(heights=H, knobs=np.tile(U, (H.size, 1)), next_heights=nxt)
    points = tuple(ApexPoint(height=r, nominal=nominal, a=a, b=b, electrical_energy=1.0, twr_cyc=0.3) for r in heights)
    return ApexLoopDesign(knob=knob, points=points, pole=pole, bias_gain=(1 - pole) if integral else 0.0,
                          tables=tables), a, b, nominal


def _fly(design, a, b, nominal, commands, hops, bias=0.0, start=1.0):
    """The loop against the true map with an unknown offset ``bias`` per hop."""
    h, state, out = start, RegulatorState(), []
    for k in range(hops):
        r = commands(k)
        u, state = design.step(state, h, r)
        h = r + a * (h - r) + b * (u - nominal) + bias
        out.append(h)
    return np.array(out), state


def test_the_error_shrinks_by_the_pole_and_the_bias_estimate_converges():
    design, a, b, u0 = _linear_design(pole=0.3)
    h, state = _fly(design, a, b, u0, lambda k: 1.0, 40, bias=-0.05)
    assert abs(h[-1] - 1.0) < 1e-6  # integral action: the unknown 5 cm loss per hop is removed
    assert state.bias == pytest.approx(-0.05, abs=1e-6)
    # without a bias the error shrinks by the pole every hop
    e, _ = _fly(design, a, b, u0, lambda k: 1.0, 5, start=1.2)
    np.testing.assert_allclose(e - 1.0, 0.2 * 0.3 ** np.arange(1, 6), rtol=1e-9)
    # without integral action the bias stays as a steady error
    no_i, a, b, u0 = _linear_design(integral=False)
    h, _ = _fly(no_i, a, b, u0, lambda k: 1.0, 40, bias=-0.05)
    assert h[-1] == pytest.approx(1.0 - 0.05 / (1 - 0.3), abs=1e-9)


def test_a_command_step_is_followed_monotonically_without_overshoot():
    design, a, b, u0 = _linear_design(pole=0.3)
    h, _ = _fly(design, a, b, u0, command_schedule((1.0, 2.0, 1.0), 8), 24, bias=-0.03)
    up, down = h[8:16], h[16:24]
    assert np.all(np.diff(up[:5]) > 0) and up.max() <= 2.0 + 1e-9  # the observer is not kicked by the step
    assert np.all(np.diff(down[:5]) < 0) and down.min() >= 1.0 - 1e-9
    assert abs(up[3] / 2.0 - 1.0) < 0.05 and abs(down[3] - 1.0) < 0.05  # inside 5 % by the 4th hop


def test_the_table_inverts_its_own_prediction_and_refuses_unknown_commands():
    design, *_ = _linear_design()
    table = design.tables[2.0]
    for h, target in ((1.0, 1.7), (2.3, 2.0), (0.5, 1.2)):
        u = table.knob_for(h, target)
        assert table.predict(h, u) == pytest.approx(target, abs=1e-9)
    with pytest.raises(ValueError, match="apex command 1.5 m is not a design point of the apex loop"):
        design.point(1.5)
    off = ApexLoopDesign(knob=design.knob, points=design.points, pole=0.3, bias_gain=0.7, enabled=False)
    assert off.step(RegulatorState(), 0.7, 1.0)[0] == 0.5  # disabled: the nominal knob, whatever the apex


@pytest.mark.slow
def test_the_apex_loop_holds_the_commanded_height_in_the_simulator():
    """C1 under disturbances and sensor noise: the paper's fixed feed-forward sinks (the corrections cost energy
    the feed-forward does not budget), the apex loop holds the command."""
    spec = default_spec()
    on = design_apex_loop(R1, C1Knob.for_robot(R1), [1.0], spec.regulation)
    off = design_apex_loop(R1, C1Knob.for_robot(R1), [1.0], RegulationSpec(enabled=False))
    assert 0.0 < on.point(1.0).a < 1.0 and on.point(1.0).b > 0
    held = run_closed_loop(R1, GAINS, spec, apex_loop=on, hops=12, seed=2)
    fixed = run_closed_loop(R1, GAINS, spec, apex_loop=off, hops=12, seed=2)
    assert held.failure is None and fixed.failure is None
    assert abs(np.mean(held.apex_ratios) - 1.0) < 0.03
    assert np.mean(fixed.apex_ratios) < np.mean(held.apex_ratios) - 0.02
    assert np.all(fixed.knobs == on.point(1.0).nominal) and np.std(held.knobs) > 0
