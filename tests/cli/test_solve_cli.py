"""``mhrtrajopt solve``: true success signals, bad input refused before the work, no stale outputs (issue 11)."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from mhrtrajopt.cli import main

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = ROOT / "problems"
COARSE = 'kind = "periodic"\nheight = 2.0\n[transcription.intervals]\ndrop = 2\nstance = 2\nrebound = 2\n'
UNREACHABLE = 'kind = "periodic"\nrobot = "R1"\nheight = 3.0\nalpha_max_pct = 60\n[solver]\nmax_iter = 60\n'


def _file(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _outputs(folder):
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


def test_an_optimum_that_fails_verification_exits_1_and_says_which_check(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["solve", str(_file(tmp_path, COARSE)), "--out", str(out), "--no-animation"]) == 1
    printed = capsys.readouterr().out
    assert "verification failed" in printed and "apex height error" in printed and "(tolerance 5 mm)" in printed
    data = json.loads((out / "solution.json").read_text())
    assert data["status"] == "verification_failed" and data["failure"]
    checks = {c["name"]: c for c in data["verification"]["checks"]}
    assert set(checks) == {"completed", "apex_height_error", "phase_time_error", "dense_violation",
                           "ledger_residual_optimal", "ledger_residual_simulated"}
    assert not checks["apex_height_error"]["passed"] and checks["apex_height_error"]["value"] > 5e-3
    assert all({"value", "tolerance", "passed", "unit"} <= set(c) for c in checks.values())
    assert not (out / "comparison.json").exists()  # no comparison for an optimum that does not re-verify
    n = int(printed.split("wrote ")[1].split(" files")[0])
    assert n == len(_outputs(out))


def test_an_incomplete_re_simulation_is_no_success(tmp_path, capsys, monkeypatch):
    # the case (mu_friction = 0 made the simulator stop the playback): the simulator gives up here
    from mhrtrajopt.ocp import verify
    from mhrtrajopt.sim.simulator import SimulationOptions

    monkeypatch.setattr(verify, "SimulationOptions", lambda: SimulationOptions(max_phase_time=0.3))
    out = tmp_path / "o"
    assert main(["solve", str(PROBLEMS / "r1_periodic_2m.toml"), "--out", str(out), "--no-animation"]) == 1
    printed = capsys.readouterr().out
    assert "nan" not in printed and "did not complete" in printed
    assert json.loads((out / "solution.json").read_text())["status"] == "verification_failed"


def test_a_failed_solve_leaves_no_stale_success(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["solve", str(PROBLEMS / "r1_periodic_1m.toml"), "--out", str(out), "--no-animation",
                 "--no-compare"]) == 0
    assert json.loads((out / "solution.json").read_text())["status"] == "solved"
    (out / "notes.txt").write_text("mine")
    bad = _file(tmp_path, UNREACHABLE)
    assert main(["solve", str(bad), "--out", str(out), "--no-compare"]) == 1
    assert _outputs(out) == ["notes.txt"]  # the previous run's solution and figures are gone, the user's file kept
    assert main(["solve", str(bad), "--out", str(out), "--no-compare", "--save-failed"]) == 1
    assert json.loads((out / "solution.json").read_text())["status"] == "failed"
    assert not (out / "states.png").exists()
    printed = capsys.readouterr().out
    assert f"wrote {len(_outputs(out)) - 1} files" in printed  # solution.json and the three CSVs, not notes.txt


def test_a_folder_from_before_manifests_loses_its_stale_solution(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "solution.json").write_text('{"status": "solved"}\n')
    (out / "states.png").write_bytes(b"old")
    assert main(["solve", str(_file(tmp_path, UNREACHABLE)), "--out", str(out), "--no-compare"]) == 1
    assert _outputs(out) == []


def test_an_output_folder_that_cannot_be_written_is_refused_before_solving(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["solve", str(PROBLEMS / "r1_periodic_1m.toml"), "--out", str(blocker / "o")]) == 2
    captured = capsys.readouterr()
    assert "--out" in captured.err and "problem r1_periodic_1m" not in captured.out  # nothing was solved


@pytest.mark.parametrize(
    "heights, problem, fragment",
    [
        ("1,abc", "r1_periodic_1m.toml", "--heights '1,abc': 'abc' is not a number"),
        ("1,,2", "r1_periodic_1m.toml", "--heights '1,,2': '' is not a number"),
        ("1,inf", "r1_periodic_1m.toml", "--heights: inf is not allowed"),
        ("1,-2", "r1_periodic_1m.toml", "--heights: -2.0 is not allowed"),
        ("1.2", "r1_transition_1m_to_1.5m.toml", "--heights: continuation over height needs kind 'periodic'"),
    ],
)
def test_bad_heights_name_the_option_and_nothing_is_solved(tmp_path, capsys, heights, problem, fragment):
    out = tmp_path / "o"
    assert main(["solve", str(PROBLEMS / problem), "--out", str(out), "--heights", heights]) == 2
    captured = capsys.readouterr()
    assert fragment in captured.err and captured.out == ""
    assert not out.exists()


@pytest.mark.parametrize("absolute", [False, True], ids=["dot-dot", "absolute"])
def test_a_name_that_would_escape_out_is_refused(tmp_path, capsys, monkeypatch, absolute):
    work = tmp_path / "work" / "dir"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    target = tmp_path / "escaped"  # where out/<name> would land
    name = str(target) if absolute else "../../../escaped"
    path = _file(tmp_path, f'name = "{name}"\nkind = "periodic"\nheight = 1.0\n')
    assert main(["solve", str(path), "--no-compare", "--no-animation"]) == 2
    assert "name" in capsys.readouterr().err
    assert not (work / "out").exists() and not target.exists()


def test_thrust_off_everywhere_is_refused_with_the_reason(tmp_path, capsys):
    path = _file(tmp_path, 'kind = "periodic"\nheight = 1.0\n[thrust_enabled]\ndrop = false\nstance = false\n'
                           'rebound = false\n')
    assert main(["solve", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "nothing supplies it" in err and "Try more intervals" not in err


@pytest.mark.slow
def test_an_energy_problem_is_summarised_on_energy_and_every_file_is_counted(tmp_path, capsys):
    path = _file(tmp_path, 'kind = "periodic"\nheight = 2.0\nobjective = "electrical_energy"\n', "energy.toml")
    out = tmp_path / "o"
    assert main(["solve", str(path), "--out", str(out), "--no-animation", "--heights", "1.5"]) == 0
    printed = capsys.readouterr().out
    assert "best prescribed strategy (electrical energy per hop)" in printed
    assert "beside it, TWR_cyc" in printed
    assert "h = 1.5 m: solved, electrical energy per hop" in printed and "apex height error" in printed
    files = _outputs(out)
    assert {"comparison.png", "efficiency.png", "efficiency.csv", "solution.json"} <= set(files)
    assert f"wrote {len(files)} files" in printed  # comparison and efficiency files included
    manifest = json.loads((out / ".mhrtrajopt-manifest.json").read_text())["files"]
    assert sorted(manifest) == files


@pytest.mark.slow
def test_ctrl_c_inside_ipopt_exits_130_without_a_traceback(tmp_path):
    # print_level = 5 makes IPOPT print its problem statistics when it starts and a line per iteration: the
    # signal is sent at the third iteration, so it lands inside IPOPT (this infeasible problem takes ~60
    # iterations; a fixed delay after the statistics landed after IPOPT once the toolbox started faster)
    path = _file(tmp_path, UNREACHABLE.replace("max_iter = 60", "max_iter = 3000\nprint_level = 5")
                 + "[transcription.intervals]\ndrop = 30\nstance = 20\nrebound = 30\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    env.pop("MHRTRAJOPT_TRACEBACK", None)
    proc = subprocess.Popen([sys.executable, "-u", "-m", "mhrtrajopt", "solve", str(path), "--out",
                             str(tmp_path / "o"), "--no-compare"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    try:
        seen = []
        for line in proc.stdout:
            seen.append(line)
            first = line.split()[0].rstrip("r") if line.split() else ""
            if any("Total number of variables" in s for s in seen) and first.isdigit() and int(first) >= 3:
                proc.send_signal(signal.SIGINT)
                break
        rest, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert any("Total number of variables" in s for s in seen), "".join(seen)
    assert proc.returncode == 130, (rest, err)
    assert "Traceback" not in err and "interrupted" in err
    assert "Try more intervals" not in rest + err and "solve failed" not in rest


def test_verbose_prints_ipopts_iterations_and_solver_ipopt_options_pass_through(tmp_path, capsys):
    from mhrtrajopt.cli import main

    problem = tmp_path / "p.toml"
    problem.write_text('kind = "periodic"\nheight = 1.0\n[solver]\nmax_iter = 4\n[solver.ipopt]\nmax_cpu_time = 100.0\n')
    code = main(["solve", str(problem), "--out", str(tmp_path / "o"), "--no-animation", "--no-compare", "--verbose"])
    out = capsys.readouterr().out
    assert "iter    objective    inf_pr" in out  # IPOPT's own table
    assert code == 1 and "Maximum_Iterations_Exceeded" in out  # the [solver] max_iter of 4 reached IPOPT
    bad = tmp_path / "bad.toml"
    bad.write_text('kind = "periodic"\nheight = 1.0\n[solver.ipopt]\nno_such_option = 1\n')
    assert main(["solve", str(bad), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "No such IPOPT option: no_such_option" in err and not (tmp_path / "b").exists()
