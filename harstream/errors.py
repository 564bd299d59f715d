"""harstream's exceptions: one base, one per pipeline stage.

The CLI turns any :class:`HarstreamError` into one line on stderr and a non-zero exit (2 for a
:class:`UsageError`, 1 for the others).
Third-party errors are wrapped at the stage boundary (``raise SourceError(...) from err``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


class HarstreamError(Exception):
    """Base class of every error harstream raises on purpose."""


class ParameterError(HarstreamError, ValueError):
    """A parameter has a value harstream cannot use (the message names it)."""


class UsageError(ParameterError):
    """A value given on the command line or in a config file that cannot be used: the CLI
    exits 2, as for any usage error."""


class SourceError(HarstreamError):
    """An input file is missing, unreadable or not in the expected format."""


class DensityError(HarstreamError):
    """The density state cannot do what was asked (incompatible merge, bad state file)."""


class ClusteringError(HarstreamError):
    """Clustering or region building failed."""


class SinkError(HarstreamError):
    """An output could not be written."""


def require_positive(**values: float) -> None:
    """Raise ParameterError naming the first value that is not a finite number > 0."""
    import math

    for name, v in values.items():
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ParameterError(f"{name} must be a finite number > 0, got {v!r}")


def read_json(path: str | Path, what: str) -> Any:
    """A JSON file's document; a missing or unreadable file, or one that is not JSON, is a
    SourceError naming ``what`` it should have been."""
    import json

    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError as err:
        raise SourceError(f"{path}: no such file") from err
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise SourceError(f"{path}: not a {what} ({err})") from err
