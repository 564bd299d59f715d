"""Image person detectors behind one interface: ``detect(image) -> (N, 5) boxes``.

Boxes are (x0, y0, x1, y1, score) in pixels of the input image, person class only.

* :class:`OnnxDetector` runs any ONNX person/object detector with onnxruntime. The output layout
  is recognised from the model's shapes (or given): ``yolox`` ((1, N, 85) with N anchor points over
  strides 8/16/32, raw grid offsets), ``yolov5`` ((1, 3 N, 85), decoded centre/size, objectness),
  ``yolov8`` ((1, 84, N), decoded, no objectness), ``fastestdet`` ((1, 85, H, W), one cell grid).
  Pre-processing follows each: letterbox top-left with 114 (YOLOX, BGR 0..255), letterbox centred
  /255 RGB (YOLOv5/v8), plain resize /255 BGR (FastestDet). Then score threshold and NMS.
* :class:`HogDetector`: OpenCV's HOG + linear SVM people detector, the RGB baseline.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError, SourceError
from harstream.geometry.boxes import iou_matrix
from harstream.observation import FloatArray
from harstream.perception import onnx_threads

LAYOUTS = ("yolox", "yolov5", "yolov8", "fastestdet")
DEFAULT_SCORE = {"yolox": 0.35, "yolov5": 0.35, "yolov8": 0.35, "fastestdet": 0.5}


class Detector(Protocol):
    """An image person detector."""

    def detect(self, image: npt.NDArray[np.uint8]) -> FloatArray:
        """(N, 5) person boxes (x0, y0, x1, y1, score), pixels; ``image`` is (H, W, 3) RGB."""
        ...


def nms(boxes: FloatArray, iou: float = 0.45) -> FloatArray:
    """Greedy non-maximum suppression of (N, 5) boxes, highest score first."""
    if len(boxes) == 0:
        return boxes.reshape(0, 5)
    order = np.argsort(-boxes[:, 4], kind="stable")
    b = boxes[order]
    overlap = iou_matrix(b, b)
    keep = np.ones(len(b), dtype=bool)
    for i in range(len(b)):
        if keep[i]:
            later = np.arange(len(b)) > i
            keep[later & (overlap[i] > iou)] = False
    return np.asarray(b[keep])


class OnnxDetector:
    """An ONNX detector run with onnxruntime (person = class 0, as in COCO).

    Args:
        model: path of the ``.onnx`` file.
        layout: one of LAYOUTS, or None to recognise it from the output shape.
        score: minimum person score (default per layout: DEFAULT_SCORE).
        iou: NMS overlap.
        threads: onnxruntime intra-op threads (default :func:`onnx_threads`).
    """

    def __init__(
        self,
        model: str | Path,
        layout: str | None = None,
        score: float | None = None,
        iou: float = 0.45,
        threads: int | None = None,
    ) -> None:
        import onnxruntime as ort

        threads = onnx_threads() if threads is None else threads

        if layout is not None and layout not in LAYOUTS:
            raise ParameterError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
        path = Path(model)
        if not path.is_file():
            raise SourceError(f"{path}: no such model file")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        try:
            self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        except Exception as err:  # onnxruntime's own exception types
            raise SourceError(f"{path}: not a usable ONNX model ({err})") from err
        inp = self.session.get_inputs()[0]
        self.input = inp.name
        shape = inp.shape
        if len(shape) != 4 or not all(isinstance(v, int) for v in shape[2:]):
            raise SourceError(f"{path}: expected a fixed (1, 3, H, W) input, got {shape}")
        self.height, self.width = int(shape[2]), int(shape[3])
        out_shape = self.session.get_outputs()[0].shape
        self.layout = layout or recognise_layout(out_shape, self.height, self.width)
        self.score = DEFAULT_SCORE[self.layout] if score is None else float(score)
        self.iou = iou

    def detect(self, image: npt.NDArray[np.uint8]) -> FloatArray:
        """(N, 5) person boxes of an (H, W, 3) RGB image."""
        import cv2

        if image.ndim == 2:
            image = np.repeat(image[..., None], 3, axis=2)
        h0, w0 = image.shape[:2]
        if self.layout == "fastestdet":
            x = cv2.resize(image[..., ::-1], (self.width, self.height)).astype(np.float32) / 255.0
            out = self._run(x)
            return self._fastestdet(out, w0, h0)
        r = min(self.height / h0, self.width / w0)
        nh, nw = round(h0 * r), round(w0 * r)
        canvas = np.full((self.height, self.width, 3), 114, dtype=np.uint8)
        if self.layout == "yolox":
            canvas[:nh, :nw] = cv2.resize(image[..., ::-1], (nw, nh))
            out = self._run(canvas.astype(np.float32))
            return self._yolox(out, r)
        dy, dx = (self.height - nh) // 2, (self.width - nw) // 2
        canvas[dy : dy + nh, dx : dx + nw] = cv2.resize(image, (nw, nh))
        out = self._run(canvas.astype(np.float32) / 255.0)
        return self._yolo_decoded(out, r, dx, dy, objectness=self.layout == "yolov5")

    def _run(self, hwc: npt.NDArray[np.float32]) -> FloatArray:
        blob = np.ascontiguousarray(hwc.transpose(2, 0, 1)[None])
        return np.asarray(self.session.run(None, {self.input: blob})[0], dtype=np.float64)

    def _finish(self, xyxy: FloatArray, score: FloatArray) -> FloatArray:
        keep = score >= self.score
        return nms(np.column_stack([xyxy[keep], score[keep]]), self.iou)

    def _yolox(self, out: FloatArray, r: float) -> FloatArray:
        p = out[0]
        grids, strides = [], []
        for s in (8, 16, 32):
            gh, gw = self.height // s, self.width // s
            yv, xv = np.meshgrid(np.arange(gh), np.arange(gw), indexing="ij")
            grids.append(np.stack([xv, yv], -1).reshape(-1, 2))
            strides.append(np.full((gh * gw, 1), s))
        grid, stride = np.concatenate(grids), np.concatenate(strides)
        xy = (p[:, :2] + grid) * stride
        wh = np.exp(p[:, 2:4]) * stride
        score = p[:, 4] * p[:, 5]
        xyxy = np.column_stack([xy - wh / 2, xy + wh / 2]) / r
        return self._finish(xyxy, score)

    def _yolo_decoded(
        self, out: FloatArray, r: float, dx: int, dy: int, objectness: bool
    ) -> FloatArray:
        p = out[0] if objectness else out[0].T  # v8: (84, N) -> (N, 84)
        xy, wh = p[:, :2], p[:, 2:4]
        score = p[:, 4] * p[:, 5] if objectness else p[:, 4]
        xyxy = np.column_stack([xy - wh / 2, xy + wh / 2])
        xyxy = (xyxy - np.array([dx, dy, dx, dy])) / r
        return self._finish(xyxy, score)

    def _fastestdet(self, out: FloatArray, w0: int, h0: int) -> FloatArray:
        p = out[0]  # (85, gh, gw)
        _, gh, gw = p.shape
        rows, cols = np.meshgrid(np.arange(gh), np.arange(gw), indexing="ij")
        obj, cls = p[0], p[5]
        score = (np.clip(obj, 0, 1) ** 0.6) * (np.clip(cls, 0, 1) ** 0.4)
        score[p[5:].argmax(axis=0) != 0] = 0.0  # as the reference decoder: person must win
        cx = (cols + np.tanh(p[1])) / gw
        cy = (rows + np.tanh(p[2])) / gh
        w, h = 1 / (1 + np.exp(-p[3])), 1 / (1 + np.exp(-p[4]))
        xyxy = np.column_stack(
            [
                ((cx - w / 2) * w0).ravel(),
                ((cy - h / 2) * h0).ravel(),
                ((cx + w / 2) * w0).ravel(),
                ((cy + h / 2) * h0).ravel(),
            ]
        )
        return self._finish(xyxy, score.ravel())


def recognise_layout(shape: list[object], height: int, width: int) -> str:
    """The output layout from an output shape and the input size."""
    cells = sum((height // s) * (width // s) for s in (8, 16, 32))
    dims = [d if isinstance(d, int) else -1 for d in shape]
    if len(dims) == 4 and dims[1] == 85:
        return "fastestdet"
    if len(dims) == 3 and dims[2] == 85:
        if dims[1] == cells:
            return "yolox"
        if dims[1] == 3 * cells:
            return "yolov5"
    if len(dims) == 3 and dims[1] == 84 and dims[2] == cells:
        return "yolov8"
    raise SourceError(f"cannot tell the detector's output layout from shape {shape}; pass --layout")


class HogDetector:
    """OpenCV's default HOG people detector (64 x 128 window), scores from the SVM margin."""

    def __init__(self, score: float = 0.3, scale: float = 1.05, iou: float = 0.45) -> None:
        import cv2

        self.hog = cv2.HOGDescriptor()
        self.hog.setSVMDetector(
            np.asarray(cv2.HOGDescriptor.getDefaultPeopleDetector(), np.float32)
        )
        self.score, self.scale, self.iou = score, scale, iou

    def detect(self, image: npt.NDArray[np.uint8]) -> FloatArray:
        """(N, 5) person boxes of an (H, W, 3) RGB or (H, W) grey image."""
        import cv2

        grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        rects, weights = self.hog.detectMultiScale(
            grey, winStride=(8, 8), padding=(8, 8), scale=self.scale
        )
        if len(rects) == 0:
            return np.empty((0, 5))
        r = np.asarray(rects, dtype=np.float64)
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        score = 1 / (1 + np.exp(-w))  # SVM margin to (0, 1)
        boxes = np.column_stack([r[:, 0], r[:, 1], r[:, 0] + r[:, 2], r[:, 1] + r[:, 3], score])
        return nms(boxes[score >= self.score], self.iou)
