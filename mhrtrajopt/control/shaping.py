"""The PD output shaping (saturate, normalise, signed square root) and its linear effect.

The attitude PD output ``v_lin`` [N] is saturated at ``+-S`` and normalised to
``n = sat(v_lin / S)`` in [-1, 1]; the paper then applies a square root
(``sign(n) sqrt(|n|)``) before scaling to the differential-thrust range ``R``:
``v = R sign(n) sqrt(|n|)``. With ``Shaping.LINEAR`` the last step is
``v = R n``.

The square root raises the gain near zero error without bound. Two ways to
see what it does to the linear design:

* the describing function ``N(A)`` (the first-harmonic gain for a sinusoid
  of amplitude ``A`` at the PD output): for the square root below
  saturation ``N(A) = c R / sqrt(A S)`` with
  ``c = (4/pi) int_0^{pi/2} sin^{3/2} = 1.11284``;
* the equivalent (least-squares) gain over a range of PD outputs ``[-U, U]``.

:func:`shaping_analysis` puts ``N(A)`` on the tuned loop for a range of
pitch-error amplitudes and reports python-control's margins of ``N(A) L``, and
predicts the limit cycle (where ``N(A)`` reaches the gain margin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from mhrtrajopt.display import compact_repr
from mhrtrajopt.control.spec import Shaping
from mhrtrajopt.control.tuning import LoopDesign, _grid, _freq_bounds, loop_margins

__all__ = [
    "shape_output",
    "shape_scalar",
    "check_levels",
    "describing_function",
    "equivalent_gain",
    "SQRT_DF_CONSTANT",
    "ShapingRow",
    "ShapingReport",
    "shaping_analysis",
]

#: ``(4/pi) int_0^{pi/2} sin(phi)^{3/2} dphi`` = ``(4/pi) sqrt(pi) Gamma(5/4) / (2 Gamma(7/4))``.
SQRT_DF_CONSTANT = 4.0 / math.pi * math.sqrt(math.pi) * math.gamma(1.25) / (2.0 * math.gamma(1.75))

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(400)


def check_levels(saturation: float, output_range: float) -> None:
    """Raise ValueError unless the saturation ``S`` and output range ``R`` [N] are finite and > 0.

    Parameters
    ----------
    saturation : float
        Saturation and normalisation level ``S`` [N].
    output_range : float
        Output scale ``R`` (differential-thrust range) [N].

    Raises
    ------
    ValueError
        Either is not a finite number > 0.
    """
    for name, value in (("saturation", saturation), ("output_range", output_range)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} N is not allowed: it must be a finite number > 0")


def shape_scalar(u: float, saturation: float, output_range: float, sqrt: bool) -> float:
    """:func:`shape_output` of one number without the argument checks (the controller's hot path) [N].

    The caller validates ``saturation`` and ``output_range`` (> 0) once.

    Parameters
    ----------
    u : float
        Linear PD output [N].
    saturation : float
        Saturation and normalisation level ``S`` [N].
    output_range : float
        Output scale ``R`` (differential-thrust range) [N].
    sqrt : bool
        Signed square root (``Shaping.SQRT``) if True, linear otherwise.

    Returns
    -------
    float
        The shaped output [N].
    """
    n = min(max(u / saturation, -1.0), 1.0)
    return output_range * (math.copysign(math.sqrt(abs(n)), n) if sqrt else n)


def shape_output(u, saturation: float, output_range: float, kind: Shaping | str = Shaping.SQRT):
    """The shaped output of a linear PD output ``u`` [N] (scalar or array).

    Parameters
    ----------
    u : float or ndarray
        Linear PD output [N].
    saturation : float
        Saturation and normalisation level ``S`` [N].
    output_range : float
        Output scale ``R`` (differential-thrust range) [N].
    kind : Shaping
        ``sqrt`` or ``linear``.
    """
    check_levels(saturation, output_range)
    kind = Shaping.parse(kind)
    n = np.clip(np.asarray(u, dtype=float) / saturation, -1.0, 1.0)
    out = output_range * (np.sign(n) * np.sqrt(np.abs(n)) if kind is Shaping.SQRT else n)
    return float(out) if np.ndim(out) == 0 else out


def describing_function(amplitude, saturation: float, output_range: float,
                        kind: Shaping | str = Shaping.SQRT):
    """First-harmonic gain of the shaping for a sinusoidal input of amplitude ``A`` [N] -> [-].

    ``N(A) = (4 / (pi A)) int_0^{pi/2} f(A sin phi) sin phi dphi`` by Gauss-Legendre
    quadrature (the shaping is odd and memoryless, so ``N`` is real).

    Parameters
    ----------
    amplitude : float or array_like
        Input amplitude ``A`` [N], finite and > 0.
    saturation : float
        Saturation and normalisation level ``S`` [N].
    output_range : float
        Output scale ``R`` (differential-thrust range) [N].
    kind : Shaping or str, optional
        ``"sqrt"`` or ``"linear"``.

    Returns
    -------
    float or numpy.ndarray
        ``N(A)`` [-] (an array for an array of amplitudes).

    Raises
    ------
    ValueError
        An amplitude is not finite and > 0, or a level is invalid.
    """
    A = np.atleast_1d(np.asarray(amplitude, dtype=float))
    if np.any(~np.isfinite(A)) or np.any(A <= 0):
        raise ValueError(f"amplitude = {amplitude!r} N is not allowed: it must be finite and > 0")
    # substitute phi = (pi/2) s^2 to remove the square-root singularity at phi = 0
    s = 0.5 * (_NODES + 1.0)
    phi = 0.5 * math.pi * s**2
    jac = math.pi * s * 0.5  # d phi = pi s ds, ds = 0.5 d(node)
    f = shape_output(np.outer(A, np.sin(phi)), saturation, output_range, kind)
    integral = (f * np.sin(phi)) @ (_WEIGHTS * jac)
    N = 4.0 / (math.pi * A) * integral
    return float(N[0]) if np.ndim(amplitude) == 0 else N


def equivalent_gain(u_max: float, saturation: float, output_range: float, kind: Shaping | str = Shaping.SQRT) -> float:
    """Least-squares gain of the shaping over PD outputs uniform in ``[-u_max, u_max]`` [-].

    ``K = int_0^U f(u) u du / int_0^U u^2 du``.

    Parameters
    ----------
    u_max : float
        Largest PD output ``U`` [N], finite and > 0.
    saturation : float
        Saturation and normalisation level ``S`` [N].
    output_range : float
        Output scale ``R`` (differential-thrust range) [N].
    kind : Shaping or str, optional
        ``"sqrt"`` or ``"linear"``.

    Returns
    -------
    float
        ``K`` [-].

    Raises
    ------
    ValueError
        ``u_max`` is not finite and > 0, or a level is invalid.
    """
    if not (math.isfinite(u_max) and u_max > 0):
        raise ValueError(f"u_max = {u_max!r} N is not allowed: it must be finite and > 0")
    u = 0.5 * u_max * (_NODES + 1.0)
    w = 0.5 * u_max * _WEIGHTS
    f = shape_output(u, saturation, output_range, kind)
    return float(np.sum(w * f * u) / np.sum(w * u * u))


@dataclass(frozen=True)
class ShapingRow:
    """The tuned loop seen through the shaping at one pitch-error amplitude.

    Attributes
    ----------
    error : float
        Pitch-error amplitude [rad].
    pd_amplitude : float
        PD output amplitude at the linear crossover, ``|C(j wc)| error`` [N].
    gain : float
        Describing-function gain ``N`` [-].
    phase_margin : float
        Phase margin of ``N L`` [rad].
    gain_margin : float
        Gain margin of ``N L`` [-].
    crossover : float
        Crossover of ``N L`` [rad/s].
    """

    error: float
    pd_amplitude: float
    gain: float
    phase_margin: float
    gain_margin: float
    crossover: float


@dataclass(frozen=True)
class ShapingReport:
    """Effect of the shaping on a tuned attitude loop.

    Attributes
    ----------
    kind : Shaping
    saturation, output_range : float
        ``S`` and ``R`` [N].
    rows : tuple of ShapingRow
        Over the error amplitudes.
    limit_cycle_error : float
        Predicted limit-cycle pitch amplitude [rad] (0 if none is predicted).
    limit_cycle_frequency : float
        Its frequency [rad/s] (nan if none).
    """

    kind: Shaping
    saturation: float
    output_range: float
    rows: tuple[ShapingRow, ...]
    limit_cycle_error: float
    limit_cycle_frequency: float

    __repr__ = compact_repr

    def to_dict(self) -> dict:

        """JSON-ready dictionary (degrees, dB and percent at this edge, SI otherwise)."""
        return {
            "kind": self.kind.value, "saturation_n": self.saturation, "output_range_n": self.output_range,
            "limit_cycle_error_deg": math.degrees(self.limit_cycle_error),
            "limit_cycle_frequency_rad_s": self.limit_cycle_frequency,
            "rows": [{"error_deg": math.degrees(r.error), "pd_amplitude_n": r.pd_amplitude, "gain": r.gain,
                      "phase_margin_deg": math.degrees(r.phase_margin),
                      "gain_margin_db": 20 * math.log10(r.gain_margin) if math.isfinite(r.gain_margin) else None,
                      "crossover_rad_s": r.crossover} for r in self.rows],
        }

    def table(self) -> str:
        """A text table of the rows."""
        lines = [f"{'error[deg]':>10} {'PD out[N]':>10} {'N[-]':>8} {'PM[deg]':>8} {'GM[dB]':>8} {'wc[rad/s]':>10}"]
        for r in self.rows:
            gm = 20 * math.log10(r.gain_margin) if math.isfinite(r.gain_margin) and r.gain_margin > 0 else math.inf
            lines.append(f"{math.degrees(r.error):10.3g} {r.pd_amplitude:10.4g} {r.gain:8.3g} "
                         f"{math.degrees(r.phase_margin):8.3g} {gm:8.3g} {r.crossover:10.4g}")
        return "\n".join(lines)


def shaping_analysis(design: LoopDesign, *, saturation: float, output_range: float,
                     kind: Shaping | str = Shaping.SQRT, errors=None, pd_amplitudes=None) -> ShapingReport:
    """Margins of the tuned attitude loop seen through the shaping's describing function.

    Parameters
    ----------
    design : LoopDesign
        The tuned attitude loop.
    saturation, output_range : float
        ``S`` and ``R`` [N].
    kind : Shaping
    errors : sequence of float, optional
        Pitch-error amplitudes [rad] (default 0.01 to 20 deg).
    pd_amplitudes : sequence of float, optional
        PD-output amplitudes [N] instead of ``errors`` (each row's error is
        the amplitude over ``|C(j wc)|``).

    Returns
    -------
    ShapingReport
    """
    kind = Shaping.parse(kind)
    g = design.gains
    w = _grid(*_freq_bounds(design.spec, design.model.dt))
    wc = design.metrics.crossover
    if pd_amplitudes is not None:
        errors = np.asarray(pd_amplitudes, dtype=float) / math.hypot(g.kp, g.kd * wc)
    errors = np.radians([0.01, 0.03, 0.1, 0.3, 1.0, 2.0, 5.0, 10.0, 20.0]) if errors is None else np.asarray(errors)
    rows = []
    for e in errors:
        A = float(math.hypot(g.kp, g.kd * wc) * e)
        N = describing_function(A, saturation, output_range, kind)
        gm, pm, wcn, _ = loop_margins(control.ss(design.model.loop) * N, w)
        rows.append(ShapingRow(error=float(e), pd_amplitude=A, gain=float(N), phase_margin=pm, gain_margin=gm,
                               crossover=wcn))
    # limit cycle: N(A) = GM at the phase crossover of the linear loop
    gm0, w180 = design.metrics.gain_margin, design.metrics.phase_crossover
    lc_err, lc_w = 0.0, math.nan
    if math.isfinite(gm0) and math.isfinite(w180):
        if kind is Shaping.SQRT:
            A_star = saturation * (SQRT_DF_CONSTANT * output_range / (saturation * gm0)) ** 2
            if A_star < saturation:
                lc_err = A_star / math.hypot(g.kp, g.kd * w180)
                lc_w = w180
        elif output_range / saturation >= gm0:
            lc_err, lc_w = math.inf, w180  # a linear gain above the margin: unstable, not a limit cycle
    return ShapingReport(kind=kind, saturation=float(saturation), output_range=float(output_range), rows=tuple(rows),
                         limit_cycle_error=float(lc_err), limit_cycle_frequency=float(lc_w))
