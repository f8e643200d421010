"""The sockets a process has open for incoming traffic, read from /proc (Linux), to audit what the app exposes.

A TCP socket counts as listening in state LISTEN; a UDP socket counts when it
is bound but not connected, since anyone may then send to it. Connected UDP
sockets (a client talking to one peer) do not count.
"""

from __future__ import annotations

import ipaddress
import os
from dataclasses import dataclass
from pathlib import Path

_TCP_LISTEN = "0A"
_UDP_UNCONNECTED = "07"
_TABLES = {"tcp": _TCP_LISTEN, "tcp6": _TCP_LISTEN, "udp": _UDP_UNCONNECTED, "udp6": _UDP_UNCONNECTED}


@dataclass(frozen=True)
class ListeningSocket:
    protocol: str  # "tcp" or "udp"
    address: str
    port: int

    @property
    def loopback_only(self) -> bool:
        return ipaddress.ip_address(self.address).is_loopback

    def __str__(self) -> str:
        host = f"[{self.address}]" if ":" in self.address else self.address
        return f"{self.protocol}://{host}:{self.port}"


def socket_inodes(pid: int) -> set[int]:
    """Inodes of the sockets among ``pid``'s open file descriptors (those that vanish while read are skipped)."""
    inodes = set()
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in os.listdir(fd_dir):
        try:
            target = os.readlink(fd_dir / fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(int(target[len("socket:[") : -1]))
    return inodes


def listening_sockets(pid: int) -> set[ListeningSocket]:
    """Every TCP listener and unconnected bound UDP socket that process ``pid`` holds."""
    inodes = socket_inodes(pid)
    found = set()
    for table, listening_state in _TABLES.items():
        path = Path(f"/proc/{pid}/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], int(fields[9])
            if inode in inodes and state == listening_state:
                address, port = _decode(local)
                found.add(ListeningSocket(table.rstrip("6"), address, port))
    return found


def _decode(hex_address: str) -> tuple[str, int]:
    """'0100007F:3A98' -> ('127.0.0.1', 15000); IPv6 is four little-endian 32-bit words."""
    host, port = hex_address.split(":")
    raw = bytes.fromhex(host)
    # the kernel prints each 32-bit word in host (little-endian) order
    packed = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
    return str(ipaddress.ip_address(packed)), int(port, 16)
