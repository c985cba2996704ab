"""mhrtrajopt: trajectory optimisation and control design for rotor-assisted hopping robots."""

from importlib.metadata import PackageNotFoundError, version as _pkg_version

try:
    #: The installed package version (``"0.0.0+unknown"`` in a source tree that is not installed).
    __version__ = _pkg_version("mhrtrajopt")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
