"""Perception: people in images and laser scans."""

from __future__ import annotations

import os

THREADS_ENV = "HARSTREAM_THREADS"  # a batch worker is one core: it sets 1


def onnx_threads() -> int:
    """onnxruntime's intra-op threads for the models: 2, or ``$HARSTREAM_THREADS``."""
    try:
        return max(1, int(os.environ.get(THREADS_ENV, "2")))
    except ValueError:
        return 2
