"""YOLO detectors on onnxruntime, one adapter per model family, plus sliced inference.

Sliced full-frame inference follows SAHI (overlapping 640 px slices, an
optional whole-frame pass) but merges only one animal seen twice, a view
cut by a slice border with another slice's view of it, where SAHI's greedy
merging fuses neighbours in a herd (slicing.merge_detections). The ``sahi``
package itself is not a dependency: it pulls in the GUI build of OpenCV,
which clashes with opencv-python-headless on a drone computer without a
display, and it runs slices one at a time where this package hands a model
with a dynamic batch axis all windows in one call.
"""

from perception.detector.config import DetectorConfig, ModelFamily
from perception.detector.detector import OnnxDetector, load_detector
from perception.detector.errors import DetectorError, ImageError, ModelError
from perception.detector.images import read_image
from perception.detection import Detector, FrameContext
from perception.detector.slicing import merge_detections, sliced_windows

__all__ = [
    "Detector",
    "DetectorConfig",
    "DetectorError",
    "FrameContext",
    "ImageError",
    "ModelError",
    "ModelFamily",
    "OnnxDetector",
    "load_detector",
    "merge_detections",
    "read_image",
    "sliced_windows",
]
