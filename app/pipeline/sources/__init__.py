"""Where the pipeline's frames and tracker readings come from (:class:`~.base.Source`)."""
from __future__ import annotations

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.sources.base import Source, SourceFrame


def open_source(config: PipelineConfig, ctx=None) -> Source:
    """The source ``config.source`` names; ``ctx`` is the GL context a simulated camera renders with."""
    if config.source == "sim":
        from arreg.app.pipeline.sources.simulated import SimSource
        return SimSource(config, ctx)
    if config.source == "recording":
        from arreg.app.pipeline.sources.recorded import RecordingSource
        return RecordingSource(config, ctx)
    from arreg.app.pipeline.sources.live import LiveSource  # opens devices: only when asked for
    return LiveSource(config, ctx)


__all__ = ["Source", "SourceFrame", "open_source"]
