"""``harstream detect``: people in images, as boxes in pixel coordinates."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from harstream.cli.common import fraction
from harstream.errors import ParameterError, SourceError
from harstream.perception.image import LAYOUTS


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "detect",
        help="people in images (boxes, pixels)",
        description="Run an image person detector: onnx (YOLOX, YOLOv5/v8, "
        "FastestDet models) or hog (OpenCV's HOG people detector).",
    )
    p.add_argument("images", nargs="+", type=Path, metavar="IMAGE")
    p.add_argument(
        "--detector",
        choices=("onnx", "hog"),
        default=None,
        help="default: onnx when --model is given, else hog",
    )
    p.add_argument("--model", type=Path, help="ONNX detector (e.g. yolox_nano.onnx)")
    p.add_argument("--layout", choices=LAYOUTS, help="output layout (default: from the model)")
    p.add_argument("--score", type=fraction, help="minimum score")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    import cv2

    from harstream.perception.image import HogDetector, OnnxDetector

    kind = args.detector or ("onnx" if args.model else "hog")
    if kind == "onnx":
        if not args.model:
            raise ParameterError("--detector onnx needs --model M.onnx")
        det: Any = OnnxDetector(args.model, args.layout, args.score)
    else:
        det = HogDetector() if args.score is None else HogDetector(score=args.score)
    out = []
    for path in args.images:
        if not path.is_file():
            raise SourceError(f"{path}: no such file")
        bgr = cv2.imdecode(np.fromfile(path, dtype=np.uint8), cv2.IMREAD_COLOR)  # no OpenCV warning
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
        print(json.dumps(out, indent=1))
    else:
        for item in out:
            print(f"{item['image']}: {len(item['boxes'])} people")
            for b in item["boxes"]:
                print(f"  ({b[0]:.0f}, {b[1]:.0f}) - ({b[2]:.0f}, {b[3]:.0f})  score {b[4]:.2f}")
    return 0
