"""Errors raised for bad input: one line naming the file, the path in it and what was expected."""

from __future__ import annotations

import difflib

__all__ = ['ConfigError', 'suggest']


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
        return f"{prefix}{where}{self.detail}"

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
