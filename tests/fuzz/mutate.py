"""Seeded mutations of a file's bytes: bit flips, truncation, zeroed and duplicated ranges,
huge length fields, and for text files absurd values in place of numbers and whole lines.

``mutate(data, rng, text)`` returns the mutated bytes and a short description; the same
generator state gives the same mutation, so a case is reproduced from its number alone.
"""

from __future__ import annotations

import re
import struct

import numpy as np

ABSURD_NUMBERS = (
    "0",
    "-1",
    "-0.0",
    "1e-9",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "340282366920938463463374607431768211456",
    "1.5e400",
    '"five"',
    "[1, 2]",
    "{a = 1}",
    "true",
    "",
)
ABSURD_LINES = (
    "",
    "#",
    "[",
    "=",
    "x = = 1",
    "t,x,y",
    ",,,,,,,,",
    "\x00\x00\x00\x00",
    "\xff\xfe",
    "TRACK.R1=[[",
    "Properties.R999999999999=[1 2 3];",
    "1 2 3 4 5 6 7 8 9 10",
    "a" * 5000,
)
HUGE = (0xFFFFFFFF, 0x7FFFFFFF, 0x80000000, 0xFFFFFFF0, 1 << 24, 0)


def _flip(data: bytearray, rng: np.random.Generator) -> str:
    k = int(rng.integers(1, 17))
    at = rng.integers(0, len(data), k)
    for i in at:
        data[i] ^= 1 << int(rng.integers(0, 8))
    return f"flip {k} bits"


def _truncate(data: bytearray, rng: np.random.Generator) -> str:
    n = int(rng.integers(0, len(data)))
    del data[n:]
    return f"truncate at {n}"


def _zero(data: bytearray, rng: np.random.Generator) -> str:
    start = int(rng.integers(0, len(data)))
    n = int(min(len(data) - start, rng.integers(1, 4097)))
    data[start : start + n] = bytes(n)
    return f"zero {n} at {start}"


def _duplicate(data: bytearray, rng: np.random.Generator) -> str:
    start = int(rng.integers(0, len(data)))
    n = int(min(len(data) - start, rng.integers(1, 8193)))
    chunk = bytes(data[start : start + n])
    at = int(rng.integers(0, len(data) + 1))
    data[at:at] = chunk
    return f"duplicate {n} from {start} at {at}"


def _huge_length(data: bytearray, rng: np.random.Generator) -> str:
    """Replace a little-endian uint32 that looks like a length (1 .. file size) with a huge
    one: record, header, field and array lengths all look like that."""
    n = len(data)
    if n < 8:
        return _flip(data, rng)
    offsets = rng.integers(0, n - 4, 4096)
    values = np.array([struct.unpack_from("<I", data, int(o))[0] for o in offsets])
    plausible = offsets[(values > 0) & (values < n)]
    at = int(plausible[0]) if len(plausible) else int(offsets[0])
    value = int(HUGE[int(rng.integers(0, len(HUGE)))])
    if rng.random() < 0.3:
        value = int(rng.integers(n, 1 << 32))
    struct.pack_into("<I", data, at, value)
    return f"length {value} at {at}"


ABSURD_NS = (0, 1, (1 << 63) - 1, 1 << 63, (1 << 64) - 1, (1 << 64) - 10**9, 10**18)
ABSURD_S = (0, 1, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF)


def _stamp(data: bytearray, rng: np.random.Generator) -> str:
    """Replace a time stamp with an absurd one: a little-endian uint64 that reads as
    nanoseconds since 2001..2100 (MCAP log times, ROS2 stamps) or a uint32 that reads as
    seconds of those years (ROS1 and ROS2 stamps' sec)."""
    n = len(data)
    if n < 16:
        return _flip(data, rng)
    offsets = rng.integers(0, n - 8, 8192)
    if rng.random() < 0.5:
        values = np.array([struct.unpack_from("<Q", data, int(o))[0] for o in offsets])
        hits = offsets[(values > 978_307_200 * 10**9) & (values < 4_102_444_800 * 10**9)]
        value, fmt = int(ABSURD_NS[int(rng.integers(0, len(ABSURD_NS)))]), "<Q"
    else:
        values = np.array([struct.unpack_from("<I", data, int(o))[0] for o in offsets])
        hits = offsets[(values > 978_307_200) & (values < 4_102_444_800)]
        value, fmt = int(ABSURD_S[int(rng.integers(0, len(ABSURD_S)))]), "<I"
    if not len(hits):
        return _huge_length(data, rng)
    at = int(hits[0])
    struct.pack_into(fmt, data, at, value)
    return f"stamp {value} at {at}"


def _number(text: str, rng: np.random.Generator) -> tuple[str, str]:
    spans = [m.span() for m in re.finditer(r"-?\d+(?:\.\d+)?(?:e-?\d+)?|\"[^\"\n]*\"", text)]
    if not spans:
        return text, "no number"
    k = int(rng.integers(1, 4))
    picks = sorted({int(i) for i in rng.integers(0, len(spans), k)}, reverse=True)
    for i in picks:
        a, b = spans[i]
        text = text[:a] + ABSURD_NUMBERS[int(rng.integers(0, len(ABSURD_NUMBERS)))] + text[b:]
    return text, f"absurd value x{len(picks)}"


def _line(text: str, rng: np.random.Generator) -> tuple[str, str]:
    lines = text.split("\n")
    at = int(rng.integers(0, len(lines) + 1))
    new = ABSURD_LINES[int(rng.integers(0, len(ABSURD_LINES)))]
    if rng.random() < 0.5 and at < len(lines):
        lines[at] = new
        return "\n".join(lines), f"line {at} replaced"
    lines.insert(at, new)
    return "\n".join(lines), f"line inserted at {at}"


BINARY = (_flip, _truncate, _zero, _duplicate, _huge_length, _stamp)


def mutate(data: bytes, rng: np.random.Generator, text: bool) -> tuple[bytes, str]:
    """One to three mutations of ``data``; text files also get value and line mutations."""
    out = bytearray(data)
    steps = []
    for _ in range(int(rng.integers(1, 4))):
        if not out:
            out = bytearray(b"\x00")
        if text and rng.random() < 0.6:
            s = out.decode("utf-8", "replace")
            s, what = (_number if rng.random() < 0.6 else _line)(s, rng)
            out = bytearray(s.encode("utf-8", "surrogateescape"))
        else:
            what = BINARY[int(rng.integers(0, len(BINARY)))](out, rng)
        steps.append(what)
    return bytes(out), "; ".join(steps)
