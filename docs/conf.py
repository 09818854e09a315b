"""Sphinx configuration of the sb3-safe manual (``make docs``; warnings are errors)."""

import os
import sys

sys.path.insert(0, os.path.abspath(".."))

with open(os.path.join(os.path.dirname(__file__), "..", "sb3_safe", "version.txt")) as handle:
    release = handle.read().strip()

project = "sb3-safe"
author = "sb3-safe contributors"
copyright = "2026, sb3-safe contributors"
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
]
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_mock_imports = ["rl_zoo3", "ray", "optuna"]
napoleon_google_docstring = False
templates_path = []
exclude_patterns = ["_build"]
html_theme = "sphinx_rtd_theme"
html_static_path = ["_static"]
html_css_files = ["custom.css"]  # long code lines and table cells wrap (docs/_static/custom.css)
html_title = f"sb3-safe {release}"
nitpicky = False
