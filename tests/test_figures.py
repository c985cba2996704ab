"""Every figure the commands write shows a reader what it is (issue 17), checked on the matplotlib objects.

Each test writes the figures the way the command does (the same ``save``
calls, or the command itself) and :func:`tests.figure_checks.figure_problems`
inspects every figure at the moment it is saved: titles, axis labels with
units, legends present and off the data, no offset text, no overlapping tick
labels, nothing cut off. The tune figures are checked in
``tests/control/test_figures_tune.py`` (they need the control design run).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from mhrtrajopt.cli import main
from mhrtrajopt.io import pyplot
from mhrtrajopt.model import R1
from mhrtrajopt.ocp import HopOptimizer, load_problem
from mhrtrajopt.plotting import LEDGER_NAMES
from tests.figure_checks import figure_problems

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"


class SavedFigures:
    """Every figure saved while installed, with what it lacks (checked at the dpi it is saved with)."""

    def __init__(self) -> None:
        self.figures: dict[str, tuple[Figure, list[str]]] = {}

    def install(self, monkeypatch) -> "SavedFigures":
        original = Figure.savefig
        record = self

        def savefig(fig, fname, *args, **kwargs):
            dpi = kwargs.get("dpi")
            if isinstance(dpi, (int, float)):
                fig.set_dpi(dpi)
            path = Path(str(fname))
            name = path.name
            if name.startswith("."):  # an atomic write: ".<stem>.<random><suffix>", renamed to <stem><suffix>
                name = name[1:].split(".")[0] + path.suffix
            record.figures[name] = (fig, figure_problems(fig))
            return original(fig, fname, *args, **kwargs)

        monkeypatch.setattr(Figure, "savefig", savefig)
        return self

    def problems(self) -> dict[str, list[str]]:
        return {name: p for name, (_, p) in self.figures.items() if p}

    def texts(self, name: str) -> str:
        """Every text of a saved figure (titles, labels, legends, captions), joined."""
        fig = self.figures[name][0]
        from matplotlib.text import Text

        return "\n".join(t.get_text() for t in fig.findobj(Text))


@pytest.fixture
def saved(monkeypatch):
    return SavedFigures().install(monkeypatch)


@pytest.fixture(scope="module")
def vertical():
    """R1's periodic 1 m hop (the shipped problem, thrust_rate_penalty = 0)."""
    problem = load_problem(PROBLEMS / "r1_periodic_1m.toml")
    optimizer = HopOptimizer(problem)
    return optimizer, optimizer.solve()


@pytest.fixture(scope="module")
def planar():
    """R2's planar hop: 2 m high, 0.5 m forward (the shipped problem)."""
    return HopOptimizer(load_problem(PROBLEMS / "r2_planar_2m_0.5m.toml")).solve()


def _axes_by_ylabel(fig, text):
    return next(ax for ax in fig.axes if text in ax.get_ylabel())


# ---- solve ---------------------------------------------------------------------------------------------
def test_the_solve_figures_of_a_vertical_hop(vertical, saved, tmp_path):
    from mhrtrajopt.ocp.compare import compare_with_strategies
    from mhrtrajopt.ocp.continuation import efficiency_curve
    from mhrtrajopt.ocp.solve_file import _comparison_outputs

    optimizer, sol = vertical
    assert sol.status == "solved"
    sol.save(tmp_path)
    _comparison_outputs(compare_with_strategies(sol, c3_alphas=(0.8,)), tmp_path)
    efficiency_curve(sol.problem, [1.0, 1.2], optimizer=optimizer).save(tmp_path)
    assert set(saved.figures) == {"states.png", "ground_force.png", "ledger.png", "comparison.png", "efficiency.png"}
    assert not (tmp_path / "hop.gif").exists()  # the animation is written only when asked
    assert saved.problems() == {}

    states = saved.figures["states.png"][0]
    angle = _axes_by_ylabel(states, "leg angle")
    assert angle.get_ylim() == (-1.0, 1.0)  # +-1e-16 deg of noise drawn flat, at 0
    assert all(np.all(np.asarray(line.get_ydata()) == 0.0) for line in angle.get_lines())
    u2 = _axes_by_ylabel(states, "U2")
    assert u2.get_ylim() == (-1.0, 1.0)
    assert "U2 = 0 throughout" in saved.texts("states.png")
    assert "thrust_rate_penalty = 0" in saved.texts("states.png")  # why the command may switch point to point

    ledger = saved.figures["ledger.png"][0]
    ticks = [t.get_text() for t in ledger.axes[0].get_yticklabels()]
    for key, name in LEDGER_NAMES.items():
        assert f"{name} ({key})" in ticks
    text = saved.texts("ledger.png")
    assert "input: thrust work" in text and "loss" in text and "Energy ledger of a hop" in text
    widths = dict(zip(ticks, (p.get_width() for p in ledger.axes[0].patches)))
    terms = sol.ledgers[0].terms()
    assert widths["thrust work in the rebound (E_r)"] == pytest.approx(abs(terms["E_r"]), rel=1e-12)

    comparison = saved.figures["comparison.png"][0]
    labels = [t.get_text() for t in comparison.axes[0].get_xticklabels()]
    assert all("alpha_p =" in lab for lab in labels[:-1]) and labels[-1] == "optimal\nschedule"
    assert comparison.axes[0].get_ylabel().startswith("TWR_cyc")  # the optimised metric first


