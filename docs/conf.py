"""Sphinx configuration of the sarf-gym docs.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (warnings are errors).
``SARF_DOCS_SKIP_API=1`` leaves out the API reference (``docs/api/``), for a checkout whose package does
not have the modules it documents.
"""

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(DOCS.parent))  # the checkout's sarf_gym, not an installed copy

project = "sarf-gym"
author = "the sarf-gym developers"
copyright = "the sarf-gym developers"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sarf_docs",
]
source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

sarf_skip_api = os.environ.get("SARF_DOCS_SKIP_API", "") not in ("", "0")
if sarf_skip_api:
    exclude_patterns += ["api", "api/**"]

myst_enable_extensions = ["dollarmath", "deflist", "colon_fence"]
myst_heading_anchors = 3

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
# gymnasium's Env methods carry Google-style docstrings that do not render as reStructuredText; the env's own
# behaviour is in its class docstring
autodoc_inherit_docstrings = False

html_theme = "furo"
html_title = "sarf-gym"
html_static_path = [str(DOCS / "_static")]
html_css_files = ["sarf.css"]
html_show_sourcelink = False
highlight_language = "none"  # unlabelled blocks (commands, raw output) stay plain
