"""The WildLive tracker: Harris points, pyramidal LK, scheduled re-detection, PoA+IoU association."""
