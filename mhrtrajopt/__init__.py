"""mhrtrajopt: trajectory optimisation and control design for rotor-assisted hopping robots."""

#: The package version, the one place it is written: ``pyproject.toml`` reads it from here
#: (``[tool.setuptools.dynamic]``), so every process knows it without importing ``importlib.metadata``
#: (35-40 ms at start-up, paid by every sweep worker).
__version__ = "0.1.0"

__all__ = ["__version__"]
