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
import os
import pkgutil
import re
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

ROOT_PACKAGE = "mhrtrajopt"
#: Longest ``repr`` of a module-level value shown beside its name.
MAX_VALUE_REPR = 60
#: Line width of the command-line help on the CLI page [characters].
HELP_WIDTH = 88


# --------------------------------------------------------------------------
# which module documents which name
# --------------------------------------------------------------------------
def _is_private(module_name: str) -> bool:
    return any(part.startswith("_") for part in module_name.split("."))


def _walk() -> list[str]:
    """Every module of the package but ``__main__`` (importing that one would run the command line)."""
    root = importlib.import_module(ROOT_PACKAGE)
    return [info.name for info in pkgutil.walk_packages(root.__path__, ROOT_PACKAGE + ".")
            if info.name.rpartition(".")[2] != "__main__"]


@functools.lru_cache(maxsize=1)
def public_modules() -> tuple[str, ...]:
    """Every public module of the package that has an ``__all__``, in walk order."""
    names = [ROOT_PACKAGE] + [n for n in _walk() if not _is_private(n)]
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
    if origin is not None and not _is_private(origin) and getattr(importlib.import_module(origin), name, None) is obj:
        return origin
    for mod in _all_public_modules():
        if getattr(importlib.import_module(mod), name, None) is not obj:
            continue
        if name in _all(mod):
            candidates.append(mod)
        if origin is None and _defines(mod, name):
            return mod  # the module whose source assigns the value, listed in its __all__ or not
    plain = [m for m in candidates if not hasattr(importlib.import_module(m), "__path__")]
    return (plain or candidates)[0]


@functools.lru_cache(maxsize=1)
def _all_public_modules() -> tuple[str, ...]:
    """Every public module of the package, with or without an ``__all__``."""
    return tuple(n for n in [ROOT_PACKAGE, *_walk()] if not _is_private(n))


@functools.lru_cache(maxsize=1)
def documented_here() -> dict[str, tuple[str, ...]]:
    """Module -> the names its section documents: every exported name whose :func:`home` it is.

    A module's own ``__all__`` order comes first, then names it defines that only other modules export.
    """
    out: dict[str, list[str]] = {}
    for mod in public_modules():
        for n in _all(mod):
            out.setdefault(home(mod, n), [])
    for mod in public_modules():
        for n in _all(mod):
            if home(mod, n) == mod and n not in out[mod]:
                out[mod].append(n)
    for mod in public_modules():
        for n in _all(mod):
            h = home(mod, n)
            if n not in out[h]:
                out[h].append(n)
    return {k: tuple(v) for k, v in out.items()}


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
    source = _defining_module(module_name, name)
    if source != module_name:  # re-exported from a private module: autodoc would miss its doc comment
        lines = [f".. py:data:: {name}", f"   :module: {module_name}"]
        if len(repr(obj)) <= MAX_VALUE_REPR:
            lines.append(f"   :value: {obj!r}")
        return lines + [""] + ["   " + line for line in _attr_doc(source, name)]
    lines = [f".. autodata:: {full}"]
    if len(repr(obj)) > MAX_VALUE_REPR:
        lines.append("   :no-value:")
    return lines


def _defining_module(module_name: str, name: str) -> str:
    """The module (private ones included) whose source assigns the value ``module_name.name``."""
    obj = getattr(importlib.import_module(module_name), name)
    if _defines(module_name, name):
        return module_name
    for mod in _walk():
        if getattr(importlib.import_module(mod), name, None) is obj and _defines(mod, name):
            return mod
    return module_name


def _attr_doc(module_name: str, name: str) -> list[str]:
    """The ``#:`` doc comment of a module-level value."""
    from sphinx.pycode import ModuleAnalyzer

    return list(ModuleAnalyzer.for_module(module_name).find_attr_docs().get(("", name), []))


def summary(module_name: str, name: str) -> str:
    """The first sentence of the documentation of ``module_name.name`` (one line of reST)."""
    obj = getattr(importlib.import_module(module_name), name)
    doc = ""
    if inspect.isclass(obj) or inspect.isroutine(obj):
        doc = inspect.getdoc(obj) or ""
    else:
        doc = "\n".join(_attr_doc(_defining_module(module_name, name), name))
    paragraph = " ".join(doc.strip().split("\n\n")[0].split())
    for match in re.finditer(r"\. ", paragraph):  # the first full stop outside literals and brackets
        head = paragraph[:match.start()]
        if (head.count("``") % 2 == 0 and head.count("(") == head.count(")")
                and not head.endswith(("e.g", "i.e", "cf", "vs"))):
            return head + "."
    return paragraph


def _underline(text: str, char: str) -> list[str]:
    return [text, char * len(text), ""]


def module_section(module_name: str, *, title_char: str) -> list[str]:
    """The reST of one module's section."""
    lines = _underline(f"``{module_name}``", title_char)
    lines += [f".. automodule:: {module_name}", "   :no-members:", ""]
    here = documented_here().get(module_name, ())
    elsewhere = [n for n in _all(module_name) if home(module_name, n) != module_name]
    if elsewhere:
        if _is_package(module_name):
            lines += ["Exported here (each documented in its module below):", ""]
        else:
            lines += ["Also exported here:", ""]
        lines += [".. list-table::", "   :header-rows: 0", "   :widths: 26 50 24", ""]
        for n in elsewhere:
            target = home(module_name, n)
            lines += [f"   * - :py:obj:`{n} <{target}.{n}>`", f"     - {summary(target, n)}",
                      f"     - ``{target.removeprefix(ROOT_PACKAGE + '.')}``"]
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
        helps = [("``mhrtrajopt --help``", parser)]
        helps += [(f"``mhrtrajopt {name} --help``", sub.choices[name]) for name in COMMANDS]
        lines: list[str] = []
        saved = os.environ.get("COLUMNS")
        os.environ["COLUMNS"] = str(HELP_WIDTH)  # argparse wraps to the terminal width: fix it
        try:
            for title, p in helps:
                lines += _underline(title, "~")
                lines += [".. code-block:: text", ""] + ["   " + s for s in p.format_help().splitlines()] + [""]
        finally:
            if saved is None:
                os.environ.pop("COLUMNS", None)
            else:
                os.environ["COLUMNS"] = saved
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


def _no_inherited_value_docs(app, what, name, obj, options, lines):
    """A module-level value without a doc comment would show its type's docstring (``tuple``'s,
    ``dict``'s): show nothing instead."""
    if what in ("data", "attribute") and lines and not inspect.isclass(obj) and not inspect.isroutine(obj):
        inherited = inspect.getdoc(type(obj)) or ""
        if inherited and "\n".join(lines).strip() == inherited.strip():
            lines.clear()


def _readable_signature(app, what, name, obj, options, signature, return_annotation):
    """Dataclass fields with a ``default_factory`` show ``<factory>``, which no signature parser reads:
    show ``...`` (the field's docs say what the default is)."""
    if signature and "<factory>" in signature:
        signature = signature.replace("<factory>", "...")
    return signature, return_annotation


def setup(app):
    app.connect("autodoc-process-signature", _readable_signature)
    app.connect("autodoc-process-docstring", _no_inherited_value_docs, priority=400)
    app.add_directive("mhrtrajopt-api", ApiDirective)
    app.add_directive("mhrtrajopt-cli-help", CliHelpDirective)
    app.add_directive("mhrtrajopt-provenance", ProvenanceDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
