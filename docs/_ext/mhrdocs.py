"""Sphinx helpers of the mhrtrajopt documentation (a local extension, loaded by ``conf.py``).

Directives
----------
``.. mhrtrajopt-api:: PACKAGE``
    The API reference of a package: its docstring, the names its ``__all__``
    exports (a table linking each to where it is documented), then one section
    per public submodule with that module's docstring and every name of its
    ``__all__``. A name is documented once, in the module that defines it;
    the other modules that export it list it as a link. For ``mhrtrajopt``
    itself only the plain modules beside the subpackages are included.
``.. mhrtrajopt-cli-help::``
    ``mhrtrajopt --help`` and the ``--help`` of every command, taken from the
    parser itself, so the page cannot fall behind the code.
``.. mhrtrajopt-provenance::``
    The defaults for the parameters the paper does not publish, with R1's
    value and the provenance from ``DEFAULT_PROVENANCE``.
"""

from __future__ import annotations

import ast
import functools
import importlib
import inspect
import pkgutil
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

ROOT_PACKAGE = "mhrtrajopt"
#: Longest ``repr`` of a module-level value shown beside its name.
MAX_VALUE_REPR = 60


# --------------------------------------------------------------------------
# which module documents which name
# --------------------------------------------------------------------------
def _is_private(module_name: str) -> bool:
    return any(part.startswith("_") for part in module_name.split("."))


@functools.lru_cache(maxsize=1)
def public_modules() -> tuple[str, ...]:
    """Every public module of the package that has an ``__all__``, in walk order."""
    root = importlib.import_module(ROOT_PACKAGE)
    names = [ROOT_PACKAGE]
    for info in pkgutil.walk_packages(root.__path__, ROOT_PACKAGE + "."):
        if not _is_private(info.name):
            names.append(info.name)
    return tuple(n for n in names if getattr(importlib.import_module(n), "__all__", None) is not None)


@functools.lru_cache(maxsize=None)
def _top_level_definitions(module_name: str) -> frozenset[str]:
    """Names a module's source binds at top level by ``def``, ``class`` or assignment (not by import)."""
    module = importlib.import_module(module_name)
    source = Path(inspect.getsourcefile(module)).read_text(encoding="utf-8")
    out = set()
    for node in ast.parse(source).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                out.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name))
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out.add(node.target.id)
    return frozenset(out)


def _defines(module_name: str, name: str) -> bool:
    return name in _top_level_definitions(module_name)


@functools.lru_cache(maxsize=None)
def home(module_name: str, name: str) -> str:
    """The module whose API section documents ``module_name.name``.

    That is the public module that defines the object (classes and functions
    by their ``__module__``, values by the module whose source assigns them);
    when the defining module is private, the first public module in walk
    order that exports the same object and is not a package.
    """
    obj = getattr(importlib.import_module(module_name), name)
    candidates = []
    origin = getattr(obj, "__module__", None) if (inspect.isclass(obj) or inspect.isroutine(obj)) else None
    if origin is not None and not _is_private(origin) and name in _all(origin):
        return origin
    for mod in public_modules():
        if name in _all(mod) and getattr(importlib.import_module(mod), name) is obj:
            candidates.append(mod)
            if origin is None and _defines(mod, name):
                return mod
    plain = [m for m in candidates if not hasattr(importlib.import_module(m), "__path__")]
    return (plain or candidates)[0]


def _all(module_name: str) -> tuple[str, ...]:
    return tuple(getattr(importlib.import_module(module_name), "__all__", ()) or ())


def modules_of_page(package: str) -> list[str]:
    """The modules an API page documents: the package and its public submodules (see the module docstring)."""
    mods = [m for m in public_modules() if m == package or m.startswith(package + ".")]
    if package == ROOT_PACKAGE:  # the subpackages have their own pages
        mods = [m for m in mods if m == package or (m.count(".") == 1 and not _is_package(m))]
    return mods


def _is_package(module_name: str) -> bool:
    return hasattr(importlib.import_module(module_name), "__path__")


