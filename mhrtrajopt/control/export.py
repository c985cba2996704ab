"""The tuned loops as python-control objects and as plain matrices.

:func:`loop_systems` gives each loop's plant, loop transfer (broken at the
plant input), reference-to-output closed loop and sensitivity
``S = 1 / (1 + L)`` as python-control ``StateSpace`` objects;
:func:`system_to_dict` writes one as ``A, B, C, D`` (lists of rows), the
sample time and the signal names, so that a user can rebuild it with
``control.ss(A, B, C, D, dt)`` without the toolbox and recheck every margin.
In the discrete models every delay (the command delay, the sensor latencies
and holds, the frame differencing) is inside the matrices as exact shifts
``z^-k``; :func:`loop_systems` lists them (``delays_s``) for reference.

:func:`loop_indicators` adds the closed-loop bandwidth (the first frequency
where ``|T(j w)|`` falls 3 dB below its static gain) and the sensitivity
peak ``M_s = max |S(j w)|`` with its frequency.
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np

from mhrtrajopt.control.loop import LoopModel, effective_delays
from mhrtrajopt.control.spec import ControlSpec, LoopSpec
from mhrtrajopt.control.tuning import CascadeDesign, _fresp, _freq_bounds, _grid

__all__ = ["system_to_dict", "system_from_dict", "loop_systems", "loop_indicators", "sensitivity"]


def system_to_dict(sys: control.StateSpace) -> dict:
    """``A, B, C, D`` (lists of rows), ``dt`` [s] (0 for continuous time) and the signal names.

    Parameters
    ----------
    sys : control.StateSpace
        The system.

    Returns
    -------
    dict
        Keys ``A``, ``B``, ``C``, ``D``, ``dt``, ``inputs``, ``outputs`` and ``nstates``.
    """
    def rows(M) -> list:
        return np.asarray(M, dtype=float).tolist()

    return {"A": rows(sys.A), "B": rows(sys.B), "C": rows(sys.C), "D": rows(sys.D),
            "dt": float(sys.dt) if sys.dt else 0.0, "inputs": list(sys.input_labels),
            "outputs": list(sys.output_labels), "nstates": int(sys.nstates)}


def system_from_dict(data: dict) -> control.StateSpace:
    """The inverse of :func:`system_to_dict` (plain python-control, for rechecks).

    Parameters
    ----------
    data : dict
        As :func:`system_to_dict` writes it (the signal names are not restored).

    Returns
    -------
    control.StateSpace
    """
    n = int(data["nstates"])
    A = np.asarray(data["A"], dtype=float).reshape(n, n)
    B = np.asarray(data["B"], dtype=float).reshape(n, -1)
    C = np.asarray(data["C"], dtype=float).reshape(-1, n)
    D = np.asarray(data["D"], dtype=float).reshape(C.shape[0], B.shape[1])
    return control.ss(A, B, C, D, data["dt"] or 0)


def sensitivity(model: LoopModel) -> control.StateSpace:
    """``S = 1 / (1 + L)`` of a loop (negative feedback at the plant input).

    Parameters
    ----------
    model : LoopModel
        The loop.

    Returns
    -------
    control.StateSpace
    """
    return control.feedback(control.ss([], [], [], [[1.0]], dt=model.loop.dt), control.ss(model.loop))


def loop_indicators(model: LoopModel, spec: LoopSpec) -> dict:
    """Bandwidth [rad/s], sensitivity peak ``M_s`` [-] and its frequency [rad/s] of a loop.

    Evaluated on a logarithmic frequency grid; the bandwidth is the first frequency where the
    closed-loop gain falls below ``1/sqrt(2)`` of its low-frequency value (inf if it never does).

    Parameters
    ----------
    model : LoopModel
        The loop.
    spec : LoopSpec
        Its specification (sets the frequency range searched).

    Returns
    -------
    dict
        ``bandwidth_rad_s``, ``sensitivity_peak`` [-], ``sensitivity_peak_db`` [dB] and
        ``sensitivity_peak_rad_s``.
    """
    w = _grid(*_freq_bounds(spec, model.dt))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        T = np.abs(_fresp(model.closed, w)[0, 0])
        L = _fresp(model.loop, w)[0, 0]
    S = np.abs(1.0 / (1.0 + L))
    below = np.nonzero(T < T[0] / math.sqrt(2.0))[0]
    bw = float(w[below[0]]) if below.size else math.inf
    i = int(np.argmax(S))
    return {"bandwidth_rad_s": bw, "sensitivity_peak": float(S[i]),
            "sensitivity_peak_db": 20 * math.log10(float(S[i])), "sensitivity_peak_rad_s": float(w[i])}


def loop_systems(design: CascadeDesign, spec: ControlSpec) -> dict[str, dict]:
    """Each tuned loop as python-control objects: ``plant``, ``loop``, ``closed``, ``sensitivity`` and its delays.

    Parameters
    ----------
    design : CascadeDesign
        The tuned cascade.
    spec : ControlSpec
        The specification it was tuned for (its sensors give the delays).

    Returns
    -------
    dict
        ``{"attitude": {...}, "position": {...}}``; each holds the four
        ``StateSpace`` objects, ``gains`` and ``delays_s`` (the delays inside
        the matrices, see :func:`~mhrtrajopt.control.loop.effective_delays`).
    """
    out = {}
    delays = effective_delays(spec.sensors, design.options)
    for name in ("attitude", "position"):
        loop = getattr(design, name)
        m = loop.model
        out[name] = {"plant": m.plant, "loop": m.loop, "closed": m.closed, "sensitivity": sensitivity(m),
                     "gains": loop.gains, "delays_s": delays}
    return out
