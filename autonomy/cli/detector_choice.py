"""The detector a command was given: an ONNX model, or the simulator's ground truth (``sim-gt:SCENE``)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from autonomy.cli.errors import CliError

if TYPE_CHECKING:
    from perception.detector import Detector, DetectorConfig

log = logging.getLogger(__name__)

PROJECT_ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class ChosenDetector:
    detector: Detector
    name: str
    sim_gt: bool


def open_detector(model: str, config: DetectorConfig) -> ChosenDetector:
    """``model`` loaded with ``config``; a one-line CliError when it cannot be."""
    from sim.gt_detector import is_sim_gt, load_sim_gt

    if is_sim_gt(model):
        log.warning("detections come from the simulated ground-truth detector (%s), not a model", model)
        detector = load_sim_gt(model)
        return ChosenDetector(detector, model, True)
    from perception.detector import DetectorError, load_detector

    try:
        return ChosenDetector(load_detector(config, model=model), model, False)
    except (DetectorError, OSError) as exc:
        raise CliError(f"{model}: {exc}") from None


def configured_model(config: DetectorConfig) -> Path | None:
    """``detector.model`` as a path (a relative one is taken from the project root); None when empty."""
    if not config.model:
        return None
    path = Path(config.model).expanduser()
    return path if path.is_absolute() else (PROJECT_ROOT / path).resolve()


def model_or_default(requested: str | None, config: DetectorConfig) -> str:
    """The model a command runs: ``--model`` when given, else ``detector.model``, which must exist."""
    if requested:
        return requested
    path = configured_model(config)
    if path is None:
        raise CliError("no --model given and detector.model is empty: give --model MODEL.onnx")
    if not path.is_file():
        raise CliError(
            f"no --model given and detector.model is not there: {path} "
            "(the shared models sit in ../shared/models beside the project); give --model MODEL.onnx"
        )
    log.info("detector: %s (detector.model)", path)
    return str(path)
