"""The detector on ONNX graphs built here byte by byte: batching, layouts that fit no family."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest

from perception.detector import DetectorConfig, ModelError, ModelFamily, load_detector
from perception.types import Window

FLOAT, INT64 = 1, 7


def _varint(value: int) -> bytes:
    value &= (1 << 64) - 1
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        out.append(byte | (0x80 if value else 0))
        if not value:
            return bytes(out)


def _int(field: int, value: int) -> bytes:
    return _varint(field << 3) + _varint(value)


def _bytes(field: int, payload: bytes | str) -> bytes:
    data = payload.encode() if isinstance(payload, str) else payload
    return _varint(field << 3 | 2) + _varint(len(data)) + data


def _value_info(name: str, dims: list[int | str]) -> bytes:
    shape = b"".join(_bytes(1, _bytes(2, d) if isinstance(d, str) else _int(1, d)) for d in dims)
    tensor_type = _int(1, FLOAT) + _bytes(2, shape)
    return _bytes(1, name) + _bytes(2, _bytes(1, tensor_type))


def _tensor(name: str, values: np.ndarray) -> bytes:
    data_type = INT64 if values.dtype == np.int64 else FLOAT
    dims = b"".join(_int(1, d) for d in values.shape)
    return dims + _int(2, data_type) + _bytes(8, name) + _bytes(9, values.tobytes())


def _node(op: str, inputs: list[str], outputs: list[str]) -> bytes:
    return b"".join(_bytes(1, i) for i in inputs) + b"".join(_bytes(2, o) for o in outputs) + _bytes(4, op)


def _model(nodes: list[bytes], inputs: list[bytes], outputs: list[bytes], initializers: list[bytes]) -> bytes:
    graph = (
        b"".join(_bytes(1, n) for n in nodes)
        + _bytes(2, "synthetic")
        + b"".join(_bytes(5, t) for t in initializers)
        + b"".join(_bytes(11, i) for i in inputs)
        + b"".join(_bytes(12, o) for o in outputs)
    )
    opset = _bytes(1, "") + _int(2, 13)
    return _int(1, 8) + _bytes(8, opset) + _bytes(7, graph)


def _grid_model(path: Path, batch: int | str) -> Path:
    """A 32x32 "detector" whose 1x6x21 output is read straight from the input pixels.

    The six rows are R, G, B at image rows 0 and 1 of the first 21 columns;
    the box rows are scaled back to 0-255 so a pixel value is a coordinate.
    Anchor j's cx, cy, w, h, class-0 and class-1 scores come from column j.
    """
    nodes = [
        _node("Slice", ["images", "starts", "ends", "axes"], ["sliced"]),
        _node("Reshape", ["sliced", "shape"], ["rows"]),
        _node("Mul", ["rows", "gain"], ["output0"]),
    ]
    initializers = [
        _tensor("starts", np.array([0, 0], dtype=np.int64)),
        _tensor("ends", np.array([2, 21], dtype=np.int64)),
        _tensor("axes", np.array([2, 3], dtype=np.int64)),
        _tensor("shape", np.array([0, 6, 21], dtype=np.int64)),
        _tensor("gain", np.array([255, 255, 255, 255, 1, 1], dtype=np.float32).reshape(1, 6, 1)),
    ]
    model = _model(
        nodes,
        [_value_info("images", [batch, 3, 32, 32])],
        [_value_info("output0", [batch, 6, 21])],
        initializers,
    )
    path.write_bytes(model)
    return path


def _paint(tile: np.ndarray, column: int, cx: int, cy: int, w: int, h: int, class_id: int, score: float) -> None:
    """Write one anchor into a BGR tile so the grid model reads it back."""
    rgb_rows = {(0, 0): cx, (0, 1): cy, (1, 0): w, (1, 1): h, (2, class_id): round(score * 255)}
    for (channel, row), value in rgb_rows.items():
        tile[row, column, 2 - channel] = value


@pytest.fixture(scope="module")
def tiles_and_truth() -> tuple[np.ndarray, list[Window], list[tuple[float, float, float, float, int]]]:
    """Ten 32x32 windows side by side, each holding one box at a different place."""
    frame = np.zeros((32, 320, 3), dtype=np.uint8)
    windows, truth = [], []
    for k in range(10):
        tile = frame[:, 32 * k : 32 * (k + 1)]
        cx, cy, w, h = 10 + k, 12 + (k % 3), 8 + k % 4, 6 + k % 5
        _paint(tile, column=k + 3, cx=cx, cy=cy, w=w, h=h, class_id=k % 2, score=0.8)
        windows.append(Window(32 * k, 0, 32, 32))
        truth.append((32 * k + cx - w / 2, cy - h / 2, 32 * k + cx + w / 2, cy + h / 2, k % 2))
    return frame, windows, truth


@pytest.mark.parametrize("batch", ["batch", 1])
def test_windows_come_back_in_order_at_frame_coordinates(tmp_path, tiles_and_truth, batch):
    frame, windows, truth = tiles_and_truth
    detector = load_detector(_grid_model(tmp_path / "grid.onnx", batch), class_filter=(), max_batch=4)
    assert detector.dynamic_batch is (batch == "batch")
    assert detector.family == "ultralytics-detect"
    assert detector.class_names[:2] == ("person", "bicycle"), "COCO names are the fallback"
    results = detector.detect_windows(frame, windows)
    assert len(results) == len(windows)
    for found, (x1, y1, x2, y2, class_id) in zip(results, truth):
        assert len(found) == 1
        assert found[0].box == pytest.approx((x1, y1, x2, y2), abs=1e-3)
        assert found[0].class_id == class_id
        assert found[0].score == pytest.approx(0.8, abs=0.01)


def test_outputs_that_fit_no_family_name_the_path_and_the_layouts(tmp_path):
    path = tmp_path / "identity.onnx"
    path.write_bytes(
        _model(
            [_node("Identity", ["images"], ["features"])],
            [_value_info("images", [1, 3, 64, 64])],
            [_value_info("features", [1, 3, 64, 64])],
            [],
        )
    )
    with pytest.raises(ModelError) as err:
        load_detector(path)
    message = str(err.value)
    assert str(path) in message
    assert "1x(4+nc)xN" in message and "1x32xHmxWm" in message and "1xNx(5+nc)" in message


def test_a_family_override_that_does_not_fit_is_refused(tmp_path):
    path = _grid_model(tmp_path / "grid.onnx", 1)
    with pytest.raises(ModelError) as err:
        load_detector(path, family=ModelFamily.YOLOX)
    assert str(path) in str(err.value) and "as yolox" in str(err.value)


def test_providers_fall_back_in_order_with_one_log_line(tmp_path, caplog):
    path = _grid_model(tmp_path / "grid.onnx", 1)
    with caplog.at_level(logging.INFO, logger="perception.detector"):
        detector = load_detector(
            path, providers=("TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider")
        )
    expected = ort.get_available_providers()
    in_use = next(
        p for p in ("TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider") if p in expected
    )
    assert detector.provider == in_use
    lines = [r.getMessage() for r in caplog.records if r.levelno >= logging.INFO]
    assert len(lines) == 1 and in_use in lines[0] and "grid.onnx" in lines[0]


def test_no_usable_provider_is_refused(tmp_path):
    path = _grid_model(tmp_path / "grid.onnx", 1)
    with pytest.raises(ModelError, match="execution providers"):
        load_detector(path, providers=("NoSuchExecutionProvider",))


def test_a_config_and_overrides_both_reach_the_detector(tmp_path):
    path = _grid_model(tmp_path / "grid.onnx", 1)
    detector = load_detector(DetectorConfig(model=str(path), threads=2), score_threshold=0.9)
    assert (detector.config.threads, detector.config.score_threshold) == (2, 0.9)
    assert detector.path == path and detector.input_size == (32, 32)
    with pytest.raises(ModelError, match="no model configured"):
        load_detector(DetectorConfig(model=""))
