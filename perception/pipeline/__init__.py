"""The end-to-end tracking pipeline: decode, detect in planned windows, track; synchronous or threaded."""

from perception.pipeline.config import PipelineConfig
from perception.pipeline.pipeline import FrameResult, PipelineStats, TrackingPipeline, TrackingRun, open_pipeline_source

__all__ = ["FrameResult", "PipelineConfig", "PipelineStats", "TrackingPipeline", "TrackingRun", "open_pipeline_source"]