# --------------------------------------------------------------------------
# reST generation
# --------------------------------------------------------------------------
def _directive_for(module_name: str, name: str) -> list[str]:
    obj = getattr(importlib.import_module(module_name), name)
    full = f"{module_name}.{name}"
    if inspect.isclass(obj) and issubclass(obj, BaseException):
        return [f".. autoexception:: {full}", "   :members:", "   :show-inheritance:"]
    if inspect.isclass(obj):
        lines = [f".. autoclass:: {full}", "   :members:"]
        import enum

        if issubclass(obj, enum.Enum):
            lines.append("   :undoc-members:")
        return lines
    if inspect.isroutine(obj):
        return [f".. autofunction:: {full}"]
    lines = [f".. autodata:: {full}"]
    if len(repr(obj)) > MAX_VALUE_REPR:
        lines.append("   :no-value:")
    return lines


def _underline(text: str, char: str) -> list[str]:
    return [text, char * len(text), ""]


def module_section(module_name: str, *, title_char: str) -> list[str]:
    """The reST of one module's section."""
    lines = _underline(f"``{module_name}``", title_char)
    lines += [f".. automodule:: {module_name}", "   :no-members:", ""]
    here = [n for n in _all(module_name) if home(module_name, n) == module_name]
    elsewhere = [n for n in _all(module_name) if home(module_name, n) != module_name]
    if elsewhere:
        if _is_package(module_name):
            lines += ["Exported here (each documented in its module below):", ""]
        else:
            lines += ["Also exported here:", ""]
        lines += [".. list-table::", "   :header-rows: 0", "   :widths: 40 60", ""]
        for n in elsewhere:
            target = home(module_name, n)
            lines += [f"   * - :py:obj:`{n} <{target}.{n}>`", f"     - from ``{target}``"]
        lines.append("")
    for n in here:
        lines += _directive_for(module_name, n) + [""]
    return lines


def api_page(package: str) -> list[str]:
    """The reST of a package's API page body (see :func:`modules_of_page`)."""
    lines: list[str] = []
    mods = modules_of_page(package)
    if package not in mods:
        raise ValueError(f"{package!r} is not a public module of {ROOT_PACKAGE} with an __all__")
    for mod in mods:
        lines += module_section(mod, title_char="-" if mod == package else "~")
    return lines


class ApiDirective(SphinxDirective):
    """``.. mhrtrajopt-api:: PACKAGE`` (see the module docstring)."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        package = self.arguments[0]
        for mod in modules_of_page(package):
            self.env.note_dependency(inspect.getsourcefile(importlib.import_module(mod)))
        node = nodes.section()
        node.document = self.state.document
        nested_parse_with_titles(self.state, StringList(api_page(package), source=f"<api {package}>"), node)
        return node.children


class CliHelpDirective(SphinxDirective):
    """``.. mhrtrajopt-cli-help::``: the ``--help`` text of ``mhrtrajopt`` and each command."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from mhrtrajopt.cli import COMMANDS, build_parser

        parser = build_parser()
        sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
        lines = _underline("``mhrtrajopt --help``", "~")
        lines += ["::", ""] + ["   " + s for s in parser.format_help().splitlines()] + [""]
        for name in COMMANDS:
            lines += _underline(f"``mhrtrajopt {name} --help``", "~")
            text = sub.choices[name].format_help()
            lines += ["::", ""] + ["   " + s for s in text.splitlines()] + [""]
        node = nodes.section()
        node.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source="<cli help>"), node)
        return node.children


class ProvenanceDirective(SphinxDirective):
    """``.. mhrtrajopt-provenance::``: the table of defaults and where they come from."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from mhrtrajopt.model import parameters
        from mhrtrajopt.model.parameters import DEFAULT_PROVENANCE, R1, R2

        units = getattr(parameters, "_FIELD_UNITS", {})
        lines = [".. list-table::", "   :header-rows: 1", "   :widths: 18 16 16 50", "",
                 "   * - field", "     - R1", "     - R2", "     - where the default comes from"]
        for name, why in DEFAULT_PROVENANCE.items():
            unit = units.get(name, "")
            lines += [f"   * - ``{name}``", f"     - {getattr(R1, name):.4g} {unit}",
                      f"     - {getattr(R2, name):.4g} {unit}", f"     - {why}"]
        node = nodes.container()
        self.state.nested_parse(StringList(lines, source="<provenance>"), self.content_offset, node)
        return node.children


def setup(app):
    app.add_directive("mhrtrajopt-api", ApiDirective)
    app.add_directive("mhrtrajopt-cli-help", CliHelpDirective)
    app.add_directive("mhrtrajopt-provenance", ProvenanceDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
