"""Regression tests of the defects the review of the session's changes found (H7): each test
fails on the code before its fix."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import rasterio
from click.testing import CliRunner
from rasterio.enums import ColorInterp

from orthorect.cli import main


@pytest.fixture(scope="module")
def rgba(simulated, tmp_path_factory):
    """A simulated scene and an RGBA copy of its image (uint16, alpha 0 on the first 10
    samples, 255 elsewhere: bands.py takes any non-zero alpha as valid)."""
    d = simulated("zy3-nadir", 3, lines=64, samples=64)
    with rasterio.open(d / "image.tif") as src:
        a, prof = src.read(1), src.profile
    prof.update(count=4)
    path = tmp_path_factory.mktemp("review") / "rgba.tif"
    alpha = np.full(a.shape, 255, a.dtype)
    alpha[:, :10] = 0
    with rasterio.open(path, "w", **prof) as dst:
        dst.write(np.stack([a, a // 2, a // 3, alpha]))
        dst.colorinterp = [ColorInterp.red, ColorInterp.green, ColorInterp.blue,
                           ColorInterp.alpha]
    return d, path


def _ortho(d, image, out, *extra):
    return CliRunner().invoke(main, ["ortho", str(image), "--model", str(d / "truth.json"),
                                     "--dem", str(d / "dem.tif"), "-o", str(out),
                                     "--overwrite", *extra])


@pytest.mark.parametrize("extra", [[], ["--cog", "--co", "BLOCKSIZE=128",
                                        "--co", "OVERVIEW_RESAMPLING=AVERAGE"]])
def test_alpha_and_cog_options_raise_no_gdal_warning(rgba, tmp_path, monkeypatch, caplog,
                                                     extra):
    """An output with an alpha band asked GDAL for ALPHA=UNASSOCIATED (not one of GDAL's
    values: a warning on every RGBA or --dst-alpha run); --cog gave the COG driver's own
    options (BLOCKSIZE ...) to the temporary GTiff too ('driver GTiff does not support')."""
    import orthorect.io.raster as raster

    monkeypatch.setattr(raster, "_SAID", set())  # GDAL warnings are said once per process
    d, image = rgba
    out = tmp_path / "o.tif"
    with caplog.at_level(logging.WARNING, logger="orthorect"):
        r = _ortho(d, image, out, *extra)
    assert r.exit_code == 0, r.output
    said = [m for m in caplog.messages if "GDAL" in m]
    assert said == [], said
    with rasterio.open(out) as ds:
        assert ds.colorinterp[-1] == ColorInterp.alpha and ds.count == 4
        assert ds.read(4)[ds.read(1) > 0].min() > 0  # alpha: valid where data
        if extra:
            assert ds.block_shapes[0] == (128, 128)
            assert ds.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG"


def test_te_outside_the_scene_names_te(rgba, tmp_path):
    """``--te`` outside the footprint was refused as ``--bounds``, an option not given."""
    d, _ = rgba
    r = _ortho(d, d / "image.tif", tmp_path / "o.tif", "--te", "1", "2", "3", "4",
               "--res", "2")
    assert r.exit_code != 0 and "--te 1 2 3 4: outside the scene" in r.output, r.output
    assert not (tmp_path / "o.tif").exists()


def test_dem_fill_with_height_is_refused(rgba, tmp_path):
    """``--dem-fill`` with ``--height``: a flat surface has no holes; it 'filled' cells beyond
    the flat surface's ends and said so, a warning about nothing the user has."""
    d, _ = rgba
    r = CliRunner().invoke(main, ["ortho", str(d / "image.tif"), "--model",
                                  str(d / "truth.json"), "--height", "100", "--dem-fill", "5",
                                  "-o", str(tmp_path / "o.tif")])
    assert r.exit_code == 2 and "--dem-fill" in r.output and "--height" in r.output, r.output
    assert not (tmp_path / "o.tif").exists()


@pytest.mark.parametrize("case", ["float32-rgba", "uint16-5-bands", "int16-occlusion",
                                  "int8", "rgba-nodata"])
