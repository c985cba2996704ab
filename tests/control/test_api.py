"""Public API hygiene of mhrtrajopt.control: every exported callable is documented."""

import inspect

import mhrtrajopt.control as ctl


def test_every_public_name_is_exported_and_documented():
    for name in ctl.__all__:
        obj = getattr(ctl, name)
        assert inspect.getdoc(obj), f"{name} has no docstring"
        if inspect.isclass(obj):
            for meth_name, meth in vars(obj).items():
                if callable(meth) and not meth_name.startswith("_"):
                    assert inspect.getdoc(meth), f"{name}.{meth_name} has no docstring"


def test_modules_declare_all():
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(ctl.__path__):
        module = importlib.import_module(f"mhrtrajopt.control.{info.name}")
        assert hasattr(module, "__all__"), info.name
        for name in module.__all__:
            assert hasattr(module, name), f"{info.name}.{name}"
