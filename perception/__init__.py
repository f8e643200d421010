"""WildLive perception: sliced YOLO detection, sparse LK tracking between scheduled re-detections.

Pure and synchronous: no asyncio, no MAVLink, no simulator imports.
"""

from perception.types import Detection, Track, Window

__all__ = ["Detection", "Track", "Window"]
