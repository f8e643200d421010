"""YOLO detectors on onnxruntime, one adapter per model family, plus sliced inference."""
