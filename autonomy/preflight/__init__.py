"""``wildlive preflight``: is everything ready before take-off?

Each check returns a :class:`CheckResult` (PASS, WARN or FAIL with a reason);
``autonomy.preflight.runner.run_preflight`` runs them all for one configuration
file (it is not imported here, because autonomy.config imports this package)::

    from autonomy.preflight import arming_allowed
    from autonomy.preflight.runner import run_preflight

    report = run_preflight("configs/onboard.yaml")
    print(report.table())
    if not arming_allowed(report, force=args.force):
        raise CheckFailed("preflight failed; fix the FAIL rows or pass --force")  # exit status 1

The vehicle checks open their own MAVSDK connection on ``app.mavlink_url`` and
close it before returning, so the app can bind the same endpoint afterwards. The
mission-plan check (``autonomy.preflight.plan``) places the profile with the home
position the vehicle reports, so it runs after them.
"""

from __future__ import annotations

import logging

from autonomy.preflight.config import PreflightConfig
from autonomy.preflight.result import CheckResult, CheckStatus, PreflightReport

log = logging.getLogger(__name__)


def arming_allowed(report: PreflightReport, force: bool) -> bool:
    """Whether the app may arm: no FAIL, or ``force`` (logged as a warning naming every failed check)."""
    if report.ok:
        return True
    failed = "; ".join(f"{r.name}: {r.reason}" for r in report.failures)
    if force:
        log.warning("preflight FAILED but --force was given, arming anyway (%s)", failed)
        return True
    log.error("preflight FAILED, refusing to arm (%s)", failed)
    return False


__all__ = [
    "CheckResult",
    "CheckStatus",
    "PreflightConfig",
    "PreflightReport",
    "arming_allowed",
]
