"""The command line: simulate, info, locate (CSV in/out, pass-through, empty values, errors)."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import oracle
from click.testing import CliRunner
from conftest import data_required, shared_data
from foreign_scenes import make_scene

from orthorect.cli import main


def _run(*args, input=None):
    res = CliRunner().invoke(main, [str(a) for a in args], input=input, catch_exceptions=False)
    return res


def _read(text):
    return list(csv.DictReader(io.StringIO(text)))


def test_simulate_and_info(tmp_path):
    out = tmp_path / "sim"
    res = _run("simulate", out, "--sensor", "zy3-aft", "--seed", "2", "--lines", 40,
               "--samples", 32)
    assert res.exit_code == 0, res.output
    for name in ("scene.json", "truth.json", "dem.tif", "texture.tif", "image.tif", "gcps.csv"):
        assert (out / name).exists()
    res = _run("info", out / "truth.json")
    assert res.exit_code == 0
    assert "40 lines x 32 samples" in res.output and "GSD" in res.output
    res = _run("info", out / "truth.json", "--json")
    d = json.loads(res.output)
    assert 20 < d["off_nadir_deg"] < 24 and set(d["footprint"]) >= {"centre"}


def test_locate_ground_and_back_with_passthrough(tmp_path):
    doc = make_scene("j2000_table", 4)
    model = tmp_path / "scene.json"
    model.write_text(json.dumps(doc))
    pts = tmp_path / "pts.csv"
    pts.write_text("name,line,sample,height\nA,10.25,20.5,-100\nB,1500,900.75,3000\n"
                   "C,-40,5,0\nD,5,1e6,0\n")
    out = tmp_path / "ground.csv"
    res = _run("locate", model, "--to", "ground", "--in", pts, "--out", out)
    assert res.exit_code == 0
    assert "2 of 4 points outside" in res.output  # stderr is mixed into output by CliRunner
    rows = _read(out.read_text())
    assert [r["name"] for r in rows] == ["A", "B", "C", "D"]
    assert rows[2]["lon"] == "" and rows[3]["lat"] == ""
    for r in rows[:2]:
        o = oracle.ground_from_image(doc, float(r["line"]), float(r["sample"]),
                                     float(r["height"]))
        q = oracle.ecef_from_geodetic(*o)
        g = oracle.ecef_from_geodetic(float(r["lon"]), float(r["lat"]), float(r["height"]))
        assert np.linalg.norm(q - g) < 1e-3  # 1 mm, through the CSV text
    back = tmp_path / "back.csv"
    ground_only = tmp_path / "g2.csv"
    ground_only.write_text("name,lon,lat,height\n" + "".join(
        f"{r['name']},{r['lon']},{r['lat']},{r['height']}\n" for r in rows[:2]))
    res = _run("locate", model, "--to", "image", "--in", ground_only, "--out", back)
    assert res.exit_code == 0, res.output
    b = _read(back.read_text())
    for r, rb in zip(rows[:2], b, strict=True):
        assert abs(float(rb["line"]) - float(r["line"])) < 1e-3
        assert abs(float(rb["sample"]) - float(r["sample"])) < 1e-3


def test_locate_height_option_and_stdin(tmp_path):
    model = tmp_path / "scene.json"
    model.write_text(json.dumps(make_scene("itrf_table", 1)))
    res = _run("locate", model, "--to", "ground", "--in", "-", "--height", 250,
               input="line,sample\n100,100\n")
    rows = _read(res.output)
    assert float(rows[0]["height"]) == 250.0 and rows[0]["lon"] != ""


def test_locate_with_dem(tmp_path, simulated):
    out = simulated("zy3-nadir", seed=9, lines=48, samples=40)
    res = _run("locate", out / "truth.json", "--to", "ground", "--corners", "--dem",
               out / "dem.tif")
    rows = _read(res.output)
    assert len(rows) == 5 and all(r["height"] != "" for r in rows)


def test_bad_scene_is_one_line_error(tmp_path):
    doc = make_scene("itrf_table", 1)
    del doc["look_angles"]["psi_y"]
    model = tmp_path / "bad.json"
    model.write_text(json.dumps(doc))
    res = CliRunner().invoke(main, ["info", str(model)])
    assert res.exit_code == 1
    assert "bad.json: look_angles.psi_y: missing" in res.output
    assert "Traceback" not in res.output


def test_missing_column_is_clear(tmp_path):
    model = tmp_path / "scene.json"
    model.write_text(json.dumps(make_scene("itrf_table", 1)))
    res = CliRunner().invoke(main, ["locate", str(model), "--to", "image", "--in", "-"],
                             input="lon,lat\n1,2\n")
    assert res.exit_code == 1 and "no column 'height'" in res.output


def test_ortho_and_compare_commands(tmp_path, simulated):
    out = simulated("zy3-nadir", seed=9, lines=48, samples=40)
    o = tmp_path / "o.tif"
    rep = tmp_path / "rep.json"
    res = _run("ortho", out / "image.tif", "--model", out / "truth.json", "--dem",
               out / "dem.tif", "--out", o, "--resampling", "bicubic", "--co", "COMPRESS=LZW",
               "--report", rep)
    assert res.exit_code == 0, res.output
    assert "grid error max" in res.output
    r = json.loads(rep.read_text())
    assert r["resampling"] == "bicubic" and r["grid_error_max_px"] <= 0.01
    res = _run("compare", o, out / "texture.tif")
    assert res.exit_code == 0 and "shift" in res.output and "PSNR" in res.output
    cog = tmp_path / "c.tif"
    res = _run("ortho", out / "image.tif", "--model", out / "truth.json", "--dem",
               out / "dem.tif", "--out", cog, "--cog", "--quiet", "--mode", "exact")
    assert res.exit_code == 0 and res.output == ""
    import rasterio

    with rasterio.open(cog) as ds:
        assert ds.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG"


def test_ortho_bad_co_is_a_usage_error(tmp_path, simulated):
    out = simulated("zy3-nadir", seed=9, lines=48, samples=40)
    res = CliRunner().invoke(main, ["ortho", str(out / "image.tif"), "--model",
                                    str(out / "truth.json"), "--dem", str(out / "dem.tif"),
                                    "--out", str(tmp_path / "o.tif"), "--co", "COMPRESS"])
    assert res.exit_code == 2 and "KEY=VALUE" in res.output


PHR = "pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML"


@data_required("zy3", PHR, "spot5/spot5-1.geom", "dem/egm96_15.gtx")
def test_import_detects_each_product(tmp_path):
    d = shared_data()
    for path, kind in ((d / "zy3", "zy3"),
                       (d / "pleiades" / "PHRDIMAP_P1BP--2018122638935449CP.XML", "pleiades"),
                       (d / "spot5" / "spot5-1.geom", "spot5-geom")):
        res = _run("import", path, "-o", tmp_path / f"{kind}.json")
        assert res.exit_code == 0 and res.stdout.startswith(kind), res.output
    res = CliRunner().invoke(main, ["import", str(d / "dem" / "egm96_15.gtx"), "-o",
                                    str(tmp_path / "x.json")])
    assert res.exit_code == 2 and "unrecognised product" in res.output


@data_required(PHR, "dem/egm96_15.gtx")
def test_locate_with_orthometric_heights(tmp_path):
    """--geoid: heights in and out are orthometric, h = H + N(lon, lat), N bilinear."""
    from orthorect.dem import Grid

    d = shared_data()
    model = tmp_path / "phr.json"
    _run("import", d / "pleiades" / "PHRDIMAP_P1BP--2018122638935449CP.XML", "-o", model)
    gtx = d / "dem" / "egm96_15.gtx"
    res = _run("locate", model, "--to", "ground", "--in", "-", "--geoid", gtx,
               input="line,sample,height\n1000.5,2000.25,150\n30000,35000,800\n")
    rows = _read(res.output)
    g = Grid.open(gtx)
    for r, h_in in zip(rows, (150.0, 800.0), strict=True):
        assert float(r["height"]) == h_in  # reported orthometric, as given
        lon, lat = float(r["lon"]), float(r["lat"])
        n = float(g.sample(np.array([lon]), np.array([lat]))[0])
        # the same point located at the ellipsoidal height H + N without --geoid
        res2 = _run("locate", model, "--to", "ground", "--in", "-", "--height", h_in + n,
                    input=f"line,sample\n{r['line']},{r['sample']}\n")
        r2 = _read(res2.output)[0]
        assert abs(float(r2["lon"]) - lon) < 1e-9 and abs(float(r2["lat"]) - lat) < 1e-9
    back = _run("locate", model, "--to", "image", "--in", "-", "--geoid", gtx,
                input="lon,lat,height\n" + "".join(f"{r['lon']},{r['lat']},{r['height']}\n"
                                                   for r in rows))
    b = _read(back.output)
    assert abs(float(b[0]["line"]) - 1000.5) < 1e-4 and abs(float(b[1]["sample"]) - 35000) < 1e-4


@data_required("dem/egm96_15.gtx")
def test_geoid_heights_match_shareloc_reference():
    """EGM96 heights from ``egm96_15.gtx``, bilinear, against shareloc's test values (its
    ``test_geoid``; ``../shared/data/README.md``): to 1e-6 m (measured <= 1e-7 m), at the
    equator, at Ventoux and at a western longitude."""
    from orthorect.dem import Grid

    g = Grid.open(shared_data() / "dem" / "egm96_15.gtx")
    ref = [((0.1, 0.0), 17.12881622), ((5.19368066, 44.20749145), 50.8618354),
           ((-119.0, -9.0), -12.516327)]
    for (lon, lat), n in ref:
        got = float(g.sample(np.array([lon]), np.array([lat]))[0])
        assert abs(got - n) < 1e-6, (lon, lat, got, n)
