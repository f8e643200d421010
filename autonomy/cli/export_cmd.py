"""``wildlive export RUN_DIR --to geojson|kml|cot|earthranger``."""

from __future__ import annotations

import argparse
import json
import math
import socket
import sys
from pathlib import Path

from perception.configuration import ConfigError, validate_mapping

from autonomy.cli.errors import CheckFailed, CliError, ExitCode
from autonomy.config import AppConfig, load_config
from autonomy.export.config import EarthRangerConfig
from autonomy.export.cot import run_cot_events
from autonomy.export.earthranger import run_observations
from autonomy.export.geojson import run_geojson
from autonomy.export.kml import run_kml
from autonomy.export.queue import FileQueue, QueueBusyError
from autonomy.export.sightings import RunFolderError, RunRecord, read_run
from autonomy.export.uploader import EarthRangerUploader
from autonomy.outputs import layout

FORMATS = ("geojson", "kml", "cot", "earthranger")


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("export", help="export a run's confident animals to GeoJSON, KML, CoT or EarthRanger")
    parser.add_argument("run_dir", metavar="RUN_DIR", help="run folder (runs/<name>/)")
    parser.add_argument("--to", required=True, choices=FORMATS, help="export format or destination")
    parser.add_argument(
        "--out", help="write the export to this file (default: standard output, or none for earthranger)"
    )
    parser.add_argument("--config", help="settings to use (default: the run's config.json, else the defaults)")
    parser.add_argument("--url", help="EarthRanger site URL (overrides export.earthranger.url)")
    parser.add_argument("--provider-key", help="EarthRanger provider key (overrides export.earthranger.provider_key)")
    parser.add_argument("--udp", metavar="HOST:PORT", help="also send the CoT events as UDP datagrams to HOST:PORT")
    parser.add_argument(
        "--upload-timeout",
        type=float,
        default=60.0,
        help="seconds to keep retrying EarthRanger before leaving the rest queued (default 60)",
    )
    parser.set_defaults(func=run)


def _settings(run_dir: Path, config_path: str | None) -> AppConfig:
    if config_path:
        return load_config(config_path)
    recorded = run_dir / layout.CONFIG_JSON
    if recorded.is_file():
        try:
            data = json.loads(recorded.read_text(encoding="utf-8"))
        except UnicodeDecodeError:
            raise ConfigError(f"{recorded}: not UTF-8 text; the run's config.json is UTF-8 JSON") from None
        except ValueError as exc:
            raise ConfigError(f"{recorded}: invalid JSON: {exc}") from None
        except OSError as exc:
            raise ConfigError(f"{recorded}: cannot read: {exc.strerror}") from None
        # Only the sections exports read, so a run recorded under an older schema still exports.
        sections = {name: data[name] for name in ("outputs", "export") if isinstance(data, dict) and name in data}
        return validate_mapping(sections, AppConfig, str(recorded))
    return AppConfig()


def _emit(text: str, out: str | None) -> None:
    if out:
        Path(out).write_text(text, encoding="utf-8")
        print(f"wrote {out}", file=sys.stderr)
    else:
        sys.stdout.write(text)


def udp_address(target: str) -> tuple[socket.AddressFamily, tuple]:
    """``HOST:PORT`` or ``[IPv6]:PORT``, the port in 1..65535, resolved to (family, socket address)."""
    host, _, port = target.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not host or not port.isascii() or not port.isdigit() or not 1 <= int(port) <= 65_535:
        raise CliError(f"--udp must be HOST:PORT with a port in 1..65535, got {target!r}")
    try:
        family, _, _, _, address = socket.getaddrinfo(host, int(port), type=socket.SOCK_DGRAM)[0]
    except (OSError, UnicodeError) as exc:
        raise CliError(f"--udp {target!r}: cannot resolve {host!r} ({exc})") from None
    return family, address


def _send_udp(events: list[str], target: str, family: socket.AddressFamily, address: tuple) -> None:
    try:
        with socket.socket(family, socket.SOCK_DGRAM) as sender:
            for event in events:
                sender.sendto(event.encode("utf-8"), address)
    except OSError as exc:
        raise CliError(f"--udp {target!r}: cannot send ({exc.strerror or exc})") from None
    print(f"sent {len(events)} CoT events to {target}", file=sys.stderr)


def _overridden(settings: EarthRangerConfig, args: argparse.Namespace) -> EarthRangerConfig:
    """``settings`` with ``--url`` and ``--provider-key`` applied, validated like the config file's values."""
    for flag, key, value in (("--url", "url", args.url), ("--provider-key", "provider_key", args.provider_key)):
        if value is not None:
            settings = validate_mapping({**settings.model_dump(), key: value}, EarthRangerConfig, flag)
    return settings


def _earthranger(run: RunRecord, config: AppConfig, args: argparse.Namespace) -> int:
    if not math.isfinite(args.upload_timeout) or args.upload_timeout < 0:
        raise CliError(f"--upload-timeout must be a finite number of seconds >= 0, got {args.upload_timeout}")
    settings = _overridden(config.export.earthranger, args)
    observations = run_observations(run)
    if args.out:
        _emit(json.dumps(observations, indent=2) + "\n", args.out)
    if not settings.url:
        if args.out:
            return ExitCode.OK
        raise CliError(
            "no EarthRanger URL: pass --url or set export.earthranger.url (or --out FILE to only write the payload)"
        )
    queue = FileQueue(settings.queue_dir)
    try:
        # Before anything is queued: a bad token file leaves no trace.
        uploader = EarthRangerUploader(settings, queue)
        added = queue.enqueue(observations, settings.batch_size, key=f"run:{run.run_id}")
        if added == 0 and observations:
            print(f"{run.run_id} was queued before; sending whatever is still pending", file=sys.stderr)
        report = uploader.drain(deadline_s=args.upload_timeout)
    except (QueueBusyError, ValueError) as exc:
        raise CliError(str(exc)) from None
    print(
        f"EarthRanger: {report.sent_observations} observations sent in {report.sent_batches} requests, "
        f"queued requests left: {report.pending_batches} (in {settings.queue_dir})"
        + (f", {report.rejected_batches} rejected" if report.rejected_batches else ""),
        file=sys.stderr,
    )
    if report.pending_batches:
        raise CheckFailed(f"upload incomplete ({report.last_error}); run the export again when online")
    return ExitCode.OK


def run(args: argparse.Namespace) -> int:
    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise CliError(f"{run_dir}: no such run folder")
    config = _settings(run_dir, args.config)
    try:
        record = read_run(run_dir)
    except RunFolderError as exc:
        raise CliError(str(exc)) from None
    geoid = config.outputs.geoid_separation_m
    if args.to == "geojson":
        _emit(json.dumps(run_geojson(record, geoid), indent=2) + "\n", args.out)
    elif args.to == "kml":
        _emit(run_kml(record), args.out)
    elif args.to == "cot":
        udp = udp_address(args.udp) if args.udp else None
        events = run_cot_events(record, config.export.cot, geoid)
        _emit("".join(event + "\n" for event in events), args.out)
        if udp:
            _send_udp(events, args.udp, *udp)
    else:
        return _earthranger(record, config, args)
    print(f"{len(record.animals)} confident animals exported from {run_dir}", file=sys.stderr)
    return ExitCode.OK
