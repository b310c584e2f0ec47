"""Errors that name what is wrong and where, so a node can refuse to start in one line."""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong unit or out of range.

    The message always names the file (or parameter source) and the dotted key, and is
    one line: any line break in a part (a library's message) becomes a space.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        source, key, problem = (" ".join(str(part).split()) for part in (source, key, problem))
        self.source = source
        self.key = key
        self.problem = problem
        super().__init__(f"{source}: key '{key}': {problem}")
