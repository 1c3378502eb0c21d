"""Memory of this process: the one place flowup measures it (solver phases, CLI, benchmarks).

:class:`PeakRSS` samples the *current* resident set size in a background thread, so a
solve reports the peak of its own window and of each phase (assembly, setup, Krylov,
...); :func:`peak_rss_mb` is the kernel's peak of the whole process so far
(``getrusage``), which includes everything before the window (reading an image, earlier
solves).
"""

from __future__ import annotations

import os
import resource
import threading


def peak_rss_mb() -> float:
    """Peak resident memory of this process since it started, MB (``getrusage``; Linux
    reports ``ru_maxrss`` in KiB).

    Examples
    --------
    >>> peak_rss_mb() > 0
    True
    """
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class PeakRSS:
    """Samples the resident set size of this process in a background thread.

    Use as a context manager around the work; :meth:`mark` starts a named phase.
    ``mb`` is the peak of the window in MB (NaN where ``/proc/self/statm`` is missing),
    ``phase_peak`` the peak of each phase.

    Examples
    --------
    >>> import numpy as np
    >>> with PeakRSS() as rss:
    ...     rss.mark("allocate")
    ...     a = np.ones(2**22)  # 32 MB
    ...     rss.mark("done")
    >>> bool(rss.mb >= rss.phase_peak["allocate"] > 0)
    True
    """

    def __init__(self, interval: float = 0.05):
        self.interval = interval
        self.peak = 0
        self.phase = "start"
        self.phase_peak: dict[str, float] = {}
        self._stop = threading.Event()
        self._page = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096
        self._thread: threading.Thread | None = None

    def _rss(self) -> int:
        try:
            with open("/proc/self/statm") as f:
                return int(f.read().split()[1]) * self._page
        except (OSError, ValueError, IndexError):
            return 0

    def _sample(self) -> None:
        rss = self._rss()
        self.peak = max(self.peak, rss)
        mb = rss / 2**20
        if mb > self.phase_peak.get(self.phase, 0.0):
            self.phase_peak[self.phase] = mb

    def _run(self) -> None:
        while not self._stop.is_set():
            self._sample()
            self._stop.wait(self.interval)

    def mark(self, phase: str) -> None:
        """Start attributing samples to ``phase``."""
        self._sample()
        self.phase = phase
        self._sample()

    def summary(self) -> str:
        return ", ".join(f"{k} {v:.0f} MB" for k, v in self.phase_peak.items())

    def __enter__(self) -> PeakRSS:
        self.peak = self._rss()
        if self.peak:
            self._thread = threading.Thread(target=self._run, daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.peak = max(self.peak, self._rss())

    @property
    def mb(self) -> float:
        return self.peak / 2**20 if self.peak else float("nan")
