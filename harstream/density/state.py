"""What the density grid and the presence grids share as states: their decay, and their files
(a format name and JSON metadata beside numpy arrays in one ``.npz``, never a pickle)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.errors import DensityError


def decay_factor(t_ns: int | None, t_ref: int | None, half_life_ns: int | None) -> float:
    """2^-((t - t_ref) / h): what a weight stored at ``t_ref`` is worth at ``t`` (1 without a
    half-life or before any time is known)."""
    if half_life_ns is None or t_ns is None or t_ref is None:
        return 1.0
    return float(np.exp2(-(t_ns - t_ref) / half_life_ns))


def save_state(
    path: str | Path, fmt: str, meta: dict[str, Any], **arrays: npt.NDArray[Any]
) -> None:
    """Write ``arrays`` and ``meta`` (JSON-able, with ``format`` = fmt) to ``path``."""
    meta_array = np.array(json.dumps({"format": fmt, **meta}))
    with open(path, "wb") as fh:
        np.savez_compressed(fh, meta=meta_array, **arrays)  # type: ignore[arg-type]


def load_state(
    path: str | Path, fmt: str, what: str, names: tuple[str, ...]
) -> tuple[dict[str, Any], list[npt.NDArray[Any]]]:
    """The metadata and the named arrays of a file written by :func:`save_state` with format
    ``fmt``; anything else is a DensityError saying it is not a ``what``."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            meta = json.loads(str(npz["meta"]))
            if not isinstance(meta, dict) or meta.get("format") != fmt:
                found = meta.get("format") if isinstance(meta, dict) else None
                raise DensityError(f"{path}: unknown {what} format {found!r}")
            return meta, [npz[n] for n in names]
    except (OSError, ValueError, KeyError) as err:
        raise DensityError(f"{path}: not a harstream {what} ({err})") from err
