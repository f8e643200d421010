"""Every command the link hands to its transport is in the command record, even when its sender is cancelled."""

from __future__ import annotations

import asyncio

import pytest

from autonomy.outputs.commands import CommandKind, CommandRecord
from autonomy.replay.dry_vehicle import DryLink
from autonomy.types import Setpoint, SetpointKind


class SlowLink(DryLink):
    """A dry link whose setpoints take a while to go out, as MAVSDK's do on a loaded machine."""

    def __init__(self) -> None:
        super().__init__(clock=lambda: 0.0, gimbal=True)
        self.sent: list[Setpoint] = []

    async def _setpoint(self, setpoint: Setpoint) -> bool:
        await asyncio.sleep(0.05)
        self.sent.append(setpoint)
        return True


def test_a_setpoint_in_flight_when_its_sender_is_cancelled_is_sent_and_recorded():
    async def scenario() -> tuple[SlowLink, list[CommandRecord]]:
        link, records = SlowLink(), []
        link.on_command = records.append
        setpoint = Setpoint(0.0, SetpointKind.VELOCITY_NED, 1.0, 2.0, 0.0, 90.0)
        sender = asyncio.create_task(link.send_setpoint(setpoint))
        await asyncio.sleep(0.01)
        sender.cancel()
        with pytest.raises(asyncio.CancelledError):
            await sender
        return link, records

    link, records = asyncio.run(scenario())
    assert len(link.sent) == 1
    assert [(r.kind, r.governed["north"], r.governed["east"], r.accepted) for r in records] == [
        (CommandKind.SETPOINT, 1.0, 2.0, True)
    ]
