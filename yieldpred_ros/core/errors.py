"""Domain error types. Each message is built first and says what was wrong and where."""

from __future__ import annotations


class YieldpredError(Exception):
    """Base of every error this package raises on purpose."""


class InputDataError(YieldpredError):
    """A data file (CSV, map YAML, bag) is malformed; the message names file, line and column."""

    def __init__(
        self,
        message: str,
        *,
        path: str | None = None,
        line: int | None = None,
        column: str | None = None,
    ) -> None:
        where = []
        if path is not None:
            where.append(str(path))
        if line is not None:
            where.append(f"line {line}")
        if column is not None:
            where.append(f"column {column!r}")
        text = f"{': '.join([', '.join(where)]) + ': ' if where else ''}{message}"
        super().__init__(text)
        self.path = path
        self.line = line
        self.column = column


class MapError(InputDataError):
    """The intersection map is missing something or is inconsistent (names the YAML key)."""


class ModelFileError(YieldpredError):
    """A saved model file is missing, of another version, or has inconsistent contents."""


class ConfigError(YieldpredError):
    """A parameter or command-line value is out of range; the message names it."""


class SimulationError(YieldpredError):
    """The SUMO simulation could not be built or run."""
