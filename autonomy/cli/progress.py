"""Progress bars for long jobs: a tqdm bar on a terminal, one plain line per job when stderr is piped."""

from __future__ import annotations

import sys

from tqdm import tqdm


class _Bar(tqdm):
    """A tqdm bar that, disabled because stderr is not a terminal, still says once how far it got."""

    def __init__(self, total: int | None, desc: str, unit: str) -> None:
        super().__init__(total=total, desc=desc, unit=unit, file=sys.stderr, disable=not sys.stderr.isatty(),
                         dynamic_ncols=True)
        self._label, self._unit, self._count, self._said = desc, unit, 0, False

    def update(self, n: float | None = 1) -> bool | None:
        self._count += n or 0
        return super().update(n)

    def close(self) -> None:
        if self.disable and not self._said:
            self._said = True
            print(f"{self._label}: {self._count:g} {self._unit}", file=sys.stderr)
        super().close()


def bar(total: int | None, desc: str, unit: str = "frame") -> tqdm:
    """A progress bar over ``total`` steps (None: unknown) on stderr; use it as a context manager."""
    return _Bar(total, desc, unit)
