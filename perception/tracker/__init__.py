"""The WildLive tracker: Harris points, pyramidal LK, scheduled re-detection, PoA+IoU association."""

from perception.tracker.config import TrackerConfig
from perception.tracker.tracker import WildLiveTracker, run_detector

__all__ = ["TrackerConfig", "WildLiveTracker", "run_detector"]
