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
        ('kind = "periodic"\nheight = 1.0\n[solver]\nlinear_solver = "superlu"\n',
         "linear_solver = 'superlu' is not allowed; valid values: mumps, ma27, ma57"),
        ('kind = "periodic"\nheight = 1.0\n[solver.ipopt]\nlinear_solver = "mumps"\n',
         "give the linear solver as solver.linear_solver"),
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


# ---- one strict type rule for every key (issue 11, defect 3) -------------------------------------------
@pytest.mark.parametrize(
    "text, fragment",
    [
        # "false" in quotes was bool("false") = True: the solve answered another problem
        ('kind = "periodic"\nheight = 1.0\n[thrust_enabled]\ndrop = "false"\n',
         "thrust_enabled.drop = 'false' (a string) is not allowed: give a boolean"),
        ('kind = "periodic"\nheight = 1.0\n[thrust_enabled]\ndrop = 0\n',
         "thrust_enabled.drop = 0 (an integer) is not allowed: give a boolean"),
        # string numbers were coerced for some keys (float(...)) and rejected for others
        ('kind = "planar"\nheight = 1.0\ndistance = "0.5"\n', "distance = '0.5' (a string) is not allowed: give a number"),
        ('kind = "periodic"\nheight = 1.0\nthrust_rate_penalty = "0"\n', "thrust_rate_penalty = '0' (a string)"),
        ('kind = "periodic"\nheight = 1.0\nalpha_max_pct = "120"\n', "alpha_max_pct = '120' (a string)"),
        ('kind = "periodic"\nheight = "1.0"\n', "height = '1.0' (a string)"),
        ('kind = "periodic"\nheight = true\n', "height = True (a boolean) is not allowed: give a number"),
        ('kind = "periodic"\nheight = 1.0\nname = 7\n', "name = 7 (an integer) is not allowed: give a string"),
        ('kind = "periodic"\nheight = 1.0\nrobot = 1\n', "robot = 1 (an integer) is not allowed"),
        ('kind = "chain"\nh_start = 1.0\nh_end = 2.0\nhops = 2.0\n', "hops = 2.0 (a decimal number)"),
        ('kind = "periodic"\nheight = 1.0\n[transcription]\nmethod = "radau"\ndegree = 3.7\n',
         "transcription.degree = 3.7 (a decimal number) is not allowed: give an integer"),
        ('kind = "periodic"\nheight = 1.0\n[transcription]\ndegree = "3"\n', "transcription.degree = '3' (a string)"),
        ('kind = "periodic"\nheight = 1.0\n[transcription.intervals]\ndrop = 20.0\n', "intervals.drop = 20.0"),
        ('kind = "periodic"\nheight = 1.0\n[solver]\ntol = "1e-8"\n', "solver.tol = '1e-8' (a string)"),
        ('kind = "periodic"\nheight = 1.0\n[solver]\nmax_iter = true\n', "solver.max_iter = True (a boolean)"),
        ('kind = "periodic"\nheight = 1.0\nthrust_enabled = true\n', "thrust_enabled = True (a boolean)"),
        ('kind = "periodic"\nheight = 1.0\n[robot]\nbase = "R1"\nm_body = "0.6"\n', "'m_body' = '0.6' (a string)"),
        ('kind = "periodic"\nheight = 1.0\n[robot]\nbase = "R1"\nk_spring = true\n', "'k_spring' = True (a boolean)"),
    ],
)
def test_every_key_has_one_type_and_nothing_is_coerced(tmp_path, text, fragment):
    from mhrtrajopt.errors import InvalidInput

    with pytest.raises(InvalidInput) as err:
        load_problem(_write(tmp_path, text))
    assert fragment in str(err.value)
    assert "p.toml" in str(err.value)


def test_integers_are_numbers_where_numbers_are_expected(tmp_path):
    prob = load_problem(_write(tmp_path, 'kind = "planar"\nheight = 2\ndistance = 1\nalpha_max_pct = 120\n'
                                         '[robot]\nbase = "R1"\nk_spring = 700\n'))
    assert (prob.height, prob.distance) == (2.0, 1.0) and isinstance(prob.height, float)
    assert prob.alpha_max == pytest.approx(1.2, rel=1e-12) and prob.robot.k_spring == 700.0