def test_alpha_that_gdal_ignores_gets_a_dataset_mask(rgba, simulated, tmp_path, case):
    """GDAL takes the alpha band as the mask only of 2- or 4-band Byte/UInt16 datasets: a
    Float32 RGBA, a 4-band multispectral image with --dst-alpha (5 bands) or an Int16 output
    read as all valid (no mask; the STAC footprint the whole rectangle, the quicklook opaque)."""
    from rasterio.enums import MaskFlags

    d, image = rgba
    extra = ["-ot", "Float32"]
    if case == "uint16-5-bands":
        with rasterio.open(image) as src:
            a, prof = src.read(), src.profile
        image = tmp_path / "ms4.tif"
        with rasterio.open(image, "w", **prof) as dst:  # 4 data bands: no alpha here
            dst.write(np.stack([a[0], a[1], a[2], a[0] // 4]))
        extra = ["--dst-alpha"]
    elif case == "rgba-nodata":  # a nodata beside the alpha: GDAL's mask follows the nodata
        extra = ["--nodata", "5"]
    elif case == "int8":  # alpha_max was 255 for Int8 too: -1 once cast, all transparent
        image, extra = d / "image.tif", ["--dst-alpha", "-ot", "Int8"]
    elif case == "int16-occlusion":
        d = simulated("zy3-nadir", 5, lines=64, samples=64, terrain="city", roll=22.0)
        image, extra = d / "image.tif", ["--dst-alpha", "-ot", "Int16", "--occlusion", "mask"]
    out = tmp_path / "o.tif"
    r = _ortho(d, image, out, *extra)
    assert r.exit_code == 0, r.output
    with rasterio.open(out) as ds:
        assert ds.colorinterp[-1] == ColorInterp.alpha
        assert MaskFlags.per_dataset in ds.mask_flag_enums[0]
        alpha, mask = ds.read(ds.count), ds.dataset_mask()
    assert np.array_equal(mask > 0, alpha > 0)
    assert set(np.unique(alpha)) == {0, 127 if case == "int8" else
                                     255 if case == "float32-rgba" else 65535 if
                                     case in ("uint16-5-bands", "rgba-nodata") else 32767}
    assert 0.05 < (mask == 0).mean() < 0.9  # the test is not vacuous: both kinds occur
    if case == "int16-occlusion":  # hidden pixels have data yet are masked
        assert "hidden" in r.output


@pytest.mark.parametrize("extra,says", [
    (["--co", "COMPRESS=JPEG"], "(--co COMPRESS=JPEG): JPEGSetupEncode"),  # 16-bit JPEG
    # tiles smaller than the 512 px GTiff blocks: the codec failed at the close, silently;
    # the output was renamed as complete with every pixel 0
    (["--co", "COMPRESS=JPEG", "--tile", "64"], "(--co COMPRESS=JPEG): JPEGSetupEncode"),
    (["--co", "COMPRESS=WEBP", "--tile", "64"], "(--co COMPRESS=WEBP): "),
    (["--cog", "--co", "TILING_SCHEME=NOPE"], "--cog: GDAL cannot write the output with"),
    (["--cog", "--co", "BLOCKSIZE=100"], "--co BLOCKSIZE=100 with --cog: a COG's tiles are"),
])
def test_creation_options_gdal_refuses_late_are_one_line(rgba, tmp_path, extra, says):
    """Creation options GDAL refuses only when writing tiles or the COG (not when creating
    the file) ended in a traceback (rasterio's 'Write failed', a CPLE error) after all the
    work, or in an empty output; now one line naming them (a block written in memory before
    any work, BLOCKSIZE checked), nothing left."""
    d, _ = rgba
    r = _ortho(d, d / "image.tif", tmp_path / "o.tif", *extra)
    assert r.exit_code == 2 and isinstance(r.exception, SystemExit), r.output
    assert says in r.output and "Traceback" not in r.output, r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_projected_dem_extent_is_not_called_lon_lat(simulated, tmp_path):
    """A UTM DSM that misses the footprint was said to span 'lon 462193.2..' (metres)."""
    from orthorect.dem import Dem, Grid
    from orthorect.errors import OrthorectError
    from orthorect.geomodel import dem_extent
    from orthorect.model.sensor import SensorModel
    from orthorect.scene.io import load

    d = simulated("zy3-nadir", 3, lines=64, samples=64, dem_crs="utm")
    dem = Dem.open(d / "dem.tif")
    assert dem_extent(dem).startswith("x ") and "in EPSG:326" in dem_extent(dem)
    g = dem.grid
    half = Dem(Grid(g.data[:, : g.data.shape[1] // 4], g.transform, g.crs, "cut.tif"))
    with pytest.raises(OrthorectError, match=r"DEM spans x [0-9.]+\.\.[0-9.]+, y .* in EPSG"):
        SensorModel(load(d / "truth.json")).footprint(half)
    lonlat = Dem.open(simulated("zy3-nadir", 3, lines=64, samples=64) / "dem.tif")
    assert dem_extent(lonlat).startswith("lon ")


def test_nodata_at_the_clipping_end_is_said(rgba, tmp_path, caplog):
    """``-ot Byte --nodata 255`` of a 16-bit scene: every pixel above 255 is clipped to the
    nodata (95 % of the simulated scene's valid pixels), silently; the clipping warning now
    says so (and not for a nodata the clipping cannot reach)."""
    d, _ = rgba
    for nd, says in (("255", True), ("7", False)):
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="orthorect"):
            r = _ortho(d, d / "image.tif", tmp_path / "o.tif", "-ot", "Byte", "--nodata", nd)
        assert r.exit_code == 0, r.output
        clip = [m for m in caplog.messages if "are clipped" in m]
        assert len(clip) == 1
        assert ("become nodata (--nodata 255)" in clip[0]) == says, clip
    with rasterio.open(tmp_path / "o.tif") as ds:  # the trap is real on this scene
        assert np.mean(ds.read(1)[ds.dataset_mask() > 0] == 255) > 0.3


def test_cog_with_a_lossy_codec_compresses_once(rgba, tmp_path, monkeypatch, caplog):
    """``--cog --co COMPRESS=JPEG``: the temporary GTiff was JPEG too, so the pixels were
    compressed twice and the alpha band's edges blurred before the COG driver made its mask
    of them (2.4 % of a simulated scene's pixels changed validity). Now the temporary file is
    lossless: the COG's mask is the lossless output's, exactly. Without --cog the alpha band
    itself is lossy: said."""
    from orthorect.ortho.plan import lossy

    assert lossy({"COMPRESS": "JPEG"}) and lossy({"COMPRESS": "WEBP"})
    assert not lossy({"COMPRESS": "WEBP", "WEBP_LOSSLESS": "YES"})
    assert lossy({"COMPRESS": "LERC", "MAX_Z_ERROR": "0.5"}) and not lossy({"COMPRESS": "LERC"})
    assert not lossy({"COMPRESS": "DEFLATE"}) and not lossy({})
    d, _ = rgba
    outs = {}
    for name, extra in (("lossless", ["--cog"]), ("jpeg", ["--cog", "--co", "COMPRESS=JPEG"]),
                        ("plain", ["--co", "COMPRESS=JPEG"])):
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="orthorect"):
            r = _ortho(d, d / "image.tif", tmp_path / f"{name}.tif", "-ot", "Byte",
                       "--dst-alpha", *extra)
        assert r.exit_code == 0, r.output
        said = any("alpha is compressed with loss" in m for m in caplog.messages)
        assert said == (name == "plain"), caplog.messages
        with rasterio.open(tmp_path / f"{name}.tif") as ds:
            outs[name] = ds.dataset_mask()
            if name == "jpeg":
                assert "JPEG" in ds.tags(ns="IMAGE_STRUCTURE")["COMPRESSION"]
    assert 0 < (outs["lossless"] == 0).mean() < 0.9
    assert np.array_equal(outs["jpeg"], outs["lossless"])


def test_paletted_image_keeps_its_colour_table(rgba, tmp_path, caplog):
    """A paletted image's output was 'Palette' without any colour table (every viewer showed
    grey indices), and bilinear resampling mixed its indices silently."""
    d, _ = rgba
    with rasterio.open(d / "image.tif") as src:
        a, prof = src.read(1), src.profile
    prof.update(dtype="uint8", nodata=None)
    table = {i: (i * 30, 255 - i * 30, 7, 255) for i in range(8)}
    pal = tmp_path / "pal.tif"
    with rasterio.open(pal, "w", **prof) as dst:
        dst.write((a % 8 + 1).astype("uint8"), 1)
        dst.write_colormap(1, table)
    for r_, warn in (("near", False), ("bilinear", True)):
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="orthorect"):
            r = _ortho(d, pal, tmp_path / f"o-{r_}.tif", "-r", r_)
        assert r.exit_code == 0, r.output
        assert any("is paletted" in m for m in caplog.messages) == warn, caplog.messages
        with rasterio.open(tmp_path / f"o-{r_}.tif") as ds:
            assert ds.colorinterp[0] == ColorInterp.palette
            cm = ds.colormap(1)
            assert all(cm[i][:3] == table[i][:3] for i in table)  # (TIFF tables: no alpha)
            if r_ == "near":  # every value an index of the table (0: nodata)
                assert set(np.unique(ds.read(1))) <= set(range(9))
