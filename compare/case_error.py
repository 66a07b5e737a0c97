"""The error of a case that cannot be run, and the helpers that keep its messages to one line
(a case's text, a quoted TOML key or a path may hold newlines or hostile values)."""
from __future__ import annotations

from typing import Any


class CaseError(ValueError):
    """A case description that cannot be run (message is one line)."""

    def __init__(self, message: object = "") -> None:
        # user text (a quoted TOML key, a path) may hold newlines: keep the message one line
        super().__init__(one_line(str(message)))



def one_line(msg: str) -> str:
    return " ".join(msg.split())


def show_value(value: Any, limit: int = 60) -> str:
    """A short repr for messages; never fails (an int beyond the digit limit has no str)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return f"an integer of about {value.bit_length() * 0.30103:.0f} digits"
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - whatever a hostile value does, the message stays
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."
