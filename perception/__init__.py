"""WildLive perception: sliced YOLO detection, sparse LK tracking between scheduled re-detections.

Blocking, no asyncio (the pipeline runs threads of its own), no MAVLink, no simulator imports.

As a library: a detector is anything with the perception.detector.Detector methods, told
each frame's FrameContext with the call; a tracker is a perception.tracking.Tracker, made
per frame size by a TrackerFactory; perception.pipeline.TrackingPipeline runs one with the
other over a frame source (``track`` writes MOT rows and reports progress per frame).
"""

from perception.types import Detection, Track, Window

__all__ = ["Detection", "Track", "Window"]
