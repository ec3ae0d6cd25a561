"""Sphinx configuration of gelphase's documentation (``make docs`` -> docs/_build/html).

The pages are the Markdown files of ``docs/`` (MyST), the API reference is generated from the
numpydoc docstrings (``api/``, autosummary over every public module) and the tables of model
choices are written from the registries at each build (``_ext/gelphase_tables.py``).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
# document the sources of this tree, whatever gelphase the environment has installed
sys.path.insert(0, str(HERE.parent / "src"))
sys.path.insert(0, str(HERE / "_ext"))

import gelphase  # noqa: E402

project = "gelphase"
author = "gelphase developers"
copyright = "gelphase developers"
release = gelphase.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "gelphase_api",  # each object documented once; references to re-exported names
    "gelphase_tables",  # the tables of reference.md, from the registries
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
# _generated/ holds the registry tables, included by reference.md (not pages of their own)
exclude_patterns = ["_build", "_generated", "Thumbs.db", ".DS_Store"]

# ---------------------------------------------------------------------------- Markdown (MyST)
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3

# ---------------------------------------------------------------------------- API reference
autosummary_generate = True
autosummary_imported_members = False
autodoc_member_order = "bysource"
# gelphase_api adds "inherited-members": a class shows the members of its private bases
# (pydantic's model_config is documented by pydantic)
autodoc_default_options = {"members": True, "show-inheritance": True,
                           "exclude-members": "model_config"}
# no annotations in signatures: the numpydoc sections give each parameter's type in words, and
# autodoc would expand numpy's aliases (ArrayLike is a union of a dozen types)
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# ---------------------------------------------------------------------------- cross-references
# no intersphinx: the build has no network. References to types of other packages (numpy,
# scipy, xarray, dask, matplotlib, the standard library) have nothing to resolve against.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|numpy\.typing|scipy|xarray|xr|dask|distributed|matplotlib|"
               r"pydantic|pydantic_core|tqdm|h5py|h5netcdf|numba|abc|argparse|collections|"
               r"concurrent|contextlib|dataclasses|enum|io|os|pathlib|types|typing|"
               r"typing_extensions)(\..*)?"),
    (r"py:.*", r"NDArray|ArrayLike|DTypeLike"),
]

# ---------------------------------------------------------------------------- HTML
try:
    import furo  # noqa: F401

    html_theme = "furo"
except ImportError:  # pragma: no cover - the docs extra installs furo
    html_theme = "alabaster"
html_title = f"gelphase {release}"
html_static_path: list[str] = []

