"""A detector wrapper for fault-injection tests: it raises on one chosen call."""

from __future__ import annotations


class FailsOnCall:
    """Raises on call number ``fail_on_call`` (1-based, counting both kinds; 0 = never, until armed) and otherwise answers like ``detector``."""

    def __init__(self, detector, fail_on_call: int = 0) -> None:
        self.detector = detector
        self.fail_on_call = fail_on_call
        self.calls = 0

    def arm(self) -> None:
        """Raise on the next call."""
        self.fail_on_call = self.calls + 1

    def _count(self) -> None:
        self.calls += 1
        if self.calls == self.fail_on_call:
            raise RuntimeError("injected detector fault")

    def detect_windows(self, frame, windows, context):
        self._count()
        return self.detector.detect_windows(frame, windows, context)

    def detect_sliced(self, frame, context):
        self._count()
        return self.detector.detect_sliced(frame, context)
