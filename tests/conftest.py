"""Shared fixtures: small simulated scenes (session-scoped) and the spec oracle on sys.path."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

warnings.filterwarnings("ignore", message=".*dubious year.*")
warnings.filterwarnings("ignore", category=UserWarning, module="rasterio")


def shared_data() -> Path:
    """The project's shared test data (``../shared/data`` beside the clone; in this workplace
    also ``/work/shared/data``)."""
    here = Path(__file__).resolve().parents[2] / "shared" / "data"
    return here if here.exists() else Path("/work/shared/data")


@pytest.fixture(scope="session")
def simulated(tmp_path_factory):
    """``simulated(sensor, seed, lines=..., samples=...)`` -> output folder (cached per args)."""
    from orthorect.simulate import SimulationOptions, simulate

    cache: dict = {}

    def make(sensor: str = "zy3-nadir", seed: int = 0, lines: int = 96, samples: int = 80,
             **kw) -> Path:
        key = (sensor, seed, lines, samples, tuple(sorted(kw.items())))
        if key not in cache:
            out = tmp_path_factory.mktemp(f"sim-{sensor}-{seed}")
            simulate(out, SimulationOptions(sensor=sensor, seed=seed, lines=lines,
                                            samples=samples, **kw))
            cache[key] = out
        return cache[key]

    return make
