"""Progress of the long jobs: a bar only on a terminal, one plain line per stage when piped."""

from __future__ import annotations

import asyncio
import re
from types import SimpleNamespace

from autonomy.cli.demo_cmd import PHASE_POLL_S, show_phases
from autonomy.cli.progress import bar
from autonomy.mission import MissionPhase


def test_a_piped_stage_writes_one_line_when_it_ends(capsys):
    stage = bar(5, "sim render")
    for _ in range(3):
        stage.update()
    stage.update(2)
    assert capsys.readouterr().err == "", "nothing while it runs: no bar into a pipe"
    stage.close()
    stage.close()
    assert re.fullmatch(r"sim render: 5 frames in \d+\.\d s\n", capsys.readouterr().err)


def test_a_stage_of_unknown_length_counts_in_its_unit(capsys):
    with bar(None, "download", unit="file") as stage:
        stage.update()
    assert re.fullmatch(r"download: 1 file in \d+\.\d s\n", capsys.readouterr().err)


def test_the_demo_shows_one_line_per_mission_phase_however_short(capsys):
    app = SimpleNamespace(phases_entered=[], stats=SimpleNamespace(processed=0))

    async def fly() -> None:
        shown = asyncio.create_task(show_phases(SimpleNamespace(app=app)))
        await asyncio.sleep(PHASE_POLL_S * 1.5)  # no phase entered yet: nothing to show
        app.phases_entered.append(MissionPhase.TAKEOFF)
        await asyncio.sleep(PHASE_POLL_S * 0.5)
        app.stats.processed += 4
        await asyncio.sleep(PHASE_POLL_S * 2)
        app.phases_entered += [MissionPhase.TRANSIT, MissionPhase.SEARCH]  # within one look
        await asyncio.sleep(PHASE_POLL_S * 0.5)
        app.stats.processed += 10
        await asyncio.sleep(PHASE_POLL_S * 2)
        shown.cancel()
        await asyncio.gather(shown, return_exceptions=True)

    asyncio.run(fly())
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(" in ")[0] for line in lines] == [
        "demo phase TAKEOFF: 4 frames",
        "demo phase TRANSIT: 0 frames",
        "demo phase SEARCH: 10 frames",
    ]
