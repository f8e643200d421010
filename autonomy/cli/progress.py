"""Progress of the long jobs on stderr: a tqdm bar on a terminal, one plain line per stage when piped.

A log file or a CI capture gets ``desc: N units in S s`` when the stage ends,
not a carriage-return bar redrawn hundreds of times.
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


class _Stage(tqdm):
    """A tqdm that, when disabled (stderr is no terminal), still counts and writes one line on close."""

    def __init__(self, total: int | None, desc: str, unit: str, disable: bool, say_empty: bool) -> None:
        super().__init__(total=total, desc=desc, unit=unit, file=sys.stderr, disable=disable, dynamic_ncols=True)
        self._piped, self._stage, self._unit, self._say_empty = disable, desc, unit, say_empty
        self._began = time.perf_counter()
        self._reported = False

    def update(self, n: float | None = 1) -> bool | None:
        if self._piped:
            self.n += n or 0
        return super().update(n)

    def close(self) -> None:
        if self._piped and not self._reported and (self.n or self._say_empty):
            self._reported = True
            count = int(self.n)
            unit = self._unit if count == 1 else f"{self._unit}s"
            print(
                f"{self._stage}: {count} {unit} in {time.perf_counter() - self._began:.1f} s",
                file=sys.stderr,
                flush=True,
            )
        super().close()


def bar(total: int | None, desc: str, unit: str = "frame", say_empty: bool = True) -> tqdm:
    """A progress bar on stderr for ``total`` units (None: unknown), drawn only when stderr is a terminal.

    ``say_empty=False``: a stage that counted nothing writes no line (a failed job's error then stands alone).
    """
    return _Stage(total, desc, unit, disable=not sys.stderr.isatty(), say_empty=say_empty)
