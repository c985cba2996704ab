"""The command line imports a command's machinery only when that command runs."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("numpy", "scipy.optimize", "control", "casadi", "matplotlib", "mhrtrajopt.studies.maps",
         "mhrtrajopt.steady.steady_state", "mhrtrajopt.ocp", "mhrtrajopt.sim.simulator")


def _modules_after(code: str) -> set[str]:
    script = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_building_the_parser_imports_no_heavy_module():
    loaded = _modules_after("import mhrtrajopt.cli\nmhrtrajopt.cli.build_parser()")
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_the_map_kinds_are_listed_without_the_sweep_machinery():
    loaded = _modules_after("from mhrtrajopt.studies.map_kinds import MAP_KINDS\nassert 'critical' in MAP_KINDS")
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))
    # the package's lazy re-exports still resolve
    loaded = _modules_after("from mhrtrajopt.steady import find_steady_state\nassert callable(find_steady_state)")
    assert "mhrtrajopt.steady.steady_state" in loaded


def test_a_map_kind_builds_through_the_registry():
    from mhrtrajopt.studies import maps
    from mhrtrajopt.studies.map_kinds import MAP_KINDS as LIGHT

    assert maps.MAP_KINDS is LIGHT and set(LIGHT) == {k.value for k in maps.MapKind}
    assert LIGHT["critical"].build.__name__ == "_build_critical" and hasattr(maps, "_build_critical")
