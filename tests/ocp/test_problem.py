"""Problem definitions and problem files: shipped files load, bad files name the key."""

from pathlib import Path

import pytest

from mhrtrajopt.model import R1, R2
from mhrtrajopt.ocp import HopProblem, ProblemKind, load_problem
from mhrtrajopt.ocp.transcription import HermiteSimpson, Radau

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
SHIPPED = sorted(PROBLEMS.glob("*.toml"))


def test_the_required_problems_are_shipped():
    names = {p.stem for p in SHIPPED}
    for robot in ("r1", "r2"):
        for h in (1, 2, 4):
            assert f"{robot}_periodic_{h}m" in names
    assert "r2_planar_2m_0.5m" in names and "r1_climb_1m_to_3m" in names


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_problem_files_load(path):
    prob = load_problem(path)
    assert prob.name == path.stem
    assert prob.robot in (R1, R2)


def test_planar_and_chain_files_say_what_they_ask():
    planar = load_problem(PROBLEMS / "r2_planar_2m_0.5m.toml")
    assert planar.kind is ProblemKind.PLANAR and planar.distance == 0.5 and planar.height == 2.0
    climb = load_problem(PROBLEMS / "r1_climb_1m_to_3m.toml")
    assert climb.kind is ProblemKind.CHAIN and climb.n_hops == 3 and (climb.h_start, climb.h_end) == (1.0, 3.0)


def _write(tmp_path, text):
    path = tmp_path / "p.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, fragment",
    [
        ('kind = "periodic"\nheight = 1.0\nheigth = 2.0\n', "unknown key(s) ['heigth']"),
        ('kind = "periodic"\n', "needs the target 'height'"),
        ('kind = "periodic"\nheight = -1.0\n', "height = -1.0"),
        ('kind = "transition"\nh_start = 1.0\nh_end = -2.0\n', "h_end = -2.0"),
        ('kind = "periodic"\nheight = 1.0\n[transcription]\nmethod = "euler"\n', "valid: trapezoidal, hermite-simpson, radau"),
        ('kind = "periodic"\nheight = 1.0\n[transcription.intervals]\nstance = 1\n', "intervals.stance = 1"),
        ('kind = "hover"\nheight = 1.0\n', "valid values: periodic, planar, transition, chain"),
        ('kind = "periodic"\nheight = 1.0\nobjective = "speed"\n', "valid values: twr_cyc, impulse"),
        ('kind = "periodic"\nheight = 1.0\n[thrust_enabled]\nflight = false\n', "unknown phase(s) ['flight']"),
        ('kind = "chain"\nh_start = 1.0\nh_end = 2.0\nhops = 0\n', "hops = 0"),
        ('kind = "periodic"\nheight = 1.0\nalpha_max_pct = 500\n', "above the robot's own limit"),
        ('kind = "periodic"\nheight = 1.0\n[solver]\nmaxiter = 3\n', "unknown key(s) ['maxiter']"),
    ],
)
def test_bad_problem_files_name_the_key_and_valid_values(tmp_path, text, fragment):
    with pytest.raises(ValueError) as err:
        load_problem(_write(tmp_path, text))
    assert fragment in str(err.value)
    assert "p.toml" in str(err.value)


def test_structure_ignores_numbers_but_not_the_discretisation():
    a = HopProblem(kind="periodic", robot=R1, height=1.0)
    b = HopProblem(kind="periodic", robot=R2, height=3.0, alpha_max=1.2)
    c = HopProblem(kind="periodic", robot=R1, height=1.0, intervals={"drop": 10})
    d = HopProblem(kind="periodic", robot=R1, height=1.0, transcription=Radau(5, 3))
    assert a.structure() == b.structure()
    assert a.structure() != c.structure() != d.structure()
    assert isinstance(a.transcription, HermiteSimpson)


def test_lag_model_needs_a_motor_time_constant():
    with pytest.raises(ValueError, match="tau_motor"):
        HopProblem(kind="periodic", robot=R1.replace(tau_motor=0.0), height=1.0)
