"""The README's Python snippets run as written (from a folder holding the repository's problems/).

A snippet that takes minutes (the whole controller design) is compiled and its imports run; every other
snippet is executed in a fresh namespace, in a temporary working folder.
"""

import ast
import os
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SNIPPETS = re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text(), flags=re.S)
#: snippets whose full run takes minutes: only compiled, their imports run
LONG = ("design_controller(",)


def test_the_readme_has_python_snippets():
    assert len(SNIPPETS) >= 4


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(SNIPPETS)))
def test_readme_snippet_runs(index, tmp_path, monkeypatch):
    code = SNIPPETS[index]
    tree = ast.parse(code)  # every snippet at least compiles
    monkeypatch.chdir(tmp_path)
    os.symlink(REPO / "problems", tmp_path / "problems")
    if any(marker in code for marker in LONG):
        imports = ast.Module([n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))], type_ignores=[])
        exec(compile(imports, f"README snippet {index}", "exec"), {})
        return
    exec(compile(tree, f"README snippet {index}", "exec"), {"__name__": "__readme__"})
