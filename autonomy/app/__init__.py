"""The onboard autonomy application (asyncio) and its perception worker.

app = App(config, profile, source, detector, run_dir)   # source.read() -> (index, capture_time_s, image)
summary = await app.run()                                # until RTL + request_stop(), or SIGINT/SIGTERM
"""

from autonomy.app.app import App
from autonomy.app.config import AppSettings
from autonomy.app.perception_worker import CapturedFrame, LatestFrame, PerceptionResult, PerceptionWorker
from autonomy.app.sources import AppFrameSource, StampedSource

__all__ = [
    "App",
    "AppFrameSource",
    "AppSettings",
    "CapturedFrame",
    "LatestFrame",
    "PerceptionResult",
    "PerceptionWorker",
    "StampedSource",
]
