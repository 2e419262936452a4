"""Progress of long steps: a tqdm bar on a terminal, plain lines in a log."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Progress of one step towards ``total`` (in ``unit``).

    On a terminal it is a tqdm bar. Otherwise (a log, a pipe) it writes one line at each
    tenth of the way, each tenth once whatever the update rate, with the time left once
    there is a rate to estimate it from. ``enabled=False`` writes nothing (``--quiet``).
    """

    def __init__(self, label: str, total: float, unit: str, *, enabled: bool = True, initial: float = 0.0,
                 stream: TextIO | None = None):
        self.label, self.total, self.unit = label, float(total), unit
        self.enabled = enabled and total > 0
        self.stream = stream or sys.stderr
        self._start, self._initial, self._tenths = time.perf_counter(), float(initial), int(10 * initial / total) if total else 0
        self._bar = None
        if self.enabled and self.stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, initial=self._initial, desc=label, unit=unit, file=self.stream,
                             leave=False, dynamic_ncols=True, bar_format="{desc}: {percentage:3.0f}%|{bar}| "
                             "{n:.4g}/{total:.4g} " + unit + " [{elapsed}<{remaining}]")
            self._shown = self._initial

    def __call__(self, done: float, total: float | None = None) -> None:
        """Report ``done`` of the total (the signature of ``simulation.run``'s progress)."""
        if not self.enabled:
            return
        done = min(float(done), self.total)
        if self._bar is not None:
            self._bar.update(done - self._shown)
            self._shown = done
            return
        tenths = int(10 * done / self.total + 1e-9)
        if tenths <= self._tenths:
            return
        self._tenths = tenths
        elapsed = time.perf_counter() - self._start
        rate = (done - self._initial) / elapsed if elapsed > 0 else 0.0
        left = f", about {(self.total - done) / rate:.3g} s left" if rate > 0 and done < self.total else ""
        self.stream.write(f"  {self.label}: {10 * tenths:3d} % ({done:.4g}/{self.total:.4g} {self.unit}), "
                          f"{elapsed:.3g} s elapsed{left}\n")
        self.stream.flush()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