def test_the_python_api_refuses_string_booleans_too():
    from mhrtrajopt.errors import InvalidInput

    with pytest.raises(InvalidInput, match=r"thrust_enabled.drop = 'false' \(a string\)"):
        HopProblem(kind="periodic", robot=R1, height=1.0, thrust_enabled={"drop": "false"})
    off = HopProblem(kind="periodic", robot=R1, height=1.0, thrust_enabled={"drop": False})
    assert off.thrust_enabled == {"drop": False, "stance": True, "rebound": True}


# ---- names steer the output path (defect 8) ---------------------------------------------------------------
@pytest.mark.parametrize("name", ["/tmp/evil", "../../evil", "a/b", "..", ".hidden", "-rf", "with space", "", "x" * 101])
def test_a_name_that_is_not_file_name_safe_is_refused_at_load_time(tmp_path, name):
    from mhrtrajopt.errors import InvalidInput

    with pytest.raises(InvalidInput, match="letters, digits") as err:
        load_problem(_write(tmp_path, f'name = "{name}"\nkind = "periodic"\nheight = 1.0\n'))
    assert repr(name) in str(err.value)


def test_a_name_from_the_file_stem_is_made_safe(tmp_path):
    path = tmp_path / ".my problem (v2).toml"
    path.write_text('kind = "periodic"\nheight = 1.0\n')
    assert load_problem(path).name == "my_problem__v2_"
    assert load_problem(PROBLEMS / "r2_planar_2m_0.5m.toml").name == "r2_planar_2m_0.5m"


# ---- verification tolerances in the problem file (defect 1) -----------------------------------------------
def test_verification_tolerances_are_read_from_the_problem_file(tmp_path):
    from mhrtrajopt.ocp import VerificationTolerances

    prob = load_problem(_write(tmp_path, 'kind = "periodic"\nheight = 1.0\n[verification]\n'
                                         'apex_height_error = 0.001\nledger_residual = inf\n'))
    assert prob.verification == VerificationTolerances(apex_height_error=1e-3, ledger_residual=float("inf"))
    assert prob.verification.phase_time_error == VerificationTolerances().phase_time_error
    assert prob.to_dict()["verification"]["apex_height_error"] == 1e-3
    # from Python: a mapping or the dataclass
    assert HopProblem(kind="periodic", robot=R1, height=1.0,
                      verification={"dense_violation": 1e-5}).verification.dense_violation == 1e-5


@pytest.mark.parametrize(
    "table, fragment",
    [
        ("apex_height = 0.001\n", "unknown key(s) ['apex_height']"),
        ("apex_height_error = -1\n", "verification.apex_height_error = -1"),
        ("apex_height_error = 0\n", "a tolerance is a number > 0"),
        ("apex_height_error = nan\n", "verification.apex_height_error = nan"),
        ('phase_time_error = "1e-3"\n', "verification.phase_time_error = '1e-3' (a string)"),
    ],
)
def test_bad_verification_tolerances_are_refused(tmp_path, table, fragment):
    with pytest.raises(ValueError) as err:
        load_problem(_write(tmp_path, 'kind = "periodic"\nheight = 1.0\n[verification]\n' + table))
    assert fragment in str(err.value)


# ---- problems that cannot work, refused before any work (defects 14, 16) ----------------------------------
@pytest.mark.parametrize("kind_and_heights", ['kind = "periodic"\nheight = 1.0\n',
                                              'kind = "transition"\nh_start = 1.0\nh_end = 1.2\n'])
def test_thrust_off_everywhere_on_a_lossy_hop_says_nothing_supplies_the_energy(tmp_path, kind_and_heights):
    from mhrtrajopt.errors import InvalidInput

    with pytest.raises(InvalidInput, match="nothing supplies it") as err:
        load_problem(_write(tmp_path, kind_and_heights + "[thrust_enabled]\ndrop = false\nstance = false\n"
                                                         "rebound = false\n"))
    assert "Try more intervals" not in str(err.value)


