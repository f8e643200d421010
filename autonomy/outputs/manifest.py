"""``manifest.json``: what produced a run (config, model, software) and when."""

from __future__ import annotations

import hashlib
import json
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from autonomy.outputs.jsonable import to_jsonable

_PACKAGE = "wildlive"
_SOURCE_ROOT = Path(__file__).resolve().parent.parent.parent


def utc_iso(moment: datetime) -> str:
    """ISO 8601 with an explicit UTC offset and millisecond precision."""
    if moment.tzinfo is None:
        raise ValueError(f"naive datetime {moment!r}: times in run folders must carry a timezone")
    return moment.astimezone(timezone.utc).isoformat(timespec="milliseconds")


def config_sha256(config: object) -> str:
    """SHA-256 of the resolved configuration as canonical JSON (sorted keys, no spaces)."""
    canonical = json.dumps(to_jsonable(config), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def file_sha256(path: Path | str) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def software_version() -> str:
    try:
        return metadata.version(_PACKAGE)
    except metadata.PackageNotFoundError:
        return "unknown"


def git_commit(root: Path = _SOURCE_ROOT) -> str | None:
    """The checked-out commit of the source tree, or None outside a git checkout."""
    if not (root / ".git").exists():
        return None
    try:
        result = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=False
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    commit = result.stdout.strip()
    return commit if result.returncode == 0 and commit else None


def build_manifest(
    run_id: str,
    config: object,
    model_path: Path | str | None,
    started: datetime,
    time_origin: datetime,
    ended: datetime | None = None,
) -> dict:
    model = None
    if model_path:
        path = Path(model_path)
        model = {"path": str(path), "sha256": file_sha256(path) if path.is_file() else None}
    return {
        "run_id": run_id,
        "software": {"name": _PACKAGE, "version": software_version(), "git_commit": git_commit()},
        "config_sha256": config_sha256(config),
        "model": model,
        "started_utc": utc_iso(started),
        "ended_utc": utc_iso(ended) if ended is not None else None,
        "time_origin_utc": utc_iso(time_origin),
    }
