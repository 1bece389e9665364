"""Issue 15's leftovers: ``simulate -q`` is silent, ``batch --resume`` wants the STAC Item a
job asked for, the shift estimate of ``compare`` on pairs with known sub-pixel shifts, PSNR."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from orthorect.cli import main
from orthorect.validate import phase_correlation, psnr


def _waves(rng, flat: bool, k: int = 80):
    """An analytic non-periodic texture (the truth of a shifted copy is exact)."""
    f = rng.uniform(0.02, 0.3, k) if flat else np.exp(rng.uniform(np.log(0.005),
                                                                   np.log(0.3), k))
    amp = np.ones(k) if flat else 1 / f
    th, ph = rng.uniform(0, 2 * np.pi, k), rng.uniform(0, 2 * np.pi, k)
    c, s = np.cos(th)[:, None, None], np.sin(th)[:, None, None]

    def at(y, x):
        return np.sum(amp[:, None, None] * np.cos(2 * np.pi * f[:, None, None] * (c * x + s * y)
                                                  + ph[:, None, None]), axis=0)

    return at


@pytest.mark.parametrize(("flat", "noise", "tol"), [(True, 0.0, 0.01), (True, 0.2, 0.05),
                                                    (False, 0.2, 0.5)])
def test_the_shift_of_pairs_with_known_sub_pixel_shifts(flat, noise, tol):
    """Measured by bench/phase_correlation.py (RMS 0.0021, 0.0109, 0.156 px; largest 0.005,
    0.028, 0.29 px over 30 pairs): here 6 pairs each, within about twice the largest. The 1/f
    noisy pairs once gave 16 px RMS (the integer peak of the phase-only spectrum)."""
    rng = np.random.default_rng(7)
    yy, xx = np.mgrid[0:192, 0:192].astype(float)
    for _ in range(6):
        at = _waves(rng, flat)
        d = rng.uniform(-3, 3, 2)
        a, b = at(yy, xx), at(yy + d[0], xx + d[1])  # a(x) = b(x - d)
        a = a + rng.normal(0, noise * a.std(), a.shape)
        b = b + rng.normal(0, noise * a.std(), b.shape)
        got = np.array(phase_correlation(a, b, np.ones(a.shape, bool)))
        assert np.hypot(*(got - d)) < tol, (d, got)


def test_psnr_is_the_formula_over_the_mask():
    rng = np.random.default_rng(3)
    b = rng.uniform(10, 250, (40, 50))
    a = b + rng.normal(0, 2.0, b.shape)
    m = rng.random(b.shape) > 0.3
    a[~m] = 1e6  # outside the mask: not counted
    mse = np.mean((a[m] - b[m]) ** 2)
    peak = b[m].max() - b[m].min()
    assert psnr(a, b, m) == pytest.approx(10 * np.log10(peak**2 / mse), rel=1e-12)
    assert psnr(a, b, m, peak=255.0) == pytest.approx(10 * np.log10(255.0**2 / mse), rel=1e-12)
    assert psnr(b, b.copy(), m) == float("inf")


def test_simulate_quiet_prints_nothing(tmp_path):
    r = CliRunner().invoke(main, ["simulate", str(tmp_path / "s"), "--lines", "64",
                                  "--samples", "64", "-q"])
    assert r.exit_code == 0 and r.output == "", r.output
    assert (tmp_path / "s" / "image.tif").exists()
    r = CliRunner().invoke(main, ["simulate", str(tmp_path / "t"), "--lines", "64",
                                  "--samples", "64"])
    assert r.exit_code == 0 and "simulated" in r.output


def test_resume_wants_the_stac_item_the_job_asked_for(tmp_path):
    from orthorect.batch import check_complete, read_manifest

    runner = CliRunner()
    assert runner.invoke(main, ["simulate", str(tmp_path / "s"), "--lines", "64",
                                "--samples", "64", "-q"]).exit_code == 0
    s = tmp_path / "s"
    man = tmp_path / "jobs.csv"
    man.write_text("image,model,dem,out,stac\n"
                   f"{s / 'image.tif'},{s / 'truth.json'},{s / 'dem.tif'},a.tif,yes\n"
                   f"{s / 'image.tif'},{s / 'truth.json'},{s / 'dem.tif'},b.tif,no\n")
    out = tmp_path / "out"
    r = runner.invoke(main, ["batch", str(man), "--out-dir", str(out), "-q"])
    assert r.exit_code == 0, r.output
    a, b = read_manifest(man, out)
    assert check_complete(a)[:2] == (True, "complete") and check_complete(b)[0]
    item = out / "a.stac.json"
    text = item.read_text()
    item.unlink()
    assert check_complete(a)[:2] == (False, "no STAC Item a.stac.json (the job asks for one)")
    assert check_complete(b)[0]  # asked for none
    doc = json.loads(text)
    doc["assets"]["data"]["href"] = "b.tif"
    item.write_text(json.dumps(doc))
    assert check_complete(a)[1] == "STAC Item a.stac.json is not an Item of the output"
    item.write_text("{")
    assert check_complete(a)[1] == "STAC Item a.stac.json is not an Item of the output"
    item.write_text(text)
    assert check_complete(a)[0]
    # --resume runs the job again without its Item, and writes it
    item.unlink()
    r = runner.invoke(main, ["batch", str(man), "--out-dir", str(out), "--resume", "-q"])
    assert r.exit_code == 0 and item.exists() and check_complete(a)[0]
    rep = json.loads((out / "batch-report.json").read_text())
    assert {j["id"]: j["status"] for j in rep["jobs"]} == {"a.tif": "ok", "b.tif": "skipped"}


def test_an_ortho_run_opens_its_image_once_besides_its_reader(simulated, tmp_path,
                                                              monkeypatch):
    """The image's metadata is read once (io/image.py) and passed along: the crop's offset and
    size, --height's surface, the bands; the reader thread opens it once more for the pixels.
    (Before: 4 opens in the main thread: the offset, the crop size, --height, the bands.)"""
    import threading

    import rasterio

    from orthorect.io.image import read_image_info

    s = simulated("zy3-nadir", seed=3, lines=64, samples=64)
    # a crop with its offset in its geotransform (a pure translation without CRS)
    with rasterio.open(s / "image.tif") as src:
        data, prof = src.read(window=((8, 56), (4, 60))), src.profile
    prof.update(height=48, width=56, transform=rasterio.Affine(1, 0, 4, 0, 1, 8), crs=None)
    crop = tmp_path / "crop.tif"
    with rasterio.open(crop, "w", **prof) as dst:
        dst.write(data)
    info = read_image_info(crop)
    assert (info.size, info.offset, info.count, info.dtypes) == ((48, 56), (8, 4), 1,
                                                                 ("uint16",))
    opened: list[str] = []
    real, lock = rasterio.open, threading.Lock()

    def counting(path, *a, **kw):
        if str(path) == str(crop):
            with lock:
                opened.append(threading.current_thread().name)
        return real(path, *a, **kw)

    monkeypatch.setattr(rasterio, "open", counting)
    r = CliRunner().invoke(main, ["ortho", str(crop), "--model", str(s / "truth.json"),
                                  "--height", "300", "-o", str(tmp_path / "o.tif"), "-q"])
    assert r.exit_code == 0, r.output
    main_thread = threading.main_thread().name
    assert opened.count(main_thread) == 1 and len(opened) == 2, opened
    with real(tmp_path / "o.tif") as ds:
        assert json.loads(ds.tags()["ORTHORECT"])  # written
