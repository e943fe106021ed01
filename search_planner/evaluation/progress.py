"""A terminal progress bar for long work (Monte Carlo), drawn by tqdm; silent unless its stream is a TTY."""

from __future__ import annotations

import sys
from typing import TextIO

from tqdm import tqdm

BAR_FORMAT = "{desc} [{bar}] {percentage:3.0f}% {n_fmt}/{total_fmt}  {elapsed} elapsed, ETA {remaining} "


class ProgressBar:
    """A ``progress(done, total)`` callback that draws a tqdm bar on ``stream`` (default stderr)."""

    def __init__(self, label: str, stream: TextIO | None = None, width: int = 30) -> None:
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self._bar: tqdm | None = None

    @staticmethod
    def wanted(stream: TextIO | None = None) -> bool:
        stream = stream or sys.stderr
        return hasattr(stream, "isatty") and stream.isatty()

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None or self._bar.total != total:
            # nrows fixed: tqdm draws nothing when a pseudo-terminal reports no size (rows -1)
            self._close()
            self._bar = tqdm(total=total, desc=self.label, file=self.stream, bar_format=BAR_FORMAT, ascii=" #",
                             ncols=len(self.label) + self.width + 60, nrows=20, mininterval=0.1)
        self._bar.n = done
        if done >= total:
            self._close()
        else:
            self._bar.refresh()

    def _close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
