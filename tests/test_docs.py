"""The API reference (docs/api/*.rst) covers every public name: every name in
every module's ``__all__`` is documented in a module whose page lists its
members (``.. automodule::`` without ``:no-members:``), where it is defined.
The build itself (``sphinx-build -W``, in .ci/run) checks the docstrings."""

from __future__ import annotations

import importlib
import pkgutil
import re
from pathlib import Path
from types import ModuleType

import context_discovery

API = Path(__file__).resolve().parent.parent / "docs" / "api"


_DIRECTIVE = re.compile(r"^\.\. automodule:: (\S+)\n((?:   :\S+:.*\n)*)", re.MULTILINE)


def _documented() -> tuple[set[str], set[str]]:
    """(modules documented with their members, modules documented at all)."""
    with_members, mentioned = set(), set()
    for page in API.glob("*.rst"):
        for name, options in _DIRECTIVE.findall(page.read_text()):
            mentioned.add(name)
            if ":no-members:" not in options:
                with_members.add(name)
    return with_members, mentioned


def _public_modules() -> list[ModuleType]:
    found = [context_discovery]
    for info in pkgutil.walk_packages(context_discovery.__path__, "context_discovery."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            found.append(importlib.import_module(info.name))
    return found


def _defined_in(obj: object, name: str, documented: set[str], mentioned: set[str]) -> bool:
    """Whether ``obj`` (exported as ``name``) is documented where it is defined."""
    if isinstance(obj, ModuleType):
        return obj.__name__ in mentioned
    module = getattr(obj, "__module__", None)
    if isinstance(module, str) and hasattr(obj, "__qualname__"):
        return module in documented
    # data: documented in a module that exports the same object under that name
    return any(getattr(importlib.import_module(m), name, None) is obj
               and name in getattr(importlib.import_module(m), "__all__", ())
               for m in documented)


def test_every_public_module_has_a_page() -> None:
    _, mentioned = _documented()
    missing = [m.__name__ for m in _public_modules()
               if m.__name__ not in mentioned]
    assert missing == []


def test_every_public_name_is_documented() -> None:
    with_members, mentioned = _documented()
    missing = [f"{m.__name__}.{name}" for m in _public_modules()
               for name in getattr(m, "__all__", ())
               if name != "__version__"
               and not _defined_in(getattr(m, name), name, with_members, mentioned)]
    assert missing == []
