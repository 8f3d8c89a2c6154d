"""One short simulated pipeline run shared by the pipeline and command tests (rendering is the slow part)."""
import pytest

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.run import run_pipeline

ALL_VARIANTS = ["raw", "lut", "lut+vision", "lut+pnp", "vision", "truth"]
N_FRAMES = 24
DROPOUT = (0.30, 0.20)  # s after the first frame: frames 9..15 have no tracker record within 0.1 s


@pytest.fixture(scope="session")
def sim_run(tmp_path_factory, ctx):
    out = tmp_path_factory.mktemp("sim_run")
    config = PipelineConfig.simulated("unc-lab", n_frames=N_FRAMES, variants=ALL_VARIANTS, dropouts=[DROPOUT],
                                      save_source=True, stills=[3])
    result = run_pipeline(config, out, show_progress=False, ctx=ctx)
    return config, out, result

