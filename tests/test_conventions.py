"""Every reader says which conventions it chose, once per process (the orthorect.readers log)."""

from __future__ import annotations

import logging

import pytest
from conftest import data_required, shared_data

from orthorect.readers import read_dimap_physical, read_spot5_dimap, read_spot5_geom, read_zy3
from orthorect.readers._conventions import forget

DATA = shared_data()
CASES = {
    "zy3": (read_zy3, DATA / "zy3"),
    "pleiades": (read_dimap_physical, DATA / "pleiades" / "PHRDIMAP_P1BP--2018122638935449CP.XML"),
    "spot5-geom": (read_spot5_geom, DATA / "spot5" / "spot5-1.geom"),
    "spot5-dimap": (read_spot5_dimap, DATA / "spot5" / "hrs_antarctica_METADATA.DIM.xml"),
}


@pytest.mark.parametrize("name", [pytest.param(n, marks=data_required(str(p.relative_to(DATA))))
                                  for n, (_, p) in CASES.items()])
def test_conventions_logged_once_per_process(name, caplog):
    reader, path = CASES[name]
    forget()
    with caplog.at_level(logging.INFO, logger="orthorect.readers"):
        reader(path)
        reader(path)
    lines = [r.getMessage() for r in caplog.records if r.name == "orthorect.readers"]
    mine = [m for m in lines if m.startswith(f"{name} convention: ")]
    assert len(mine) >= 3, lines  # the pixel origin, the look direction, the attitude at least
    assert len(mine) == len(set(mine)), "a convention was logged twice"
    text = " ".join(mine).lower()
    assert "line" in text and ("look" in text or "line of sight" in text)
