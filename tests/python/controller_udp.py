"""A scripted plant for ``cablerobot-controller`` (docs/embedded.md, "Protocol").

Starts the controller on 127.0.0.1 (any free port), sends it state datagrams from a socket
on 127.0.0.1 and reads the torque replies; used by test_sil.py and test_bad_input.py. Every
wait is bounded (a reply 5 s, the process 20 s): a test never hangs.
"""

from __future__ import annotations

import pathlib
import re
import socket
import struct
import subprocess
from typing import List, Optional, Sequence, Tuple

import numpy as np

STATE_MAGIC = 0x31535243  # "CRS1"
TORQUE_MAGIC = 0x31545243  # "CRT1"
STATE_FINAL = 1
TORQUE_GAIN_HELD, TORQUE_SAFE_STOP, TORQUE_REFUSED, TORQUE_LIMITED = 1, 2, 4, 8


class ControllerSession:
    """One controller process and the plant's socket."""

    def __init__(self, controller: str, robot: str, scenario: pathlib.Path, extra: Sequence[str]):
        self.process = subprocess.Popen(
            [controller, robot, str(scenario), "--listen", "127.0.0.1:0", *extra],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert self.process.stdout is not None
        first = self.process.stdout.readline()
        match = re.search(r"listening on 127\.0\.0\.1:(\d+)", first)
        if match is None:
            self.process.kill()
            raise AssertionError(f"controller did not start: {first!r}")
        self.address = ("127.0.0.1", int(match.group(1)))
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind(("127.0.0.1", 0))
        self.socket.settimeout(5.0)
        self.out = ""
        self.err = ""

    def send(self, sequence: int, t: float, x: np.ndarray, flags: int = 0) -> None:
        values = np.asarray(x, dtype="<f8")
        header = struct.pack("<IIdHH", STATE_MAGIC, sequence, t, values.size, flags)
        self.socket.sendto(header + values.tobytes(), self.address)

    def reply(self) -> Tuple[int, float, int, np.ndarray]:
        """The next torque message: (sequence, time, flags, torques)."""
        data = self.socket.recv(65536)
        magic, sequence, t, count, flags = struct.unpack_from("<IIdHH", data)
        assert magic == TORQUE_MAGIC and len(data) == 20 + 8 * count, data[:20]
        return sequence, t, flags, np.frombuffer(data[20:], dtype="<f8").copy()

    def exchange(
        self, sequence: int, t: float, x: np.ndarray, flags: int = 0
    ) -> Tuple[int, float, int, np.ndarray]:
        self.send(sequence, t, x, flags)
        return self.reply()

    def finish(self) -> int:
        """Waits for the process (20 s at most) and returns its exit status."""
        try:
            self.out, self.err = self.process.communicate(timeout=20)
        finally:
            if self.process.poll() is None:
                self.process.kill()
                self.process.communicate()
            self.socket.close()
        return self.process.returncode


def run_session(
    controller: str,
    scenario: pathlib.Path,
    states: List[Tuple[float, Optional[np.ndarray]]],
    x0: np.ndarray,
    extra: Sequence[str] = (),
) -> Tuple[ControllerSession, List[Tuple[int, float, int, np.ndarray]], int]:
    """Sends `states` (time, state; None: x0) numbered 1, 2, ...; returns the session, the
    replies received until the controller stopped, and its exit status."""
    session = ControllerSession(controller, "dual_stage", scenario, extra)
    replies = []
    try:
        for i, (t, x) in enumerate(states):
            last = i == len(states) - 1
            replies.append(
                session.exchange(i + 1, t, x0 if x is None else x, STATE_FINAL if last else 0)
            )
            if replies[-1][2] & TORQUE_SAFE_STOP:
                break
    finally:
        code = session.finish()
    return session, replies, code
