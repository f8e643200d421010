"""What every wildlive command does alike: exit codes, --json, --version, -v, plain help, no simulator in `run`."""

from __future__ import annotations

import argparse
import ast
import json
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from autonomy.cli import build_parser, errors, main
from autonomy.cli.errors import ExitCode
from tests.helpers import REPO

DOCUMENTED = {"success": 0, "a check failed": 1, "usage, config or input error": 2, "interrupted": 130}
ONE_BOX = "1,1,10,10,20,20,1,-1,-1,-1\n2,1,11,10,20,20,1,-1,-1,-1\n"


def wildlive(*argv) -> subprocess.CompletedProcess:
    """The command in a fresh interpreter, output captured (so stderr is no terminal)."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, "-m", "autonomy.cli", *map(str, argv)],
        check=False,
        capture_output=True,
        text=True,
        cwd=REPO,
        env=env,
        timeout=120,
    )


def fresh_modules(code: str) -> set[str]:
    """The modules a fresh interpreter has loaded after ``code``."""
    script = f"import sys\n{code}\nprint('MODULES', *sys.modules)"
    done = subprocess.run(
        [sys.executable, "-c", script],
        check=False,
        capture_output=True,
        text=True,
        cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        timeout=120,
    )
    listed = [line.split()[1:] for line in done.stdout.splitlines() if line.startswith("MODULES ")]
    assert len(listed) == 1, done.stderr
    return set(listed[0])


def every_parser() -> list[tuple[str, argparse.ArgumentParser]]:
    found = []

    def walk(parser: argparse.ArgumentParser, name: str) -> None:
        found.append((name, parser))
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for command, sub in action.choices.items():
                    walk(sub, f"{name} {command}")

    walk(build_parser(), "wildlive")
    return found


def internal_class_names() -> set[str]:
    """Compound CamelCase class names of the code (SafetyGovernor, not Track): words no user should need."""
    names = set()
    for package in ("autonomy", "perception", "sim"):
        for path in (REPO / package).rglob("*.py"):
            names.update(
                node.name
                for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
                if isinstance(node, ast.ClassDef)
            )
    return {name for name in names if re.fullmatch(r"_?[A-Z][a-z0-9]+(?:[A-Z][A-Za-z0-9]*)+", name)}


def run_main(*argv) -> int:
    return main([str(a) for a in argv])


def quick_failing_config(tmp_path: Path) -> Path:
    """A configuration preflight FAILs at once: its mission profile does not exist."""
    config = tmp_path / "fails.yaml"
    config.write_text(
        f"detector:\n  model: {tmp_path / 'none.onnx'}\n"
        f"app:\n  profile: {tmp_path / 'missing_profile.yaml'}\n  mavlink_url: udpin://127.0.0.1:14977\n"
        "preflight:\n  connect_timeout_s: 0.5\n  telemetry_timeout_s: 0.5\n  camera_timeout_s: 0.5\n"
    )
    return config


# ---- exit codes ------------------------------------------------------------------------------


def test_the_exit_codes_are_the_documented_table():
    assert {code.name: int(code) for code in ExitCode} == {
        "OK": 0, "CHECK_FAILED": 1, "USAGE": 2, "INTERRUPTED": 130,
    }  # fmt: skip
    table = errors.__doc__
    for outcome, code in DOCUMENTED.items():
        assert re.search(rf"^\|[^|\n]*{re.escape(outcome)}[^|\n]*\|\s*{code}\s*\|$", table, re.MULTILINE), outcome


def test_success_exits_0(capsys):
    assert main(["config", "show"]) == 0
    assert "control_rate_hz" in capsys.readouterr().out


def test_a_preflight_fail_exits_1_from_preflight_and_from_run(tmp_path, capsys):
    config = quick_failing_config(tmp_path)
    assert run_main("preflight", "--config", config) == 1
    assert "NOT READY" in capsys.readouterr().out
    assert run_main("run", "--config", config, "--out", tmp_path / "run") == 1
    err = capsys.readouterr().err
    assert "wildlive: preflight failed: config; fix it or pass --force" in err and "Traceback" not in err


@pytest.mark.parametrize("argv", [["run"], ["sim", "render"], ["track", "--tracker", "kalman"], ["nonesuch"]])
def test_a_usage_error_exits_2(argv, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    assert "usage: wildlive" in capsys.readouterr().err


def test_a_config_error_exits_2(tmp_path, capsys):
    config = tmp_path / "bad.yaml"
    config.write_text("app:\n  control_rate_hz: -5\n")
    assert run_main("config", "show", config) == 2
    assert "app.control_rate_hz" in capsys.readouterr().err


def test_ctrl_c_exits_130():
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    argv = [sys.executable, "-m", "autonomy.cli", "sim", "vehicle", "--target", "udp://127.0.0.1:14979"]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env)
    try:
        assert process.stdout.readline().startswith("sim vehicle:")
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=30)
    finally:
        process.kill()
    assert process.returncode == 130
    assert "wildlive: interrupted" in err and "Traceback" not in err


def test_the_systemd_unit_stops_on_a_preflight_refusal_or_a_config_error():
    unit = (REPO / "scripts" / "wildlive.service").read_text()
    assert re.search(r"^Restart=on-failure$", unit, re.MULTILINE)
    prevented = re.search(r"^RestartPreventExitStatus=(.*)$", unit, re.MULTILINE)
    assert prevented and {int(ExitCode.CHECK_FAILED), int(ExitCode.USAGE)} <= set(map(int, prevented.group(1).split()))


# ---- --json, --version, -v -------------------------------------------------------------------


def test_every_json_flag_prints_json_and_nothing_else_on_stdout(tmp_path):
    mot = tmp_path / "mot.txt"
    mot.write_text(ONE_BOX)
    evaluated = wildlive("eval", "--gt", mot, "--pred", mot, "--json")
    assert evaluated.returncode == 0, evaluated.stderr
    assert json.loads(evaluated.stdout)["overall"]["mota"] == 1.0
    checked = wildlive("preflight", "--config", quick_failing_config(tmp_path), "--json")
    assert checked.returncode == 1, checked.stderr
    assert json.loads(checked.stdout)["ok"] is False
    assert "NOT READY" in checked.stderr, "the table is for people: on stderr"
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text('{"frames": 0}')
    reported = wildlive("report", run, "--json")
    assert reported.returncode == 0, reported.stderr
    assert Path(json.loads(reported.stdout)["report"]) == run / "report.html"
    flags = [parser for _, parser in every_parser() for action in parser._actions if "--json" in action.option_strings]
    assert len(flags) == 3, "a new --json flag needs its case here"


def test_preflight_json_file_keeps_the_table_on_stdout(tmp_path, capsys):
    report = tmp_path / "report.json"
    assert run_main("preflight", "--config", quick_failing_config(tmp_path), "--json", report) == 1
    assert "NOT READY" in capsys.readouterr().out
    assert json.loads(report.read_text())["ok"] is False


def test_version_prints_the_project_version():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    done = wildlive("--version")
    assert done.returncode == 0
    assert done.stdout == f"wildlive {project['version']}\n"


@pytest.mark.parametrize("argv, verbose", [
    (["config", "show"], False),
    (["-v", "config", "show"], True),
    (["config", "-v", "show"], True),
    (["config", "show", "-v"], True),
    (["demo", "--verbose"], True),
    (["sim", "render", "x.yaml", "--out", "o", "-v"], True),
])  # fmt: skip
def test_verbose_is_taken_before_or_after_the_command(argv, verbose):
    assert build_parser().parse_args(argv).verbose is verbose


# ---- help text -------------------------------------------------------------------------------


def test_help_is_written_for_users():
    internal = internal_class_names()
    assert {"SafetyGovernor", "TrackingPipeline"} <= internal, "the class names were found"
    parsers = every_parser()
    assert len(parsers) > 14, "every command and action"
    for name, parser in parsers:
        text = parser.format_help()
        assert "``" not in text and ":class:" not in text and ":func:" not in text, name
        leaked = sorted(internal.intersection(re.findall(r"\w+", text)))
        assert leaked == [], f"{name} --help names internal classes {leaked}"
    top = build_parser().format_help()
    assert "composes perception" not in top


# ---- lazy imports ----------------------------------------------------------------------------


@pytest.mark.parametrize("code", [
    "import autonomy.cli",
    "from autonomy.cli import main\ntry:\n    main(['run', '--help'])\nexcept SystemExit:\n    pass",
])  # fmt: skip
def test_the_onboard_service_loads_no_simulator(code):
    modules = fresh_modules(code)
    assert "autonomy.cli.run_cmd" in modules, "the code ran"
    assert sorted(m for m in modules if m == "sim" or m.startswith("sim.")) == []


def test_a_simulator_command_loads_it_when_it_runs(tmp_path):
    modules = fresh_modules(
        "from autonomy.cli import main\n"
        f"main(['sim', 'render', {str(REPO / 'configs/scenarios/herd_crossing.yaml')!r}, '--out', {str(tmp_path)!r}, "
        "'--resolution', 'hd', '--frames', '1'])"
    )
    assert "sim.world.recording" in modules


# ---- progress --------------------------------------------------------------------------------


def test_a_piped_render_writes_one_plain_progress_line(tmp_path):
    started = time.perf_counter()
    done = wildlive(
        "sim",
        "render",
        REPO / "configs/scenarios/herd_crossing.yaml",
        "--out",
        tmp_path,
        "--resolution",
        "hd",
        "--frames",
        "2",
    )
    assert done.returncode == 0, done.stderr
    assert "\r" not in done.stderr, "no bar redrawn into a pipe"
    lines = [line for line in done.stderr.splitlines() if line.startswith("sim render:")]
    assert len(lines) == 1, done.stderr
    seconds = float(re.fullmatch(r"sim render: 2 frames in (\d+\.\d) s", lines[0]).group(1))
    assert 0 < seconds <= time.perf_counter() - started
