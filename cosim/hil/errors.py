"""Errors of the hardware-in-the-loop adapter, placed in the toolkit's one exception tree.

LinkError (cosim.errors)
+-- HilError               the CAN side of a link failed (bus down, ECU lost)
    +-- FrameError         one CAN frame was rejected; `reason` says why, the frame is dropped
ScenarioError (cosim.errors)
+-- BridgeFileError        a bridge or ECU file is invalid; every problem with its key path

A FrameError is the documented outcome of decoding bad input: the bridge counts it by reason
and goes on. Any other exception out of a decoder is a bug (the fuzz tests look for them).
"""

from __future__ import annotations

from cosim.errors import LinkError, Problem, ScenarioError

#: Every reason a frame can be rejected for; the bridge keeps one counter per reason.
FRAME_REASONS = ("dlc", "crc", "counter", "incomplete", "format", "value", "range", "unknown_id")


class HilError(LinkError):
    """The CAN side of a hardware-in-the-loop link failed: bus error, lost ECU heartbeat."""


class FrameError(HilError):
    """A CAN frame is rejected and never delivered.

    `reason` is one of FRAME_REASONS: a wrong length (dlc), a checksum mismatch (crc), a
    repeated or mismatched rolling counter (counter), a multi-frame pose without all its parts
    (incomplete), a wrong layout field (format), a non-finite value (value), a value that does
    not fit the fixed-point field when encoding (range), a frame on no route (unknown_id).
    """

    def __init__(self, reason: str, detail: str = ""):
        assert reason in FRAME_REASONS, reason
        self.reason = reason
        super().__init__(f"{reason}: {detail}" if detail else reason)


class BridgeFileError(ScenarioError):
    """A bridge or ECU file is invalid; raised before anything starts, with all problems.

    Examples: an interface python-can does not know, a CAN id outside its 11/29-bit range, a
    64-byte codec on a classical bus, a DBC file that does not parse, an unknown key.
    """

    def __init__(self, problems: list[Problem]):
        super().__init__(problems)
        lines = [f"{len(self.problems)} problem(s) in bridge file:"]
        lines += [f"  - {p}" for p in self.problems]
        self.args = ("\n".join(lines),)
