"""Shared fixtures: small simulated scenes (session-scoped), the spec oracle on sys.path, and
the one data policy for tests that need ``../shared/data`` (:func:`data_required`,
:func:`no_data`): a missing file fails the test under ``CI=true`` (CI has the data) and skips it,
naming the file, everywhere else."""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

warnings.filterwarnings("ignore", message=".*dubious year.*")
warnings.filterwarnings("ignore", category=UserWarning, module="rasterio")


def shared_data() -> Path:
    """The project's shared test data (``../shared/data`` beside the clone; in this workplace
    also ``/work/shared/data``; ``ORTHORECT_SHARED_DATA`` overrides both, e.g. to check this
    policy with a folder that does not exist)."""
    if os.environ.get("ORTHORECT_SHARED_DATA"):
        return Path(os.environ["ORTHORECT_SHARED_DATA"])
    here = Path(__file__).resolve().parents[2] / "shared" / "data"
    return here if here.exists() else Path("/work/shared/data")


def no_data(what: str) -> None:
    """The test cannot run without ``what`` from the shared data: a failure under ``CI=true``
    (CI has the data, so its absence there is a broken checkout), a skip elsewhere."""
    msg = f"shared test data missing: {what}"
    if os.environ.get("CI", "").strip().lower() in ("true", "1", "yes"):
        pytest.fail(msg + " (CI=true: CI must have ../shared/data)", pytrace=False)
    pytest.skip(msg)


def data_required(*paths: str) -> pytest.MarkDecorator:
    """Mark a test (or ``pytestmark`` a module) as needing ``paths`` under :func:`shared_data`
    (no paths: the folder itself); checked at setup by :func:`no_data`'s policy."""
    return pytest.mark.needs_data(*paths)


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", "needs_data(*paths): files under ../shared/data the test "
                            "needs (missing: fail under CI=true, skip elsewhere)")


def pytest_runtest_setup(item) -> None:
    for mark in item.iter_markers("needs_data"):
        missing = [shared_data() / p for p in (mark.args or ("",))]
        missing = [str(p) for p in missing if not p.exists()]
        if missing:
            no_data(", ".join(missing))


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
