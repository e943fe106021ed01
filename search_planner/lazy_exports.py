"""Package re-exports imported on first use, so importing one module of a package does not import
all of it (a command's start-up pays only for what it uses; docs/scaling.md "Start-up")."""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from typing import Any


def lazy_exports(package: str, modules: dict[str, tuple[str, ...]]) -> tuple[Callable[[str], Any], list[str]]:
    """A module ``__getattr__`` for ``package`` giving the names each of its ``modules`` (a name
    relative to ``package`` -> the names it defines) exports, and the package's ``__all__``."""
    exports = {name: f"{package}.{module}" for module, names in modules.items() for name in names}

    def attribute(name: str) -> Any:
        if name in exports:
            return getattr(import_module(exports[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return attribute, sorted(exports)
