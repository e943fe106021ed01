"""Package re-exports imported on first use, so importing one module of a package does not import
all of it (a command's start-up pays only for what it uses; docs/scaling.md "Start-up")."""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from typing import Any


def lazy_exports(package: str, exports: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package`` giving each name of ``exports`` (name -> module)."""

    def attribute(name: str) -> Any:
        if name in exports:
            return getattr(import_module(exports[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return attribute
