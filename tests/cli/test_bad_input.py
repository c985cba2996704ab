"""Bad command-line input is refused before any work: exit 2, one clear error line, no traceback, nothing written.

A property test drives :func:`mhrtrajopt.cli.main` in-process with generated bad values for every option
of every command: non-numbers and wrong types for numeric options, NaN/inf strings, out-of-range values,
and bad paths (a missing file, a folder where a file is needed, a file where a folder is needed, a path
under a file, a location nobody can write). Every example must be refused before the work starts, so
the test replaces the toolbox's work primitives (the simulator's phase integration, the NLP build and
IPOPT, the sweep engine, process pools, the least-squares fit, the controller design) with a function
that raises :class:`WorkStarted`: a bad input that slips through fails at once instead of running a
computation. Each example runs in a fresh folder (also the working folder, so default outputs land in
it) whose snapshot before and after must be equal.

The tests run as root, so a ``chmod``-read-only folder would still be writable: the unwritable output
location is a path in ``/sys`` or ``/proc`` (writable by nobody), beside "is a file" and "under a file".

Cases marked ``xfail(strict=True)`` are bad values that the named command still accepts on this branch;
their value validation belongs to that command's owner. They flip to passing when it is fixed (strict:
an unexpected pass is reported so the mark gets removed).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import hashlib
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mhrtrajopt.studies.calibration
import mhrtrajopt.studies.compare
import mhrtrajopt.studies.frontier
import mhrtrajopt.studies.maps
import mhrtrajopt.paper.run
import mhrtrajopt.paper.sections
import mhrtrajopt.sweep.engine
import mhrtrajopt.control
import mhrtrajopt.design.sizing
import mhrtrajopt.ocp.builder
import mhrtrajopt.ocp.solve_file
import mhrtrajopt.ocp.solve
import mhrtrajopt.sim.integration
import mhrtrajopt.sim.simulator
from mhrtrajopt import errors
from mhrtrajopt.cli import COMMANDS, main

PROBLEM = 'name = "p"\nkind = "periodic"\nrobot = "R1"\nheight = 1.0\n'


class WorkStarted(Exception):
    """Raised by the patched work primitives: the command started computing on bad input."""


def _work_started(*args, **kwargs):
    raise WorkStarted("the command started its work on a bad input")


#: (module, attribute) of every primitive the commands' work goes through; each is replaced
#: wherever a ``mhrtrajopt`` module bound it by name.
_WORK = [
    (mhrtrajopt.sim.integration, "integrate_phase"),
    (mhrtrajopt.ocp.builder, "build_nlp"),
    (mhrtrajopt.sweep.engine, "run_sweep"),
    (mhrtrajopt.studies.calibration, "least_squares"),
    (mhrtrajopt.control, "design_controller"),
]


@pytest.fixture
def no_work(monkeypatch):
    import casadi

    for module, name in _WORK:
        original = getattr(module, name)
        for mod in list(sys.modules.values()):
            if getattr(mod, "__name__", "").startswith("mhrtrajopt") and getattr(mod, name, None) is original:
                monkeypatch.setattr(mod, name, _work_started)
    monkeypatch.setattr(casadi, "nlpsol", _work_started)
    monkeypatch.setattr(concurrent.futures.ProcessPoolExecutor, "__init__", _work_started)


# --------------------------------------------------------------------------
# the folder each example runs in
# --------------------------------------------------------------------------
@dataclass
class Workspace:
    root: Path

    @property
    def file(self) -> Path:
        return self.root / "a_file.toml"

    @property
    def folder(self) -> Path:
        return self.root / "a_folder"

    def snapshot(self) -> dict[str, str]:
        out = {}
        for dirpath, dirnames, filenames in os.walk(self.root):
            for d in dirnames:
                out[os.path.relpath(os.path.join(dirpath, d), self.root)] = "dir"
            for f in filenames:
                p = os.path.join(dirpath, f)
                out[os.path.relpath(p, self.root)] = hashlib.sha256(Path(p).read_bytes()).hexdigest()
        return out


@contextlib.contextmanager
def workspace():
    with tempfile.TemporaryDirectory(prefix="mhr-bad-input-") as tmp:
        ws = Workspace(Path(tmp))
        ws.file.write_text("x = 1\n")
        ws.folder.mkdir()
        (ws.root / "problem.toml").write_text(PROBLEM)
        cwd = os.getcwd()
        os.chdir(ws.root)
        try:
            yield ws
        finally:
            os.chdir(cwd)


# --------------------------------------------------------------------------
# bad values
# --------------------------------------------------------------------------
def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


# "--" is left out: it is argparse's end-of-options marker, and Python 3.11's argparse drops it even
# from "--option=--" (the option then gets an empty list without type conversion).
NON_NUMBERS = st.one_of(
    st.sampled_from(["", "abc", "1,5", "1..2", "one", "0x10", "1e", "2m", "½", "True", "None", "[1]"]),
    st.text(alphabet=st.characters(codec="ascii", categories=("L", "P", "S")), min_size=1, max_size=6)
    .filter(lambda s: s != "--" and not _is_float(s)),
)
NON_FINITE = st.sampled_from(["nan", "NaN", "-nan", "inf", "-inf", "+Infinity", "1e999", "-1e999"])
NON_INTEGERS = st.one_of(NON_NUMBERS, NON_FINITE, st.sampled_from(["1.5", "2.0", "1e3", "0.1"]),
                         st.floats(allow_nan=False, allow_infinity=False).filter(lambda v: v != int(v)).map(repr))
NON_POSITIVE = st.one_of(st.just("0"), st.just("-0.0"),
                         st.floats(max_value=0.0, allow_nan=False, allow_infinity=False).map(repr))
NEGATIVE = st.floats(max_value=-1e-6, allow_nan=False, allow_infinity=False).map(repr)
NON_POSITIVE_INT = st.integers(max_value=0).map(str)


def bad_positive_float() -> st.SearchStrategy[str]:
    return st.one_of(NON_NUMBERS, NON_FINITE, NON_POSITIVE)


def bad_count() -> st.SearchStrategy[str]:
    """Bad values of an integer >= 1 (hops, workers, evaluation limits)."""
    return st.one_of(NON_INTEGERS, NON_POSITIVE_INT)


def bad_choice(valid: tuple[str, ...]) -> st.SearchStrategy[str]:
    return st.text(alphabet=st.characters(codec="ascii", categories=("L", "N")), min_size=1, max_size=5) \
        .filter(lambda s: s not in valid and s.upper() not in valid)


# paths, as functions of the workspace
MISSING_FILE = lambda ws: ws.root / "missing.toml"  # noqa: E731
FOLDER_FOR_FILE = lambda ws: ws.folder  # noqa: E731
FILE_UNDER_FILE = lambda ws: ws.file / "x.toml"  # noqa: E731
FILE_FOR_FOLDER = lambda ws: ws.file  # noqa: E731
FOLDER_UNDER_FILE = lambda ws: ws.file / "out"  # noqa: E731
DEEP_UNDER_FILE = lambda ws: ws.file / "a" / "b"  # noqa: E731
UNWRITABLE_SYS = lambda ws: Path("/sys/mhrtrajopt-test-out")  # noqa: E731  (EACCES, even for root)
UNWRITABLE_PROC = lambda ws: Path("/proc/mhrtrajopt-test/out")  # noqa: E731  (ENOENT, even for root)

BAD_INPUT_FILE = st.sampled_from([MISSING_FILE, FOLDER_FOR_FILE, FILE_UNDER_FILE])
BAD_OUTPUT_DIR = st.sampled_from([FILE_FOR_FOLDER, FOLDER_UNDER_FILE, DEEP_UNDER_FILE, UNWRITABLE_SYS,
                                  UNWRITABLE_PROC])


@dataclass(frozen=True)
class Case:
    """Bad values of one option of one command; ``base`` makes every other argument valid and cheap."""

    command: str
    option: str  # "--name", or "" for the first positional argument
    values: st.SearchStrategy
    base: tuple[str, ...] = ()
    xfail: str = ""

    def argv(self, ws: Workspace, value) -> tuple[list[str], str]:
        text = str(value(ws)) if callable(value) else value
        head = [self.command, *self.base]
        if not self.option:
            return head[:1] + [text] + head[1:], text
        return head + [f"{self.option}={text}"], text

    @property
    def id(self) -> str:
        return f"{self.command}{self.option or '-positional'}"


SIM = ("--hops", "1")
MAP = ("equilibrium", "--workers", "1", "--no-progress")
SOLVE = ("problem.toml",)

CASES = [
    # simulate
    Case("simulate", "--robot", BAD_INPUT_FILE, SIM),
    Case("simulate", "--out", BAD_OUTPUT_DIR, SIM),
    Case("simulate", "--drop-height", bad_positive_float(), SIM),
    Case("simulate", "--hops", bad_count()),
    Case("simulate", "--alpha-p", st.one_of(NON_NUMBERS, NON_FINITE, NEGATIVE), SIM),
    Case("simulate", "--theta0", st.one_of(NON_NUMBERS, NON_FINITE), SIM),
    Case("simulate", "--strategy", bad_choice(("C0", "C1", "C2", "C3")), SIM),
    # solve
    Case("solve", "", BAD_INPUT_FILE),
    Case("solve", "--out", BAD_OUTPUT_DIR, SOLVE),
    Case("solve", "--heights", st.one_of(NON_NUMBERS.filter(lambda s: "," not in s), NON_FINITE, NON_POSITIVE,
                                         st.sampled_from(["1,abc", "1,,x", "1.5,nan", "2,-1"])), SOLVE),
    # calibrate
    Case("calibrate", "--out", BAD_OUTPUT_DIR),
    Case("calibrate", "--robots-dir", BAD_OUTPUT_DIR),
    Case("calibrate", "--max-nfev", bad_count()),
    Case("calibrate", "--robot", bad_choice(("R1", "R2", "both"))),
    # compare
    Case("compare", "--robot", BAD_INPUT_FILE),
    Case("compare", "--out", BAD_OUTPUT_DIR),
    Case("compare", "--heights", bad_positive_float()),
    Case("compare", "--map-heights", bad_positive_float()),
    Case("compare", "--curve-heights", bad_positive_float()),
    Case("compare", "--map-alpha-step", st.one_of(NON_NUMBERS, NON_FINITE, NON_POSITIVE,
                                                  st.floats(min_value=95.001, max_value=1e9).map(repr))),
    Case("compare", "--alpha-p", st.one_of(NON_NUMBERS.filter(lambda s: s != "alpha_r*"), NON_FINITE, NEGATIVE)),
    # map
    Case("map", "", bad_choice(("equilibrium", "critical", "frontier"))),
    Case("map", "--robot", BAD_INPUT_FILE, MAP),
    Case("map", "--out", BAD_OUTPUT_DIR, MAP),
    Case("map", "--cache", BAD_OUTPUT_DIR, MAP),
    Case("map", "--workers", bad_count(), ("equilibrium", "--no-progress")),
    # tune
    Case("tune", "--robot", BAD_INPUT_FILE, ("--no-optimal",)),
    Case("tune", "--spec", BAD_INPUT_FILE, ("--no-optimal",)),
    Case("tune", "--optimal", BAD_INPUT_FILE),
    Case("tune", "--out", BAD_OUTPUT_DIR, ("--no-optimal",)),
    Case("tune", "--hops", bad_count(), ("--no-optimal",)),
    Case("tune", "--workers", bad_count(), ("--no-optimal",)),
    # design
    Case("design", "--robot", BAD_INPUT_FILE),
    Case("design", "--out", BAD_OUTPUT_DIR),
    *[Case("design", opt, bad_positive_float()) for opt in (
        "--tube-od", "--tube-wall", "--tube-length", "--youngs-modulus", "--length-factor", "--tube-density",
        "--foot-compression", "--band-rest-length", "--hop-heights")],
    # reproduce
    Case("reproduce", "--out", BAD_OUTPUT_DIR, ("--quick",)),
    Case("reproduce", "--workers", bad_count(), ("--quick",)),
    Case("reproduce", "--section", bad_choice(tuple(mhrtrajopt.paper.registry.SECTIONS)), ("--quick",)),
]


def _params() -> list:
    return [pytest.param(case, id=case.id,
                         marks=[pytest.mark.xfail(strict=True, reason=case.xfail)] if case.xfail else [])
            for case in CASES]


def test_every_command_has_bad_input_cases() -> None:
    assert {c.command for c in CASES} == set(COMMANDS)


def _names_option_or_value(line: str, option: str, text: str) -> bool:
    """The error line names the option (or its field) or shows the bad value (as typed or as a number)."""
    names = {text, repr(text)}
    if option:
        names |= {option, option.lstrip("-").replace("-", "_")}
    if _is_float(text):
        names |= {format(float(text), "g"), repr(float(text))}
    return any(n and n in line for n in names)


def run_main(argv: list[str], capsys) -> tuple[int, str, str]:
    capsys.readouterr()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse refuses a value before the command runs
        code = exc.code
    except WorkStarted:
        pytest.fail(f"mhrtrajopt {' '.join(argv[:1])}: the work started on bad input {argv!r}")
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("case", _params())
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_bad_input_is_refused_before_any_work(case: Case, data, capsys, no_work) -> None:
    value = data.draw(case.values, label=case.id)
    with workspace() as ws:
        argv, text = case.argv(ws, value)
        before = ws.snapshot()
        code, out, err = run_main(argv, capsys)
        after = ws.snapshot()
    assert "Traceback" not in err + out
    assert code == 2, (argv, code, err)
    errors = [line for line in err.splitlines() if ": error: " in line]
    assert len(errors) == 1, err
    assert errors[0].startswith(f"mhrtrajopt {case.command}: error: "), err
    assert _names_option_or_value(errors[0], case.option, text), errors[0]
    assert after == before, "files were written or changed"


# --------------------------------------------------------------------------
# the exit-status contract of cli.main (README "Exit status", mhrtrajopt --help)
# --------------------------------------------------------------------------
def _raiser(exc: BaseException) -> Callable:
    def run(args):
        raise exc
    return run


@pytest.mark.parametrize("exc, code", [
    (None, 0),
    (errors.InvalidInput("--x = 1 is not allowed"), 2),
    (errors.OutputPathError("--out 'f' is a file"), 2),
    (errors.OCPFailure("IPOPT: infeasible"), 1),
    (errors.VerificationFailed("apex error 39 mm > 5 mm"), 1),
    (errors.CheckFailed("margin 20 deg < 45 deg"), 1),
    (errors.Unreachable("no hop at 100 m"), 1),
    (OSError(28, "No space left on device", "out/x.json"), 1),
    (KeyboardInterrupt(), 130),
])
def test_exit_status_contract(exc, code, capsys, monkeypatch) -> None:
    import mhrtrajopt.cli.design as design_cli

    monkeypatch.setattr(design_cli, "run", (lambda args: 0) if exc is None else _raiser(exc))
    assert main(["design"]) == code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if code:
        assert len(err.strip().splitlines()) == 1 and err.startswith("mhrtrajopt design: ")


def test_exit_statuses_are_documented(capsys) -> None:
    from mhrtrajopt.cli import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE

    assert (EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED) == (0, 1, 2, 130)
    with pytest.raises(SystemExit):
        main(["--help"])
    epilog = " ".join(capsys.readouterr().out.split())
    for text in ("0 ok", "1 a solve, verification or check failed", "2 bad usage or input", "130 interrupted"):
        assert text in epilog
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    section = readme.split("## Exit status", 1)[1].split("\n## ", 1)[0]
    for status in ("| 0 |", "| 1 |", "| 2 |", "| 130 |"):
        assert status in section
    assert readme.index("## Exit status") < readme.index("## What it is")
