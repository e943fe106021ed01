"""Checking that results can be written somewhere before the work that makes them."""

from __future__ import annotations

import tempfile
from pathlib import Path


def check_writable(folder: Path) -> None:
    """Create ``folder`` if missing and write (and delete) a probe file in it; ``OSError`` if not
    possible, so a typo in an output path costs no run."""
    folder.mkdir(parents=True, exist_ok=True)
    tempfile.NamedTemporaryFile(dir=folder, prefix=".write-check-").close()
