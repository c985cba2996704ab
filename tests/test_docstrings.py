r"""Every public function and class of the package is documented, numpydoc-style.

The check, made once per module of ``mhrtrajopt`` (``mhrtrajopt.__main__``
excepted), in the spirit of python-control's ``control/tests/docstrings_test.py``:

* the public names are those in the module's ``__all__`` that are defined in
  that module (``obj.__module__ == module``; re-exports are checked where they
  are defined);
* a class must have a docstring; so must each of its public methods (names not
  starting with ``_``; a ``staticmethod``/``classmethod`` is unwrapped) and each
  public property (the docstring of its getter);
* a function, and each public method, must document every parameter of its
  signature (``self`` and ``cls`` excepted) in a numpydoc parameter line::

      name : type
      a, b : type          (a group)
      *args, **kwargs      written with their stars (``*args : tuple``)

  that is, for the parameter ``name`` (``*args`` / ``**kwargs`` with their
  stars), a match of the regex built by :func:`parameter_line`::

      (^|\n)\s*(\*{0,2}\w+\s*,\s*)*<name>(\s*,\s*\*{0,2}\w+)*\s*:

  (``<name>`` escaped): the name alone or in a comma-separated group at the
  start of a line, followed by a colon;
* a numpydoc section header that is present (``Parameters``, ``Returns``,
  ``Raises``, ``Notes``, ...) is underlined by a line of dashes of exactly its
  length, and every line of dashes under a word names a known section.

Every module passes; ``PENDING_MODULES`` is empty. A module whose docstrings
are being finished on another branch may be added to it for a while: its case
is then marked ``xfail(strict=True)``, so that a case that starts passing fails
the run until the module is removed from the set.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import mhrtrajopt

#: Modules whose docstrings are being finished on another branch (each case is
#: a strict xfail: remove the module from this set once it passes). Empty: every
#: module of the package is documented.
PENDING_MODULES: frozenset[str] = frozenset()

#: The numpydoc section headers a docstring may hold.
SECTIONS = ("Parameters", "Other Parameters", "Returns", "Yields", "Receives", "Raises", "Warns",
            "Warnings", "Attributes", "Methods", "See Also", "Notes", "References", "Examples")


def parameter_line(name: str) -> re.Pattern:
    """The regex of a numpydoc line documenting the parameter ``name``.

    Parameters
    ----------
    name : str
        The parameter's name, with its stars for ``*args`` / ``**kwargs``.

    Returns
    -------
    re.Pattern
        Matches a line ``name : ...`` or a group ``a, name, b : ...`` (names
        optionally starred), at the start of the docstring or of a line.
    """
    return re.compile(r"(^|\n)\s*(\*{0,2}\w+\s*,\s*)*" + re.escape(name) + r"(\s*,\s*\*{0,2}\w+)*\s*:")


def _documented_name(parameter: inspect.Parameter) -> str:
    """The parameter's name as a docstring writes it (``*args``, ``**kwargs``)."""
    if parameter.kind is inspect.Parameter.VAR_POSITIONAL:
        return "*" + parameter.name
    if parameter.kind is inspect.Parameter.VAR_KEYWORD:
        return "**" + parameter.name
    return parameter.name


def _header_problems(doc: str) -> list[str]:
    """Section headers not underlined by dashes of their length, and dash lines under no known section."""
    lines = [line.strip() for line in doc.splitlines()]
    problems = []
    for i, line in enumerate(lines):
        below = lines[i + 1] if i + 1 < len(lines) else ""
        if line in SECTIONS and below != "-" * len(line):
            problems.append(f"section {line!r} not underlined by {len(line)} dashes")
        if re.fullmatch(r"-{3,}", line) and i > 0 and lines[i - 1] and lines[i - 1] not in SECTIONS \
                and re.fullmatch(r"[A-Za-z ]+", lines[i - 1]):
            problems.append(f"dashes under {lines[i - 1]!r}, which is not a numpydoc section")
    return problems


def _function_problems(function) -> list[str]:
    """What is missing from a function's (or method's) docstring."""
    doc = inspect.getdoc(function) or ""
    if not doc.strip():
        return ["no docstring"]
    problems = _header_problems(doc)
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):  # no introspectable signature: only the docstring is required
        return problems
    missing = [name for name in map(_documented_name, signature.parameters.values())
               if name not in ("self", "cls") and not parameter_line(name).search(doc)]
    if missing:
        problems.append("parameters not documented: " + ", ".join(missing))
    return problems


def _class_problems(cls) -> dict[str, list[str]]:
    """What is missing from a class's docstring and from those of its public methods and properties."""
    found = {}
    doc = inspect.getdoc(cls) if cls.__doc__ else ""
    problems = ["no docstring"] if not (doc or "").strip() else _header_problems(doc)
    if problems:
        found[cls.__name__] = problems
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        qualname = f"{cls.__name__}.{name}"
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        if isinstance(member, property):
            getter_doc = inspect.getdoc(member.fget) if member.fget is not None else ""
            if not (getter_doc or "").strip():
                found[qualname] = ["property without a docstring"]
            elif _header_problems(getter_doc):
                found[qualname] = _header_problems(getter_doc)
        elif inspect.isfunction(member):
            problems = _function_problems(member)
            if problems:
                found[qualname] = problems
    return found


def module_problems(module_name: str) -> dict[str, list[str]]:
    """Every documentation gap of one module's public names, by qualified name.

    Parameters
    ----------
    module_name : str
        The dotted module name, e.g. ``"mhrtrajopt.ocp.builder"``.

    Returns
    -------
    dict of str to list of str
        ``{"Class.method": [problem, ...], "function": [...]}``; empty when the
        module is fully documented.
    """
    module = importlib.import_module(module_name)
    found = {}
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name, None)
        if getattr(obj, "__module__", None) != module_name:
            continue
        if inspect.isclass(obj):
            found.update(_class_problems(obj))
        elif callable(obj) and inspect.isfunction(inspect.unwrap(obj)):
            problems = _function_problems(obj)
            if problems:
                found[name] = problems
    return found


def _module_names() -> list[str]:
    """Every module of the package but ``mhrtrajopt.__main__`` (which runs the CLI when imported)."""
    return ["mhrtrajopt"] + sorted(info.name for info in pkgutil.walk_packages(mhrtrajopt.__path__, "mhrtrajopt.")
                                   if info.name != "mhrtrajopt.__main__")


MODULES = _module_names()


def test_pending_modules_exist():
    """Every module in PENDING_MODULES is a module of the package (no stale entries)."""
    assert sorted(PENDING_MODULES - set(MODULES)) == []


@pytest.mark.parametrize("module_name", [
    pytest.param(name, marks=pytest.mark.xfail(strict=True, reason="docstrings being finished on another branch"))
    if name in PENDING_MODULES else name
    for name in MODULES
])
def test_public_api_documented(module_name):
    """Each public class, function and method of the module is documented numpydoc-style."""
    found = module_problems(module_name)
    report = "\n".join(f"  {qualname}: {'; '.join(problems)}" for qualname, problems in sorted(found.items()))
    assert not found, f"{module_name}: {len(found)} public name(s) with documentation gaps:\n{report}"
