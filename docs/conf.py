"""Sphinx configuration of bbstudy's documentation site (``make docs``).

MyST Markdown pages, the pydata theme, the API page from the numpydoc docstrings of
:mod:`bbstudy.api`, and a gallery of examples (``docs/examples/*.py``) that
sphinx-gallery runs at every build. Built with warnings as errors
(``sphinx-build -W --keep-going``); nothing is fetched from the network.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
# the package of this checkout, ahead of any installed copy
sys.path.insert(0, str(ROOT / "src"))
os.environ.setdefault("MPLBACKEND", "agg")

import bbstudy  # noqa: E402  # after the path

project = "bbstudy"
author = "The bbstudy developers"
copyright = "The bbstudy developers"
version = release = bbstudy.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# the gallery's scripts are its sources, not pages; its generated pages go to auto_examples/
exclude_patterns = ["examples/*.py", "examples/GALLERY_HEADER.rst", "**/.ipynb_checkpoints"]

# ------------------------------------------------------------------ MyST
# Anchors for every heading down to level 4, so that pages link to a section of another
# page as [text](usage.md#what-if-runs), as GitHub renders them.
myst_heading_anchors = 4
myst_enable_extensions = ["colon_fence", "deflist"]

# ------------------------------------------------------------------ API page
autosummary_generate = False  # docs/api.md documents each name with autofunction
autodoc_typehints = "none"  # the numpydoc Parameters sections give the types and units
autodoc_default_options = {"members": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

# ------------------------------------------------------------------ gallery
sphinx_gallery_conf = {
    "examples_dirs": str(DOCS / "examples"),
    "gallery_dirs": str(DOCS / "auto_examples"),
    "filename_pattern": r"/plot_",  # every example runs at every build
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "show_memory": False,
    "min_reported_time": 1,
    "within_subsection_order": "FileNameSortKey",
}

# ------------------------------------------------------------------ HTML
html_theme = "pydata_sphinx_theme"
html_title = f"bbstudy {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 8,
}
html_show_sourcelink = False
