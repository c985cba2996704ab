"""The figures ``mhrtrajopt tune`` writes show a reader what they are (issue 17): on the design run's report."""

import numpy as np
import pytest

from mhrtrajopt.control.plots import PHASE_FLOOR_DEG, run_label
from mhrtrajopt.io import pyplot
from tests.figure_checks import figure_problems



@pytest.mark.slow  # the design run of the session fixture
@pytest.mark.parametrize("name", ["plot_bode", "plot_step", "plot_closed_loop", "plot_commands"])
def test_every_tune_figure_is_titled_labelled_with_units_and_legends_off_the_data(small_report, name):
    report, _ = small_report
    if name == "plot_commands" and not any(r.label.endswith("_commands") for r in report.runs):
        pytest.skip("this design run flew no command sequence, so tune writes no commands.png")
    fig = getattr(report, name)()
    try:
        fig.set_dpi(110)  # as saved
        assert figure_problems(fig) == []
        legend = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
        for key in ("C1_poor", "optimal_paper", "C1_commands"):
            assert key not in legend  # the runs are named in words
        if name == "plot_bode":
            for ax in fig.axes:
                if "phase" in ax.get_ylabel():
                    phases = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()])
                    assert np.nanmin(phases) >= PHASE_FLOOR_DEG  # no -4000 deg of delay winding
    finally:
        pyplot().close(fig)


def test_run_labels_read_as_words():
    assert run_label("C1_poor") == "C1 feed-forward, poorly tuned gains (every gain scaled)"
    assert run_label("optimal_paper") == "optimal schedule, the paper's cascade alone"
    assert run_label("C3_commands") == "C3 feed-forward, tuned gains, apex command sequence"
    assert run_label("C1@heavy") == "C1 feed-forward, tuned gains on plant heavy"


def test_the_command_sequence_figure():
    """``commands.png`` from two runs' apex heights (a stand-in report: only ``runs`` is read)."""
    from types import SimpleNamespace

    from mhrtrajopt.control.plots import plot_commands

    k = np.arange(12)
    commands = np.repeat([1.0, 1.5, 1.0], 4)
    runs = [SimpleNamespace(label=f"{kind}_commands", apex_heights=commands * (1 - 0.05 * np.exp(-(k % 4))) + d,
                            commands=commands) for kind, d in (("C1", 0.0), ("optimal", 0.01))]
    fig = plot_commands(SimpleNamespace(runs=runs))
    try:
        fig.set_dpi(110)
        assert figure_problems(fig) == []
        legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert legend == [run_label("C1_commands"), "command", run_label("optimal_commands")]
    finally:
        pyplot().close(fig)
