"""Sphinx configuration: the API reference from the docstrings (numpydoc),
the narrative pages in reStructuredText and MyST Markdown, the command line
from the package's own parser (sphinx-argparse).

Build (warnings are errors)::

    sphinx-build -W --keep-going -b html docs docs/_build/html
"""

from __future__ import annotations

import sys
from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING, Any

_HERE = Path(__file__).resolve().parent
# A checkout whose python/ tree has the compiled core (after ``maturin
# develop``) documents that tree; otherwise the installed package is documented.
_SOURCE = _HERE.parent / "python" / "context_discovery"
if any(_SOURCE.glob("_native*.so")) or any(_SOURCE.glob("_native*.pyd")):
    sys.path.insert(0, str(_SOURCE.parent))

import context_discovery  # noqa: E402

if TYPE_CHECKING:
    from docutils import nodes
    from sphinx.application import Sphinx
    from sphinx.environment import BuildEnvironment

project = "context-discovery"
author = "The context-discovery developers"
copyright = "The context-discovery developers"
release = context_discovery.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinxarg.ext",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]

# The API pages list each module's public names (its ``__all__``), in source
# order, each object documented once, where it is defined.
autodoc_default_options = {"members": True, "undoc-members": True, "member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
autosummary_generate = False
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

myst_heading_anchors = 3

# Every cross-reference must resolve (nitpicky), except those into libraries
# whose inventories are not fetched (the build runs without network).
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(os|numpy|scipy|sklearn|matplotlib|gymnasium|threadpoolctl|tqdm)(\..*)?"),
]

# No network in CI: cross-references to numpy and friends are not resolved
# from remote inventories.
intersphinx_mapping: dict[str, tuple[str, str | None]] = {}

html_theme = "pydata_sphinx_theme"
html_title = f"context-discovery {release}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path: list[str] = []


def _canonical(dotted: str) -> str | None:
    """Where the object named ``dotted`` (a module, or a module and an
    attribute path) is defined: its ``__module__.__qualname__``, with the
    attribute path below the last class or function kept as it is."""
    parts = dotted.split(".")
    for split in range(len(parts), 0, -1):
        try:
            obj: Any = import_module(".".join(parts[:split]))
        except ImportError:
            continue
        name = obj.__name__
        for part in parts[split:]:
            if not hasattr(obj, part):
                return None
            obj = getattr(obj, part)
            qualname = getattr(obj, "__qualname__", None)
            module = getattr(obj, "__module__", None)
            if isinstance(qualname, str) and isinstance(module, str):
                name = f"{module}.{qualname}"
            elif hasattr(obj, "__path__") or type(obj).__name__ == "module":
                name = obj.__name__
            else:
                name = f"{name}.{part}"
        return name
    return None


def _resolve_public_alias(
    app: Sphinx, env: BuildEnvironment, node: nodes.Element, contnode: nodes.TextElement
) -> nodes.Element | None:
    """Resolve a reference by a public alias (``cd.simulate``,
    ``context_discovery.worlds.GridWorld``, ``metrics.context_accuracy`` from
    inside :mod:`context_discovery.learning`) to the object's documentation,
    which is where it is defined."""
    if node.get("refdomain") != "py" or not str(node.get("reftarget", "")):
        return None
    target = str(node["reftarget"]).lstrip(".~")
    scopes = [str(node.get("py:module") or "")]
    if node.get("py:class"):
        scopes.insert(0, f"{scopes[0]}.{node['py:class']}")
    candidates = []
    for scope in scopes:
        parts = scope.split(".") if scope else []
        candidates += [".".join(parts[:i] + [target]) for i in range(len(parts), 0, -1)]
    candidates += [f"context_discovery.{target}", target]
    domain = env.domains["py"]
    for candidate in candidates:
        canonical = _canonical(candidate)
        if canonical is None:
            continue
        resolved = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"],
                                       canonical, node, contnode)
        if resolved is not None:
            return resolved
    return None


def _skip_member(
    app: Sphinx, what: str, name: str, obj: Any, skip: bool, options: Any
) -> bool | None:
    """Leave out scikit-learn's generated metadata-routing methods
    (``set_fit_request`` and the like): they are scikit-learn's, not ours."""
    if name.startswith("set_") and name.endswith("_request"):
        return True
    return None


def setup(app: Sphinx) -> dict[str, Any]:
    app.connect("missing-reference", _resolve_public_alias)
    app.connect("autodoc-skip-member", _skip_member)
    return {"parallel_read_safe": True}
