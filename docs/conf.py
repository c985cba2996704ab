"""Sphinx configuration of the mhrtrajopt documentation.

Build (from the repository root, with the docs extra installed)::

    pip install '.[docs]'
    sphinx-build -W --keep-going -b html docs docs/_build/html
"""

from __future__ import annotations

import os
import re
import sys
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

import mhrtrajopt  # noqa: E402

# CasADi 3.7 prints a long FutureWarning the first time a NumPy function meets a CasADi value
# (mhrtrajopt.ocp.verify stacks DM outputs with np.vstack); it is noise in the gallery's output.
warnings.filterwarnings("ignore", message=r"(?s).*a numpy function was called on a casadi value",
                        category=FutureWarning)

project = "mhrtrajopt"
author = "the mhrtrajopt developers"
copyright = "the mhrtrajopt developers, MIT licence"
release = mhrtrajopt.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "matplotlib.sphinxext.plot_directive",
    "sphinx_gallery.gen_gallery",
    "mhrdocs",
]

exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "auto_examples/*.json", "**/*.md5"]
templates_path = []
highlight_language = "text"  # plain "::" blocks are terminal output; code says its language
html_theme = "alabaster"
html_static_path = []
html_title = f"mhrtrajopt {release}"
html_theme_options = {"description": "Trajectory optimisation and control design for rotor-assisted hopping robots",
                      "fixed_sidebar": True, "page_width": "1100px", "sidebar_width": "240px"}
html_show_sourcelink = False

# ---- API reference -------------------------------------------------------
add_module_names = False
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
autosummary_generate = False
numpydoc_show_class_members = False
numpydoc_show_inherited_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# ---- figures made at build time -------------------------------------------
plot_basedir = str(HERE)
plot_include_source = False
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 100)]
plot_rcparams = {"figure.autolayout": True}

# ---- gallery --------------------------------------------------------------
#: Examples that take more than about 20 s are shown, not run, when the docs build.
#: (Measured on 2 shared cores: every example now runs in 9-12 s, so all are executed.)
NOT_EXECUTED: tuple[str, ...] = ()

sphinx_gallery_conf = {
    "examples_dirs": ["../examples"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": (r"/(?!(" + "|".join(re.escape(n) for n in NOT_EXECUTED) + r")$)[^/]+\.py$"
                         if NOT_EXECUTED else r"/[^/]+\.py$"),
    "download_all_examples": False,
    "remove_config_comments": True,
    "reset_modules": ("matplotlib",),
    "capture_repr": (),
    "min_reported_time": 0,
    "show_signature": False,
    "line_numbers": False,
}
