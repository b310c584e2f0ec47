"""Errors that name what is wrong and where, so a node can refuse to start in one line."""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong unit or out of range.

    The message always names the file (or parameter source) and the dotted key.
    """

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        super().__init__(f"{source}: key '{key}': {problem}")