def test_the_solve_figures_of_a_planar_hop_show_u2_and_both_pair_thrusts(planar, saved, tmp_path):
    assert planar.status == "solved"
    planar.save(tmp_path)
    assert set(saved.figures) == {"states.png", "ground_force.png", "ledger.png"}
    assert saved.problems() == {}
    states = saved.figures["states.png"][0]
    pairs = _axes_by_ylabel(states, "each\nactuator")
    names = {line.get_label() for line in pairs.get_lines()}
    assert {"actual F12", "actual F34"} <= names
    u2 = _axes_by_ylabel(states, "U2")
    spread = max(np.ptp(np.asarray(line.get_ydata(), dtype=float)) for line in u2.get_lines())
    assert spread > 1.0  # a planar hop tilts: U2 is data, not a flat line [% of weight]
    angle = _axes_by_ylabel(states, "leg angle")
    assert angle.get_ylim() != (-1.0, 1.0)


def test_the_animation_follows_the_robot_and_slows_the_stance(vertical):
    from mhrtrajopt.ocp.plots import animation_figure

    _, sol = vertical
    fig, draw, n = animation_figure(sol, fps=20.0, slow_stance=8.0)
    try:
        stance = sol.phase("stance")
        frames_in_stance = int(np.ceil(stance.duration * 20.0 * 8.0))
        assert frames_in_stance >= 8  # the stance is seen, not two frames
        ax = fig.axes[0]
        spans = []
        for k in (0, n // 2, n - 1):
            draw(k)
            assert figure_problems(fig) == []
            x0, x1 = ax.get_xlim()
            y0, y1 = ax.get_ylim()
            spans.append((x1 - x0, y1 - y0))
            body = ax.lines[len(sol.robot.model.drawing.segments)].get_ydata()[0]
            assert y0 < body < y1  # the window is on the robot
        np.testing.assert_allclose(spans, [spans[0]] * 3)  # a window of fixed size that moves
        assert spans[0][1] < 0.5 * sol.problem.height + 1.0
    finally:
        pyplot().close(fig)


def test_the_gif_is_written_only_when_asked(vertical, tmp_path, monkeypatch):
    from mhrtrajopt.cli import build_parser
    from mhrtrajopt.ocp import solve_file

    _, sol = vertical
    assert "hop.gif" not in sol.output_names()  # the default: no animation
    paths = sol.save(tmp_path, animation=True)
    gif = paths["animation"]
    assert gif.name == "hop.gif" and gif.read_bytes()[:6] == b"GIF89a" and gif.stat().st_size > 10_000
    parser = build_parser()
    assert parser.parse_args(["solve", "p.toml"]).animation is False
    assert parser.parse_args(["solve", "p.toml", "--animation"]).animation is True
    assert parser.parse_args(["solve", "p.toml", "--no-animation"]).animation is False  # older scripts
    with pytest.raises(SystemExit) as exit_:
        parser.parse_args(["solve", "p.toml", "--animation", "--no-animation"])  # one or the other
    assert exit_.value.code == 2
    asked = {}
    monkeypatch.setattr(solve_file, "solve_problem_file", lambda path, **kw: asked.update(kw) or 0)
    assert main(["solve", str(PROBLEMS / "r1_periodic_1m.toml"), "--out", str(tmp_path / "o"), "--animation"]) == 0
    assert asked["animation"] is True


# ---- simulate ------------------------------------------------------------------------------------------
def test_the_simulate_figure_marks_the_violation_that_ended_the_run(saved, tmp_path):
    assert main(["simulate", "--robot", "R1", "--drop-height", "1.0", "--hops", "2", "--strategy", "C1",
                 "--alpha-p", "60", "--out", str(tmp_path / "ok")]) == 0
    assert saved.problems() == {}
    assert "2 hops completed" in saved.texts("simulation.png")
    from mhrtrajopt.sim import ConstantReboundThrust, simulate

    slippery = simulate(R1.replace(mu_friction=0.05), ConstantReboundThrust(alpha_p=0.6, weight=R1.weight),
                        drop_height=1.0, hops=2, theta0=math.radians(12.0))
    assert slippery.termination != "completed"
    slippery.save(tmp_path / "slip")
    assert saved.problems() == {}
    text = saved.texts("simulation.png")
    what = slippery.termination.replace("_", " ")
    assert f"ended by {what}" in text and f"{what} (ended the run)" in text


# ---- design --------------------------------------------------------------------------------------------
def test_the_design_figures(saved, tmp_path):
    assert main(["design", "--robot", "R1", "--out", str(tmp_path), "--hop-heights", "2"]) == 0
    assert set(saved.figures) == {"leg_scaling.png", "touchdown_loads.png", "energy_storage.png"}
    assert saved.problems() == {}


# ---- compare, map, tune --impact-map ----------------------------------------------------------------------
_COMPARE = dict(heights=(1.0,), alpha_p_values=("alpha_r*", 0.9), map_alpha_p=[0.3, 0.6], map_heights=[0.5, 1.0],
                curve_heights=(1.0,))


@pytest.mark.slow
@pytest.mark.parametrize("robot, label, paper", [(R1, "R1", "R1"), (R1.replace(m_body=0.7), "heavier", None)])
def test_the_compare_figures_overlay_the_paper_only_on_its_robots(robot, label, paper, saved, tmp_path):
    from mhrtrajopt.studies.compare import run_compare

    run_compare(robot, robot_label=label, **_COMPARE).save(tmp_path)
    assert set(saved.figures) == {"fig3_prescribed_twr.png", "fig7a_height_ratio_map.png", "fig7b_twr_cyc.png"}
    assert saved.problems() == {}
    for name in ("fig7a_height_ratio_map.png", "fig7b_twr_cyc.png"):
        legend = [t.get_text() for ax in saved.figures[name][0].axes if ax.get_legend()
                  for t in ax.get_legend().get_texts()]
        overlaid = sorted({t.split()[1] for t in legend if t.startswith("paper ")})
        if paper is None:
            assert overlaid == [] and "not shown" in saved.texts(name)
        else:
            assert overlaid and all(t.startswith(paper + "-") for t in overlaid)


@pytest.mark.slow
def test_the_map_figures(saved, tmp_path):
    from mhrtrajopt.studies.frontier import frontier_map
    from mhrtrajopt.studies.maps import critical_map, equilibrium_map

    equilibrium_map(["R1"], [0.60, 1.6], ideal_motors=True, workers=1, progress=False).save(tmp_path)
    critical_map("R1", [0.5, 0.7], [0.6, 0.8], workers=1, progress=False).save(tmp_path)
    frontier_map("R1", heights=[1.0], alphas=[1.46], compare=False, workers=1, progress=False).save(tmp_path)
    assert set(saved.figures) == {"equilibrium.png", "critical.png", "frontier.png"}
    assert saved.problems() == {}


def test_the_impact_map_figure(saved, tmp_path):
    from mhrtrajopt.control.impact_map import impact_map

    impact_map(R1, np.radians([0.0, 5.0, 10.0]), [4.0, 6.0], tolerance=math.radians(8.0)).save(tmp_path)
    assert set(saved.figures) == {"impact_map.png"}
    assert saved.problems() == {}


def _laid_out_figure():
    from mhrtrajopt.plotting import finish

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0.0, 1.0], [0.0, 1.0])
    ax.set_xlabel("t [s]")
    return plt, finish(fig, title="a title", caption="a caption under the axes")


def test_a_finished_figure_is_drawn_once_when_saved(tmp_path, monkeypatch):
    """finish() leaves no placeholder layout engine, so savefig draws the figure once (not once more first)."""
    plt, fig = _laid_out_figure()
    assert fig.get_layout_engine() is None
    draws = []
    original = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda self, renderer: (draws.append(1), original(self, renderer))[1])
    fig.savefig(tmp_path / "f.png", dpi=80)
    plt.close(fig)
    assert len(draws) == 1


def test_a_users_automatic_layout_is_left_alone():
    import matplotlib

    with matplotlib.rc_context({"figure.autolayout": True}):
        plt, fig = _laid_out_figure()
        assert fig.get_layout_engine() is not None
        plt.close(fig)
