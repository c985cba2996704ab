"""Shared, expensive fixtures of the control tests (computed once per session)."""

import warnings

import pytest

from mhrtrajopt.control import default_spec, steady_alpha_p, tune_cascade
from mhrtrajopt.model import R1


@pytest.fixture(scope="session")
def alpha_r1():
    """C1 rebound thrust-to-weight that keeps a 1 m hop of R1 (from the simulator)."""
    return steady_alpha_p(R1, 1.0)


@pytest.fixture(scope="session")
def tuned_r1(alpha_r1):
    """The cascade tuned to the default spec for R1 (about 15 s)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tune_cascade(R1, default_spec(), alpha_r1 * R1.weight)


@pytest.fixture(scope="session")
def small_report(tmp_path_factory):
    """A whole design run on a reduced spec (C1 only, 3 hops, no command sequence), saved (about 40 s)."""
    import dataclasses

    from mhrtrajopt.control import design_controller

    spec = default_spec().with_verification(hops=3, feedforwards=("C1",), commands=(1.0,))
    spec = spec.replace(robustness=dataclasses.replace(spec.robustness, hops=3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        report = design_controller(R1, spec, workers=2)
    out = tmp_path_factory.mktemp("small_report")
    report.save(out)
    return report, out
