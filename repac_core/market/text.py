"""Text from a catalogue or a skill description, made safe to show.

Anyone who publishes writes the summaries and descriptions that ``repac market
search``/``show`` print and the dashboard renders; a terminal escape in them could
clear the screen, recolour text or hide a link (OSC 8). :func:`printable` drops
every escape sequence and control character (keeping newlines and tabs where asked)
and the Unicode controls that reorder text on screen (bidirectional overrides).
HTML escaping is still the page's job: this only removes what no page or terminal
should receive.
"""

from __future__ import annotations

import re

# ESC-introduced sequences (CSI ... final byte, OSC/DCS/APC/PM/SOS ... BEL or ST, two-byte ones)
# and their 8-bit forms (CSI 0x9b, OSC 0x9d, ...), taken whole so no "[2J" debris stays behind.
_SEQUENCE = re.compile(
    r"(?:\x1b\[|\x9b)[0-?]*[ -/]*[@-~]?"  # CSI
    r"|(?:\x1b[\]PX^_]|[\x90\x98\x9d\x9e\x9f])[^\x07\x1b\x9c]*(?:\x07|\x1b\\|\x9c)?"  # OSC, DCS, SOS, PM, APC
    r"|\x1b[ -/]*[0-~]?"  # other escapes (charset selection, keypad modes, ...)
)
# C0 and C1 controls, DEL, and the bidirectional embeddings, overrides and isolates.
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")
_BREAKS = re.compile(r"[\t\n]+")


def printable(text: object, keep_lines: bool = True) -> str:
    """``text`` without escape sequences and control characters.

    ``keep_lines=False`` also turns newlines and tabs into single spaces (one table row).
    Carriage returns always go: they would let a line overwrite what came before it.
    """
    cleaned = _CONTROL.sub("", _SEQUENCE.sub("", str(text)))
    return cleaned if keep_lines else _BREAKS.sub(" ", cleaned)
