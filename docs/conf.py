"""Sphinx configuration of the ctrl_pwa documentation.

Build (warnings are errors)::

    sphinx-build -W -b html docs docs/_build/html

The tutorials are MyST markdown notebooks executed by myst-nb during the
build, so every number and figure on those pages comes from running the
code.  ``CTRL_PWA_NB_EXECUTION`` overrides the execution mode
(``force`` by default; ``cache`` re-uses outputs while the notebook source
is unchanged, ``off`` skips execution for a quick look at the prose), and
``CTRL_PWA_NB_EXCLUDE`` takes comma-separated glob patterns of notebooks
not to execute (for local work only; CI executes everything).
"""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import ctrl_pwa  # noqa: E402

project = "ctrl_pwa"
author = "ctrl_pwa developers"
copyright = "ctrl_pwa developers"
version = release = ctrl_pwa.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_nb",
    # MathJax 3 served from _static/mathjax instead of a CDN, so formulas
    # render without network (checked in a headless browser by
    # .ci/check_docs_offline.py).
    "sphinx-mathjax-offline",
    # the example gallery: one card per tutorial, thumbnail = the first
    # figure the executed notebook produced (docs/_ext/gallery.py)
    "gallery",
]
sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb"}
root_doc = "index"
exclude_patterns = ["_build", "jupyter_execute", "**.ipynb_checkpoints",
                    "Thumbs.db", ".DS_Store"]
templates_path = []
html_static_path = ["_static"]
html_css_files = ["custom.css"]

# -- theme: pydata-sphinx-theme (python-control's and scipy's family) -----
html_theme = "pydata_sphinx_theme"
html_title = f"ctrl_pwa {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "navbar_align": "left",
    "icon_links": [],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_context = {"default_mode": "light"}
# top-level pages have no section navigation: give their width to the text
html_sidebars = {page: [] for page in (
    "index", "install", "quickstart", "from_python_control", "gallery",
    "solvers", "limitations", "decisions", "troubleshooting", "glossary",
    # the main job's printout is a 120-character table: give it the width
    "examples/reproduce_paper")}
html_theme_options["secondary_sidebar_items"] = {
    "**": ["page-toc", "edit-this-page", "sourcelink"],
    "examples/reproduce_paper": []}

# -- offline: no resource may come from the network -------------------------
# sphinx-mathjax-offline sets this too; repeated here so the page works
# even if the extension's order changes.
mathjax_path = "mathjax/tex-chtml.js"
# myst-nb would add require.js and the widget manager from CDNs.
nb_ipywidgets_js = {}

# -- autodoc / numpydoc ----------------------------------------------------
autodoc_default_options = {
    "members": True,
    "show-inheritance": True,
    "member-order": "bysource",
}
autodoc_typehints = "none"          # types live in the numpydoc sections
autodoc_mock_imports = []
autosummary_generate = False        # one hand-written page per module
numpydoc_show_class_members = False  # members are documented by autodoc
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()  # style is checked in the code review
add_module_names = False

# -- MyST / myst-nb --------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence",
                          "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True
nb_execution_mode = os.environ.get("CTRL_PWA_NB_EXECUTION", "force")
# The executed pages show their figures: a kernel inherits MPLBACKEND from
# this process, and with a non-interactive one (CI exports MPLBACKEND=Agg
# for the tests) ipykernel keeps it instead of its inline backend, so
# every figure cell would output nothing.  Unset, ipykernel chooses the
# inline backend, and this process matplotlib's headless default.
os.environ.pop("MPLBACKEND", None)
nb_execution_timeout = 300          # seconds per cell
nb_execution_raise_on_error = True  # a failing cell fails the build
nb_execution_show_tb = True         # ... and its traceback is logged
nb_execution_excludepatterns = [
    p for p in os.environ.get("CTRL_PWA_NB_EXCLUDE", "").split(",") if p]
nb_merge_streams = True
nb_output_stderr = "show"

# pygments / misc
pygments_style = "sphinx"
