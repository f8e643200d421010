"""Opening an ONNX model in onnxruntime and reading what it says about itself."""

from __future__ import annotations

import ast
import logging
from dataclasses import dataclass
from pathlib import Path

import onnxruntime as ort

from perception.detector.errors import EXPECTED_LAYOUTS, ModelError

log = logging.getLogger(__name__)

Shape = tuple[int | str | None, ...]


@dataclass(frozen=True)
class ModelInfo:
    """The parts of an ONNX model's signature and metadata the detector needs."""

    input_name: str
    input_shape: Shape
    output_names: tuple[str, ...]
    output_shapes: tuple[Shape, ...]
    metadata: dict[str, str]

    @property
    def dynamic_batch(self) -> bool:
        return not isinstance(self.input_shape[0], int)

    def class_names(self) -> dict[int, str] | None:
        """Ultralytics' ``names`` metadata ({0: 'person', ...}), or None where absent or unreadable."""
        text = self.metadata.get("names")
        if not text:
            return None
        try:
            names = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            return None
        if not isinstance(names, dict):
            return None
        return {int(k): str(v) for k, v in names.items()}

    def image_size(self) -> tuple[int, int] | None:
        """Ultralytics' ``imgsz`` metadata as (height, width), or None."""
        text = self.metadata.get("imgsz")
        if not text:
            return None
        try:
            size = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            return None
        if isinstance(size, int):
            return (size, size)
        if isinstance(size, (list, tuple)) and len(size) == 2:
            return (int(size[0]), int(size[1]))
        return None


def _session_options(threads: int) -> ort.SessionOptions:
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.log_severity_level = 3
    return options


def open_session(path: Path, threads: int, providers: tuple[str, ...]) -> tuple[ort.InferenceSession, str]:
    """A session on the first provider in ``providers`` that loads the model.

    Each provider is tried with the ones after it as fallbacks for nodes it
    cannot run, so TensorRT can hand unsupported layers to CUDA or the CPU.
    """
    if not path.is_file():
        raise ModelError(f"{path}: model file not found; {EXPECTED_LAYOUTS}")
    available = set(ort.get_available_providers())
    chain = [p for p in providers if p in available]
    if not chain:
        raise ModelError(
            f"{path}: none of the execution providers {list(providers)} is available "
            f"(onnxruntime has {sorted(available)})"
        )
    last_error: Exception | None = None
    for start in range(len(chain)):
        try:
            session = ort.InferenceSession(str(path), _session_options(threads), providers=chain[start:])
        except Exception as exc:  # onnxruntime raises a zoo of private exception types
            log.debug("%s: provider %s failed: %s", path, chain[start], exc)
            last_error = exc
            continue
        return session, session.get_providers()[0]
    raise ModelError(f"{path}: not a loadable ONNX model ({last_error}); {EXPECTED_LAYOUTS}")


def model_info(session: ort.InferenceSession, path: Path) -> ModelInfo:
    inputs = session.get_inputs()
    if len(inputs) != 1 or len(inputs[0].shape) != 4:
        found = [(i.name, i.shape) for i in inputs]
        raise ModelError(f"{path}: inputs {found} are not one image tensor; {EXPECTED_LAYOUTS}")
    outputs = session.get_outputs()
    return ModelInfo(
        input_name=inputs[0].name,
        input_shape=tuple(inputs[0].shape),
        output_names=tuple(o.name for o in outputs),
        output_shapes=tuple(tuple(o.shape) for o in outputs),
        metadata=dict(session.get_modelmeta().custom_metadata_map),
    )
