"""The exported loops: an independent python-control rebuild from the matrices in control_design.json."""

import json
import math
import warnings

import control
import numpy as np
import pytest

from mhrtrajopt.control import system_from_dict, system_to_dict

pytestmark = pytest.mark.slow  # the design run of the session fixture


def _rebuild(data: dict) -> control.StateSpace:
    """Only numpy and python-control: no toolbox code."""
    n = data["nstates"]
    A = np.array(data["A"], dtype=float).reshape(n, n)
    B = np.array(data["B"], dtype=float).reshape(n, -1)
    C = np.array(data["C"], dtype=float).reshape(-1, n)
    D = np.array(data["D"], dtype=float).reshape(C.shape[0], B.shape[1])
    return control.ss(A, B, C, D, data["dt"])


def test_margins_settling_and_overshoot_match_an_independent_rebuild(small_report):
    """The issue: the reported settling time, overshoot and margins match a python-control rebuild from the
    exported matrices to 1 %. The rebuild uses python-control's own margin routine on the rebuilt state space's
    frequency response over its own dense grid (50,000 points from 1e-3 rad/s to Nyquist, not the toolbox's grid)
    and step_info on its own step response. (``stability_margins`` of the state space itself goes through the
    polynomial roots of a 53-state discrete loop: relative perturbations of 1e-10 in A move its position-loop
    phase margin between 38.6 and 56.3 deg, while the frequency response moves by 2e-6 deg.)"""
    _, out = small_report
    data = json.loads((out / "control_design.json").read_text())
    for name in ("attitude", "position"):
        loop = data["loops"][name]
        reported = loop["discrete"]["metrics"]
        L = _rebuild(loop["matrices"]["loop"])
        T = _rebuild(loop["matrices"]["closed"])
        assert L.dt == pytest.approx(1e-3) and loop["delays_inside_matrices"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            w_dense = np.geomspace(1e-3, math.pi / L.dt * 0.999, 50_000)
            gm, pm, _, wpc, wgc, _ = control.stability_margins(control.frd(L, w_dense))
            horizon = 3 * data["spec"][name]["settling_time_s"]
            t = np.arange(0.0, horizon + 0.5e-3, 1e-3)
            resp = control.step_response(T, T=t)
            info = control.step_info(np.ravel(resp.outputs), T=resp.time, SettlingTimeThreshold=0.02)
        assert pm == pytest.approx(reported["phase_margin_deg"], rel=0.01), name
        assert 20 * math.log10(gm) == pytest.approx(reported["gain_margin_db"], rel=0.01), name
        assert wgc == pytest.approx(reported["crossover_rad_s"], rel=0.01), name
        assert info["SettlingTime"] == pytest.approx(reported["settling_time_s"], rel=0.01), name
        assert info["Overshoot"] == pytest.approx(reported["overshoot_pct"], rel=0.01, abs=1e-6), name
        # every closed-loop pole inside the unit circle, as reported
        assert np.max(np.abs(T.poles())) == pytest.approx(reported["pole_radius_max"], rel=1e-9)
        # the sensitivity peak and the bandwidth from the rebuilt systems
        w = np.geomspace(data["spec"][name]["crossover_min_rad_s"] / 50, math.pi / 1e-3 * 0.999, 4000)
        S = _rebuild(loop["matrices"]["sensitivity"])
        Ms = np.max(np.abs(S(np.exp(1j * w * 1e-3))))
        assert Ms == pytest.approx(loop["indicators"]["sensitivity_peak"], rel=0.01), name
        mag = np.abs(T(np.exp(1j * w * 1e-3)))
        bw = w[np.argmax(mag < mag[0] / math.sqrt(2))]
        assert bw == pytest.approx(loop["indicators"]["bandwidth_rad_s"], rel=0.01), name


def test_the_api_gives_the_same_python_control_objects(small_report):
    report, out = small_report
    data = json.loads((out / "control_design.json").read_text())
    systems = report.systems()
    for name in ("attitude", "position"):
        for key in ("plant", "loop", "closed", "sensitivity"):
            sys = systems[name][key]
            assert isinstance(sys, control.StateSpace)
            assert system_to_dict(sys) == data["loops"][name]["matrices"][key]
            back = system_from_dict(system_to_dict(sys))
            np.testing.assert_array_equal(back.A, sys.A)
        assert data["loops"][name]["delays_s"]["hold"] == pytest.approx(0.5e-3)
