"""``harstream detect``: people in images, as boxes in pixel coordinates."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.cli import help_of
from harstream.engine.values import FILE, FRACTION, PATH, Kind, arg, choice
from harstream.errors import ParameterError, SourceError
from harstream.perception.image import LAYOUTS
from harstream.sinks.files import json_text


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "detect",
        help=help_of("detect"),
        description="Run an image person detector: onnx (YOLOX, YOLOv5/v8, "
        "FastestDet models), depth (head and shoulders in registered depth images, no "
        "weights) or hog (OpenCV's HOG people detector).",
    )
    p.add_argument("images", nargs="+", type=arg(PATH), metavar="IMAGE")
    p.add_argument(
        "--detector",
        type=arg(choice(("onnx", "depth", "hog"))),
        metavar="onnx|depth|hog",
        default=None,
        help="default: onnx with --model, else depth with --depth, else hog",
    )
    p.add_argument(
        "--depth",
        nargs="+",
        type=arg(PATH),
        default=[],
        metavar="D",
        help="registered depth images, one per IMAGE: 16-bit PNG in mm, float TIFF in m, "
        "or .npy in m",
    )
    p.add_argument(
        "--intrinsics",
        type=arg(INTRINSICS),
        metavar="FX,FY,CX,CY",
        help="depth camera intrinsics in pixels (default: a 58 x 45 degree Kinect-like view)",
    )
    p.add_argument(
        "--model", type=arg(FILE), metavar="M.onnx", help="ONNX detector (e.g. yolox_nano.onnx)"
    )
    p.add_argument(
        "--layout",
        type=arg(choice(LAYOUTS)),
        metavar="|".join(LAYOUTS),
        help="output layout (default: from the model)",
    )
    p.add_argument("--score", type=arg(FRACTION), help="minimum score")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    import cv2

    from harstream.perception.depth import DepthDetector
    from harstream.perception.image import HogDetector, OnnxDetector

    kind = args.detector or ("onnx" if args.model else "depth" if args.depth else "hog")
    if kind == "onnx":
        if not args.model:
            raise ParameterError("--detector onnx needs --model M.onnx")
        det: Any = OnnxDetector(args.model, args.layout, args.score)
    elif kind == "depth":
        if len(args.depth) != len(args.images):
            raise ParameterError(
                f"--detector depth needs one --depth image per IMAGE "
                f"({len(args.images)} images, {len(args.depth)} depth images)"
            )
    else:
        det = HogDetector() if args.score is None else HogDetector(score=args.score)
    out = []
    for k, path in enumerate(args.images):
        if not path.is_file():
            raise SourceError(f"{path}: no such file")
        if kind == "depth":
            depth = read_depth(args.depth[k])
            K = intrinsics(args.intrinsics, depth.shape)
            boxes = DepthDetector(K).detect_depth(depth)
            if args.score is not None:
                boxes = boxes[boxes[:, 4] >= args.score]
        else:
            bgr = cv2.imdecode(np.fromfile(path, dtype=np.uint8), cv2.IMREAD_COLOR)
            if bgr is None:
                raise SourceError(f"{path}: not an image OpenCV can read")
            boxes = det.detect(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        out.append(
            {
                "image": str(path),
                "boxes": [
                    [round(float(v), 2) for v in b[:4]] + [round(float(b[4]), 4)]
                    for b in np.asarray(boxes)
                ],
            }
        )
    if args.json:
        print(json_text(out), end="")
    else:
        for item in out:
            print(f"{item['image']}: {len(item['boxes'])} people")
            for b in item["boxes"]:
                print(f"  ({b[0]:.0f}, {b[1]:.0f}) - ({b[2]:.0f}, {b[3]:.0f})  score {b[4]:.2f}")
    return 0


def read_depth(path: Path) -> npt.NDArray[np.float32]:
    """A depth image in metres, NaN where there is none (16-bit = mm, float = m, .npy = m)."""
    import cv2

    if not path.is_file():
        raise SourceError(f"{path}: no such file")
    if path.suffix.lower() == ".npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except ValueError as err:
            raise SourceError(f"{path}: not a depth array ({err})") from err
    else:
        arr = cv2.imdecode(np.fromfile(path, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        if arr is None:
            raise SourceError(f"{path}: not an image OpenCV can read")
    if arr.ndim != 2:
        raise SourceError(f"{path}: a depth image has one channel, this one has {arr.shape[2]}")
    if arr.dtype == np.uint16:
        out = arr.astype(np.float32) / 1000.0
    elif arr.dtype.kind == "f":
        out = arr.astype(np.float32)
    else:
        raise SourceError(f"{path}: depth must be 16-bit (mm) or float (m), got {arr.dtype}")
    out[~np.isfinite(out) | (out <= 0)] = np.nan
    return np.asarray(out, dtype=np.float32)


def _intrinsics(value: Any) -> tuple[float, ...]:
    vals = tuple(float(v) for v in str(value).split(","))
    if len(vals) != 4 or not all(np.isfinite(vals)) or vals[0] <= 0 or vals[1] <= 0:
        raise ValueError(value)
    return vals


INTRINSICS = Kind("FX,FY,CX,CY in pixels (FX, FY > 0)", _intrinsics)


def intrinsics(given: tuple[float, ...] | None, shape: tuple[int, ...]) -> npt.NDArray[np.float64]:
    """K from ``(fx, fy, cx, cy)``, or a 58 x 45 degree view centred on the image."""
    h, w = shape[:2]
    if given is None:
        fx = (w / 2) / np.tan(np.radians(58.0) / 2)
        fy = (h / 2) / np.tan(np.radians(45.0) / 2)
        given = (fx, fy, (w - 1) / 2, (h - 1) / 2)
    fx, fy, cx, cy = given
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
