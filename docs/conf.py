"""Sphinx configuration of the auv-gym documentation (``bash docs/build.sh``)."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import auv_gym  # noqa: E402  (the installed package, or the checkout on PYTHONPATH)

# gymnasium.make of a -v0 id warns that it is out of date; the pages use both versions on purpose
warnings.filterwarnings("ignore", message=r".*is out of date\. You should consider upgrading",
                        category=DeprecationWarning)

project = "auv-gym"
author = "the auv-gym authors"
copyright = "2026, the auv-gym authors"
release = auv_gym.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.doctest",
    "sphinx.ext.viewcode",
    "myst_parser",
    "auvgym_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "reproduce/tables.md", "Thumbs.db", ".DS_Store"]

# MyST: $...$ and $$...$$ math, ::: fences, definition lists, heading anchors for links
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# autodoc + napoleon (Google-style "Args:/Returns:/Raises:")
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented"
# (not autodoc_preserve_defaults: it rewrites the live functions' signatures, which Gymnasium's env
# checker then reads in the doctests)
autodoc_default_options = {"members": True}
# the envs' reset/step are Gymnasium's: their inherited docstrings cite Gymnasium's attributes
autodoc_inherit_docstrings = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False

# Nitpicky: every cross-reference to auv-gym must resolve. The build runs offline (no
# intersphinx), so references into other projects' APIs are not checked.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|gymnasium|gym|stable_baselines3|torch|ray|typing|collections|pathlib|numbers|importlib"
               r"|NDArray)(\..*)?"),
    (r"py:class", r"(Any|Path|Mapping|Sequence|Callable|Iterable|Iterator|SupportsFloat|TypedDict|Literal|Self)"),
    (r"py:class", r"(int|float|str|bool|bytes|dict|list|tuple|object|None|type|complex)"),
    # private helpers that appear in signatures and bases
    (r"py:class", r"auv_gym\.(envs\._batch|envs\._view)\..*"),
]

# doctests: every {doctest} block on the pages and every >>> example in the rendered docstrings
doctest_global_setup = """
import warnings
warnings.filterwarnings("ignore", message=r".*is out of date", category=DeprecationWarning)
import numpy as np
import gymnasium as gym
import auv_gym
"""
doctest_test_doctest_blocks = "default"

html_theme = "furo"
html_title = f"auv-gym {release}"
html_static_path: list[str] = []
