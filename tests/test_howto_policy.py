"""The Python examples of docs/howto/policy.rst run and say what the page says they print."""

import contextlib
import io
import re
from pathlib import Path

import pytest

from mhrtrajopt.sim import compiled

PAGE = Path(__file__).resolve().parents[1] / "docs" / "howto" / "policy.rst"
_BLOCK = re.compile(r"^\.\. code-block:: python\n\n((?:   .*\n|\n)+)", re.MULTILINE)


def _blocks() -> list[str]:
    blocks = [re.sub(r"^   ", "", b, flags=re.MULTILINE) for b in _BLOCK.findall(PAGE.read_text(encoding="utf-8"))]
    assert len(blocks) == 2, f"{PAGE.name}: expected its two examples, found {len(blocks)}"
    return blocks


@pytest.mark.parametrize("index, integrator", [(0, "scipy"), (1, "compiled")], ids=["function", "threshold-law"])
def test_the_policy_howto_examples_run_on_the_integrator_they_name(index, integrator):
    if integrator == "compiled" and isinstance(compiled.library(__import__("mhrtrajopt.model").model.R1.model), str):
        pytest.skip("no working C compiler: only the SciPy path exists here")
    code = _blocks()[index]
    assert f'# "{integrator}"' in code
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, f"{PAGE.name} example {index + 1}", "exec"), {})
    h_r, ran = out.getvalue().split()
    assert ran == integrator and 0.05 < float(h_r) < 3.0
