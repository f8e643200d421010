"""Errors the detector raises for bad models and bad images."""

EXPECTED_LAYOUTS = (
    "expected an ONNX model with one image input 1x3xHxW and outputs laid out as "
    "Ultralytics detect 1x(4+nc)xN, Ultralytics segment 1x(4+nc+32)xN plus prototypes 1x32xHmxWm, "
    "or YOLOX 1xNx(5+nc), where N is the number of grid cells at strides 8/16/32"
)


class DetectorError(ValueError):
    """Something handed to the detector cannot be used; the message names it."""


class ModelError(DetectorError):
    """A model file is missing, is not ONNX, or has outputs that fit no family."""


class ImageError(DetectorError):
    """An image file is missing or cannot be decoded."""
