"""Tell the user when numba compiles behind a progress bar.

The first simulation after an install (or an edit: the cache is keyed by the package's sources,
:mod:`quadswarm._jit`) compiles its kernel for tens of seconds.  Numba fires the event
``numba:compile`` only for a real compilation -- not when it loads a function from its on-disk
cache -- so a listener on that event knows, for any kernel and any of its callees, that the
wait is compilation.  :func:`compile_notice` prints ``compiling (first run only)...`` to stderr
when the first compilation starts, restarts the progress bar's clock when it ends (so the bar's
rate counts simulation steps, not compile seconds) and prints the compile time at the end.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from numba.core import event

__all__ = ["MESSAGE", "compile_notice"]

#: printed (stderr) when numba starts compiling during a simulation with progress on
MESSAGE = "compiling (first run only)..."


class _Listener(event.Listener):
    """Counts nested ``numba:compile`` events; announces the first, times the outermost ones."""

    def __init__(self, bar: Any) -> None:
        self.bar = bar
        self.depth = 0
        self.started: float | None = None
        self.seconds = 0.0
        self.announced = False

    def _write(self, text: str) -> None:
        if self.bar is not None:
            from tqdm import tqdm
            tqdm.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr, flush=True)

    def on_start(self, ev: event.Event) -> None:
        if self.depth == 0:
            self.started = time.perf_counter()
            if not self.announced:
                self.announced = True
                self._write(MESSAGE)
        self.depth += 1

    def on_end(self, ev: event.Event) -> None:
        self.depth -= 1
        if self.depth == 0 and self.started is not None:
            self.seconds += time.perf_counter() - self.started
            self.started = None
            if self.bar is not None and self.bar.n == 0:
                self.bar.reset()          # no step done yet: the bar's clock starts after compiling


@contextmanager
def compile_notice(enabled: bool, bar: Any = None) -> Iterator[None]:
    """Within the block, announce numba compilations on stderr (only if ``enabled``).

    Parameters
    ----------
    enabled
        Print anything at all (the caller's ``progress`` flag).
    bar
        The tqdm progress bar of the block, if any: messages go through ``tqdm.write`` so the
        bar is not garbled, and its clock is restarted after a compilation before the first step.
    """
    if not enabled:
        yield
        return
    listener = _Listener(bar)
    event.register("numba:compile", listener)
    try:
        yield
    finally:
        event.unregister("numba:compile", listener)
        if listener.announced:
            listener._write(f"compiled in {listener.seconds:.1f} s (cached on disk for the next runs)")
