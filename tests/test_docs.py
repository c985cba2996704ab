"""The documentation builds without a warning, covers every public name, runs the gallery and draws its figures.

One Sphinx build (``sphinx-build -W --keep-going -b html``) of a copy of
``docs/``, ``examples/`` and ``problems/`` in a temporary folder serves every
test here. The build needs the ``docs`` extra (``pip install '.[docs]'``);
without it the module is skipped.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import pkgutil
import re
import runpy
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS_REQUIREMENTS = ("sphinx", "numpydoc", "sphinx_gallery")
_missing = [name for name in DOCS_REQUIREMENTS if importlib.util.find_spec(name) is None]
if _missing:
    pytest.skip(f"the docs extra is not installed ({', '.join(_missing)} missing); "
                "pip install '.[docs]' to build and check the documentation", allow_module_level=True)

pytestmark = pytest.mark.slow

_ID = re.compile(r'\bid="([^"]+)"')
_HREF = re.compile(r'\bhref="[^"#]*#([^"]+)"')


@pytest.fixture(scope="module")
def built_docs(tmp_path_factory) -> Path:
    """Build the documentation once, warnings as errors; returns the HTML folder."""
    root = tmp_path_factory.mktemp("docs_build")
    src = root / "src"
    ignore = shutil.ignore_patterns("_build", "auto_examples", "sg_execution_times.rst", "__pycache__")
    for folder in ("docs", "examples", "problems"):
        shutil.copytree(REPO / folder, src / folder, ignore=ignore)
    html = root / "html"
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]))
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q", str(src / "docs"), str(html)],
        cwd=root, env=env, capture_output=True, text=True, timeout=1800,
    )
    assert proc.returncode == 0, f"sphinx-build -W failed (exit {proc.returncode}):\n{proc.stderr[-6000:]}"
    return html


def _modules_with_all() -> list[str]:
    """Every module of the package with an ``__all__`` (private modules included)."""
    import mhrtrajopt

    names = ["mhrtrajopt"] + [info.name for info in pkgutil.walk_packages(mhrtrajopt.__path__, "mhrtrajopt.")
                              if not info.name.endswith("__main__")]
    return [n for n in names if getattr(importlib.import_module(n), "__all__", None) is not None]


def _is_private(module: str) -> bool:
    return any(part.startswith("_") for part in module.split("."))


def _api_pages(html: Path) -> dict[Path, str]:
    pages = {p: p.read_text(encoding="utf-8") for p in sorted((html / "api").glob("*.html"))}
    assert pages, "no API pages were built"
    return pages


def test_docs_build_without_warnings(built_docs):
    # the fixture asserts the exit status of the -W build; the landing pages must be there
    for page in ("index", "getting-started", "model", "cli", "howto/index", "api/index", "auto_examples/index"):
        assert (built_docs / f"{page}.html").is_file(), f"{page}.html was not built"


def test_every_public_name_is_in_the_api_reference(built_docs):
    pages = _api_pages(built_docs)
    ids_by_page = {p: set(_ID.findall(text)) for p, text in pages.items()}
    all_ids = set().union(*ids_by_page.values())
    page_of_module = {}
    for page, ids in ids_by_page.items():
        for i in ids:
            if i.startswith("module-"):
                page_of_module[i[len("module-"):]] = page

    resolved: dict[str, list[tuple[str, object]]] = {}  # name -> [(id "module.name", object)]
    for i in all_ids:
        mod, _, name = i.rpartition(".")
        if not mod.startswith("mhrtrajopt"):
            continue
        try:
            module = importlib.import_module(mod)
        except ImportError:  # an attribute's id ("module.Class.attr"): not a module-level name
            continue
        if hasattr(module, name):
            resolved.setdefault(name, []).append((i, getattr(module, name)))

    def documented_as(obj, name: str) -> list[str]:
        """Ids ``X.name`` in the API pages whose object ``X.name`` is ``obj``."""
        return [i for i, other in resolved.get(name, ()) if other is obj]

    missing, checked = [], 0
    for module_name in _modules_with_all():
        module = importlib.import_module(module_name)
        if not _is_private(module_name) and module_name not in page_of_module:
            missing.append(f"module {module_name}: no section in the API pages")
            continue
        for name in module.__all__:
            checked += 1
            obj = getattr(module, name)
            targets = documented_as(obj, name)
            if not targets:
                missing.append(f"{module_name}.{name}: documented nowhere in the API pages")
                continue
            if _is_private(module_name):
                continue  # a private module has no section; its names are documented where they are public
            page = page_of_module[module_name]
            links = set(_HREF.findall(pages[page]))
            if f"{module_name}.{name}" not in ids_by_page[page] and not links & set(targets):
                missing.append(f"{module_name}.{name}: its module's page ({page.name}) neither documents "
                               f"nor links it")
    assert checked > 0
    assert not missing, f"{len(missing)} of {checked} public names are missing:\n" + "\n".join(missing)


def test_gallery_runs_every_example(built_docs):
    conf = runpy.run_path(str(REPO / "docs" / "conf.py"))
    not_executed = set(conf["NOT_EXECUTED"])
    examples = sorted(p.stem for p in (REPO / "examples").glob("*.py"))
    assert examples, "examples/ has no scripts"
    for name in examples:
        page = built_docs / "auto_examples" / f"{name}.html"
        assert page.is_file(), f"the gallery has no page for examples/{name}.py"
        text = page.read_text(encoding="utf-8")
        if f"{name}.py" in not_executed:
            continue
        # sphinx-gallery puts what an executed script printed in a "script-out" block
        assert "sphx-glr-script-out" in text, f"examples/{name}.py was not run by the docs build"


def test_model_page_draws_its_figures(built_docs):
    figures = sorted(p.stem for p in (REPO / "docs" / "figures").glob("*.py"))
    assert figures
    text = (built_docs / "model.html").read_text(encoding="utf-8")
    for name in figures:
        assert (built_docs / "_images" / f"{name}.png").is_file(), f"figures/{name}.py drew no image"
        assert f"{name}.png" in text, f"model.html does not show figures/{name}.py"


def test_cli_page_has_every_command(built_docs):
    from mhrtrajopt.cli import COMMANDS

    text = (built_docs / "cli.html").read_text(encoding="utf-8")
    for command in COMMANDS:
        assert f"usage: mhrtrajopt {command}" in text, f"cli.html lacks the usage line of {command!r}"

