"""Typed preflight results and the table printed from them."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class CheckStatus(str, Enum):
    PASS = "PASS"
    WARN = "WARN"
    FAIL = "FAIL"


@dataclass(frozen=True)
class CheckResult:
    """One check: its name, verdict and a reason a field team can act on."""

    name: str
    status: CheckStatus
    reason: str

    @classmethod
    def passed(cls, name: str, reason: str) -> "CheckResult":
        return cls(name, CheckStatus.PASS, reason)

    @classmethod
    def warned(cls, name: str, reason: str) -> "CheckResult":
        return cls(name, CheckStatus.WARN, reason)

    @classmethod
    def failed(cls, name: str, reason: str) -> "CheckResult":
        return cls(name, CheckStatus.FAIL, reason)


@dataclass(frozen=True)
class PreflightReport:
    results: tuple[CheckResult, ...]

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        return tuple(r for r in self.results if r.status is CheckStatus.FAIL)

    @property
    def ok(self) -> bool:
        """True when no check failed (warnings allow a launch)."""
        return not self.failures

    def result(self, name: str) -> CheckResult:
        for result in self.results:
            if result.name == name:
                return result
        raise KeyError(f"no preflight check named {name!r}")

    def table(self) -> str:
        """A fixed-width table: check, status, reason; then a one-line verdict."""
        width = max([len("check")] + [len(r.name) for r in self.results])
        lines = [f"{'check':<{width}}  status  reason", f"{'-' * width}  ------  ------"]
        lines += [f"{r.name:<{width}}  {r.status.value:<6}  {r.reason}" for r in self.results]
        counts = {status: sum(r.status is status for r in self.results) for status in CheckStatus}
        verdict = "READY" if self.ok else "NOT READY"
        lines.append(
            f"{verdict}: {counts[CheckStatus.PASS]} pass, {counts[CheckStatus.WARN]} warn, "
            f"{counts[CheckStatus.FAIL]} fail"
        )
        return "\n".join(lines)

    def as_dict(self) -> dict[str, object]:
        return {
            "ok": self.ok,
            "checks": [{"name": r.name, "status": r.status.value, "reason": r.reason} for r in self.results],
        }
