"""Progress bars for long runs and sweeps: ``bar(done, total)`` updates, ``bar.close()`` ends.

tqdm's bar (``tqdm.auto``, which also draws in Jupyter) when tqdm is installed, else a one-line
bar redrawn on stderr with a carriage return (which terminals and notebooks both honour).
"""

from __future__ import annotations

import importlib
import sys
import time
from typing import IO, Any, Optional


class Progress:
    """A progress bar counting ``unit`` (``"steps"``, ``"runs"``), fed ``(done, total)``."""

    def __init__(self, unit: str = "steps", *, file: Optional[IO[str]] = None) -> None:
        self.unit = unit
        self._file = file
        self._tqdm: Any = None
        self._start = time.monotonic()
        self._last_draw = 0.0
        self._done = 0
        self._total = 0
        self._postfix = ""
        self._closed = False
        if file is None:
            try:
                # Imported by name: tqdm is optional and its stubs are a separate package.
                tqdm = importlib.import_module("tqdm.auto").tqdm
            except ImportError:
                pass
            else:
                self._tqdm = tqdm(unit=unit, total=None, leave=True, dynamic_ncols=True)

    def __call__(self, done: int, total: int) -> None:
        """Records that ``done`` of ``total`` are done."""
        self._done, self._total = int(done), int(total)
        if self._tqdm is not None:
            if self._tqdm.total != self._total:
                self._tqdm.total = self._total
            self._tqdm.n = self._done
            self._tqdm.refresh()
            return
        now = time.monotonic()
        if now - self._last_draw >= 0.1 or self._done >= self._total:
            self._last_draw = now
            self._draw(now)

    def set_postfix(self, text: str) -> None:
        """Text shown after the counts (``"2 failed"``)."""
        self._postfix = text
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(text, refresh=True)

    def _draw(self, now: float) -> None:
        out = self._file if self._file is not None else sys.stderr
        total = max(self._total, 1)
        frac = min(max(self._done / total, 0.0), 1.0)
        width = 30
        filled = int(round(frac * width))
        elapsed = now - self._start
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        line = (
            f"\r|{'#' * filled}{'-' * (width - filled)}| {self._done}/{self._total} "
            f"{self.unit} {frac * 100:3.0f}% [{_clock(elapsed)}<{_clock(eta)}]"
        )
        if self._postfix:
            line += " " + self._postfix
        out.write(line)
        out.flush()

    def close(self) -> None:
        """Ends the bar (a newline after the last line)."""
        if self._closed:
            return
        self._closed = True
        if self._tqdm is not None:
            self._tqdm.close()
            return
        if self._last_draw > 0:
            out = self._file if self._file is not None else sys.stderr
            out.write("\n")
            out.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _clock(seconds: float) -> str:
    if not seconds == seconds or seconds == float("inf"):  # NaN or unknown
        return "?"
    s = int(seconds)
    return f"{s // 60:02d}:{s % 60:02d}" if s < 3600 else f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
