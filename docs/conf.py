"""Sphinx configuration of the sb3_skewfit documentation (`make doc`)."""

import os
import re
import shutil
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))

# The notebooks run at every build with their small budget (a smoke-test budget: the figures show
# what the notebooks draw, not results); the kernels inherit this environment.
os.environ.setdefault("SB3_SKEWFIT_NOTEBOOK_BUDGET", "small")
os.environ.setdefault("MUJOCO_GL", "egl")

# notebooks/ (stored without outputs) is the one copy; the site executes a fresh copy of it.
_notebooks = DOCS / "notebooks"
shutil.rmtree(_notebooks, ignore_errors=True)
_notebooks.mkdir()
for _path in sorted((ROOT / "notebooks").glob("*.ipynb")):
    shutil.copy2(_path, _notebooks / _path.name)

from sb3_skewfit.version import __version__  # noqa: E402

project = "sb3_skewfit"
author = "sb3_skewfit contributors"
copyright = "sb3_skewfit contributors"
release = __version__
version = __version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.viewcode",
    "sphinx.ext.mathjax",
]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**/.ipynb_checkpoints", "results/*/results.md"]
root_doc = "index"

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# Notebooks: executed at the build (cached by content under _build), an error fails the build.
nb_execution_mode = "cache"
nb_execution_cache_path = str(DOCS / "_build" / ".jupyter_cache")
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "description"
autoclass_content = "both"
# Methods without a docstring of their own (gymnasium's step, reset, ...) are not given their base
# class's, whose Google-style text is not reST.
autodoc_inherit_docstrings = False

html_theme = "sphinx_rtd_theme"
html_title = f"sb3_skewfit {__version__}"
html_static_path: list = []
html_theme_options = {"navigation_depth": 3, "collapse_navigation": False}

# The docstrings write norms and absolute values as |x| and wrap a one-line ":return: ..." field
# onto a second line at the docstring's indentation; reST reads the first as a substitution and
# the second as the end of the field. Both are made literal text before autodoc parses them.
_ABSOLUTE = re.compile(r"(?<![\\|])\|(?=[^\s|`])([^|`]*?[^\s|`\\])\|(?!\|)")


def _plain_docstring_text(app, what, name, obj, options, lines):
    for i, line in enumerate(lines):
        parts = line.split("``")
        parts[::2] = [_ABSOLUTE.sub(r"\|\1\|", part) for part in parts[::2]]  # outside ``literals``
        lines[i] = "``".join(parts)
    if lines and lines[0].startswith(":return:"):
        for i in range(1, len(lines)):
            if not lines[i].strip() or lines[i].startswith(":"):
                break
            if not lines[i].startswith(" "):
                lines[i] = "    " + lines[i]


def setup(app):
    app.connect("autodoc-process-docstring", _plain_docstring_text)
