"""Errors raised for bad input: one line naming the file, the path in it and what was expected."""

from __future__ import annotations

import difflib

__all__ = ['ConfigError', 'suggest', 'printable', 'shown', 'MAX_MESSAGE_CHARS']

#: A message longer than this is cut (a bad value can be a whole file: never echo it in full).
MAX_MESSAGE_CHARS = 300


def printable(text: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``text`` on one line with control characters escaped (no terminal escape sequence, no newline
    reaches the terminal or a report) and cut to ``limit`` characters."""
    out = "".join(c if c.isprintable() else ascii(c)[1:-1] for c in str(text))
    return out if len(out) <= limit else out[: limit - 1] + "…"


def shown(value, limit: int = 40) -> str:
    """A short form of a bad input value for a message: its repr when that is short, else its type and size
    (a value can be a whole file or a huge list, which must not be echoed)."""
    if isinstance(value, (list, tuple, dict)) and len(value) > 10:
        kind = "a mapping" if isinstance(value, dict) else "a list"
        return f"{kind} of {len(value)} items"
    if isinstance(value, str) and len(value) > limit:
        return f"a text of {len(value)} characters ({printable(repr(value[:limit - 10]))}…)"
    text = printable(repr(value), 10 * limit)
    return text if len(text) <= limit else f"{type(value).__name__} {text[:limit - 1]}…"


class ConfigError(ValueError):
    """Bad input in a configuration or a network description.

    The message is a single line ``file: path.in.file: what was expected, got what``; CLIs print it and
    exit with code 2.
    """

    def __init__(self, path: str, message: str, source: str | None = None):
        self.path = path
        self.source = source
        self.detail = message
        super().__init__(self._format())

    def _format(self) -> str:
        where = f"{self.path}: " if self.path else ""
        prefix = f"{self.source}: " if self.source else ""
        return printable(f"{prefix}{where}{self.detail}")

    def with_source(self, source: str) -> "ConfigError":
        """The same error, attributed to ``source`` (a file name)."""
        return ConfigError(self.path, self.detail, source)


def suggest(name: str, valid) -> str:
    """' (did you mean 'x'?)' for the nearest valid name, or a list of the valid names."""
    valid = sorted(valid)
    close = difflib.get_close_matches(name, valid, n=1, cutoff=0.6)
    if close:
        return f" (did you mean '{close[0]}'?)"
    if len(valid) <= 12:
        return f" (valid: {', '.join(valid)})"
    return ""