def test_interval_counts_are_bounded_with_the_reason(tmp_path):
    from mhrtrajopt.errors import InvalidInput
    from mhrtrajopt.ocp.problem import MAX_COLLOCATION_POINTS

    with pytest.raises(InvalidInput, match="Ctrl-C cannot interrupt") as err:
        load_problem(_write(tmp_path, 'kind = "periodic"\nheight = 1.0\n[transcription.intervals]\n'
                                      'drop = 2000\nstance = 2000\nrebound = 2000\n'))
    assert "12003 state points" in str(err.value) and str(MAX_COLLOCATION_POINTS) in str(err.value)
    with pytest.raises(InvalidInput, match="hops"):
        HopProblem(kind="chain", robot=R1, h_start=1.0, h_end=2.0, hops=10)
    # the largest allowed single hop (Hermite-Simpson, 3 x (2 x 150 + 1) = 903 points) and an 8-hop chain pass
    HopProblem(kind="periodic", robot=R1, height=1.0, intervals={"drop": 150, "stance": 150, "rebound": 150})
    HopProblem(kind="chain", robot=R1, h_start=1.0, h_end=2.0, hops=8)


def test_a_linear_solver_this_build_cannot_load_is_refused_before_any_work(monkeypatch):
    """The child-process check refuses it (here: made to refuse); the message says what to install or use."""
    import mhrtrajopt.ocp.ipopt_options as ipopt_options
    from mhrtrajopt.errors import InvalidInput
    from mhrtrajopt.ocp.problem import SolverSettings

    asked = []

    def refuse(name, options=None):
        asked.append((name, dict(options or {})))
        return "IPOPT returned Invalid_Option"

    monkeypatch.setattr(ipopt_options, "linear_solver_problem", refuse)
    with pytest.raises(InvalidInput, match="linear_solver = 'ma57': this IPOPT build cannot use it .*Invalid_Option.*"
                                           "mumps is in every"):
        SolverSettings(linear_solver="ma57", ipopt={"max_cpu_time": 100.0})
    assert asked == [("ma57", {"max_cpu_time": 100.0})]  # the user's own options go into the check
    assert SolverSettings().linear_solver == "mumps" and len(asked) == 1  # the default needs no check


def test_a_crashing_linear_solver_is_refused_and_does_not_take_the_process_down():
    """A failed ma97 load leaves IPOPT broken in the process that tried it: the check runs in a child process."""
    from mhrtrajopt.errors import InvalidInput
    from mhrtrajopt.ocp.ipopt_options import linear_solver_problem
    from mhrtrajopt.ocp.problem import SolverSettings

    if linear_solver_problem("ma97") is None:
        pytest.skip("this IPOPT build can use ma97 (HSL installed)")
    with pytest.raises(InvalidInput, match="linear_solver = 'ma97'"):
        SolverSettings(linear_solver="ma97")
    assert SolverSettings(linear_solver="spral").linear_solver == "spral"  # IPOPT still works here


@pytest.mark.slow
def test_another_linear_solver_finds_the_same_optimum():
    """SPRAL ships with this IPOPT; the linear solver changes the factorisations, not the optimum."""
    from mhrtrajopt.model import R1
    from mhrtrajopt.ocp import HopProblem, solve
    from mhrtrajopt.ocp.problem import SolverSettings

    try:
        spral = SolverSettings(linear_solver="spral")
    except ValueError as err:
        pytest.skip(f"this IPOPT build has no SPRAL: {err}")
    a = solve(HopProblem(kind="periodic", robot=R1, height=1.0, solver=spral))
    b = solve(HopProblem(kind="periodic", robot=R1, height=1.0))
    assert a.status == b.status == "solved"
    assert a.problem.solver.linear_solver == "spral"
    assert a.twr_cyc == pytest.approx(b.twr_cyc, rel=1e-7)
