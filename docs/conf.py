"""Sphinx configuration of cvfmu's user's guide (``make docs``; warnings are errors)."""
import cvfmu

project = "cvfmu"
release = version = cvfmu.__version__
copyright = "the cvfmu developers, BSD-3-Clause"

extensions = [
    "myst_parser",           # the guide's pages are Markdown
    "sphinx.ext.autodoc",    # the API reference from the docstrings
    "sphinx.ext.napoleon",   # numpy-style docstring sections
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
myst_enable_extensions = ["colon_fence", "deflist"]  # no math extension: equations are
                                                   # plain text, readable offline
myst_heading_anchors = 3     # [text](page.md#a-heading) links between pages
exclude_patterns = ["_build", "img"]  # img/: figures and how they were made, not pages

autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_numpy_docstring = True
napoleon_google_docstring = False

html_theme = "alabaster"     # ships with Sphinx: the guide builds offline
html_static_path = []
html_title = f"cvfmu {release}"
