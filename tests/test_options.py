"""The ortho options: each rule once (``orthorect/ortho/options.py``), and the same one-line
message for a bad value from ``ortho``, ``batch``, a manifest cell and the library."""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner

from orthorect.batch import ORTHO_DEFAULTS, ManifestError, read_manifest
from orthorect.cli import main
from orthorect.ortho.options import (
    DTYPES,
    FLOAT_MAX,
    HEIGHTS,
    INT_RANGES,
    OPTION_NAMES,
    RESAMPLING,
    OptionError,
    OrthoOptions,
    check_together,
    check_value,
    defaults_by_name,
    parse_value,
)

#: (option, value as typed, what it expects, the value as a manifest message shows it)
BAD = [
    ("res", "0", "a number > 0", "0"),
    ("res", "-2", "a number > 0", "-2"),
    ("res", "nan", "a finite number > 0", "nan"),
    ("res", "inf", "a finite number > 0", "inf"),
    ("res", "abc", "a number > 0", "'abc'"),
    ("tolerance", "0", "a number > 0", "0"),
    ("tolerance", "-1e-3", "a number > 0", "-0.001"),
    ("tile", "15", "an integer 16..4096", "15"),
    ("tile", "4097", "an integer 16..4096", "4097"),
    ("tile", "2.5", "an integer 16..4096", "'2.5'"),
    ("resampling", "sinc", "one of nearest, bilinear, bicubic, lanczos, near, cubic", "'sinc'"),
    ("mode", "fast", "one of grid, exact", "'fast'"),
    ("dem-resampling", "lanczos", "one of bilinear, bicubic", "'lanczos'"),
    ("dtype", "Complex64", "one of " + ", ".join(DTYPES), "'Complex64'"),
    ("dem-fill", "10001", "a height -1000..10000 m", "10001"),
    ("dem-fill", "nan", "a finite height -1000..10000 m", "nan"),
    ("bounds", "1 1 0 0", "W < E and S < N", "1 1 0 0"),
    ("bounds", "0 0 nan 1", "4 finite numbers W S E N", "0 0 nan 1"),
    ("bounds", "0 0 x 1", "4 numbers W S E N", "'x'"),
]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """Files that exist (the values are refused before any is read: an empty model too)."""
    d = tmp_path_factory.mktemp("opts")
    for name in ("image.tif", "model.json", "dem.tif"):
        (d / name).write_bytes(b"")
    return d


def _one_error(r) -> str:
    errors = [ln for ln in r.output.splitlines() if ln.startswith("Error: ")]
    assert r.exit_code == 2 and len(errors) == 1, r.output
    return errors[0].removeprefix("Error: ")


@pytest.mark.parametrize(("key", "text", "what", "got"), BAD,
                         ids=[f"{k}={v}" for k, v, _, _ in BAD])
def test_a_bad_value_reads_the_same_everywhere(inputs, tmp_path, key, text, what, got):
    """One message, made once: ``--KEY VALUE: expected WHAT`` from ortho, batch and the
    library; ``..., key 'KEY': expected WHAT, got VALUE`` from a manifest cell."""
    d = inputs
    line = f"--{key} {got.strip(chr(39))}: expected {what}"  # as typed: not quoted
    # the library: parsing, then the rule
    with pytest.raises(OptionError) as ei:
        check_value(key, parse_value(key, text))
    assert (str(ei.value), ei.value.detail, ei.value.key) == (
        line, f"expected {what}, got {got}", key)
    # ortho: the same line, before the (empty) model is read
    argv = ["ortho", str(d / "image.tif"), "--model", str(d / "model.json"), "--dem",
            str(d / "dem.tif"), "-o", str(tmp_path / "o.tif"), f"--{key}", *text.split()]
    assert _one_error(CliRunner().invoke(main, argv)) == line
    # a manifest cell: the same words after its row and key
    man = tmp_path / "jobs.csv"
    man.write_text(f"image,model,dem,out,{key}\n{d / 'image.tif'},{d / 'model.json'},"
                   f"{d / 'dem.tif'},a.tif,{text}\n")
    with pytest.raises(ManifestError) as ei:
        read_manifest(man, tmp_path / "out")
    assert f"jobs.csv row 1 (line 2), key '{key}': expected {what}, got {got}\n" in (
        str(ei.value) + "\n")
    # batch: the command line's value, the same line
    r = CliRunner().invoke(main, ["batch", str(d / "image.tif"), "--model-pattern",
                                  str(d / "model.json"), "--dem", str(d / "dem.tif"),
                                  "--out-dir", str(tmp_path / "b"), f"--{key}",
                                  *text.split()])
    assert _one_error(r) == line
    assert not (tmp_path / "o.tif").exists() and not (tmp_path / "b").exists()


def test_the_options_that_only_ortho_has_read_the_same(inputs, tmp_path):
    d = inputs
    base = ["ortho", str(d / "image.tif"), "--model", str(d / "model.json"), "--dem",
            str(d / "dem.tif"), "-o", str(tmp_path / "o.tif")]
    for argv, line in [
            (["--max-output-mpx", "0"], "--max-output-mpx 0: expected a number > 0"),
            (["--occlusion", "yes"], "--occlusion yes: expected one of off, mask, nodata"),
            (["--tr", "0", "0"], "--tr 0: expected a number > 0"),
            (["--te", "1", "1", "0", "0"], "--te 1 1 0 0: expected W < E and S < N"),
            (["-ot", "Byte", "--nodata", "256"], "--nodata 256: expected a value of the output "
                                                 "type uint8 (integers 0..255)"),
            (["--cog", "--tile", "100"], "--tile 100 with --cog: a COG's tiles are a "
                                         "multiple of 16 px")]:
        assert _one_error(CliRunner().invoke(main, base + argv)) == line


def test_each_rule_at_its_edges():
    ok = {"res": [1e-9, 1e6], "res-y": [1e-9, 1e6], "tolerance": [1e-6], "tile": [16, 4096],
          "max-output-mpx": [1],
          "dem-fill": [HEIGHTS[0], HEIGHTS[1], 0.0], "bounds": [(0, 0, 1e-6, 1e-6)],
          "nodata": [float("nan"), -1e300], "resampling": list(RESAMPLING), "crs": ["utm"],
          "mode": ["grid", "exact"], "occlusion": ["off", "mask", "nodata"],
          "dtype": list(DTYPES.values()), "cog": [True, False], "co": [{"A": "1"}]}
    bad = {"res": [0.0, -1e-9, math.inf, math.nan, True, "1"], "res-y": [0.0, math.inf],
           "tolerance": [0.0],
           "tile": [15, 4097, 512.0, True], "max-output-mpx": [0.0, math.inf],
           "dem-fill": [HEIGHTS[0] - 1e-9, HEIGHTS[1] + 1e-9, math.inf],
           "bounds": [(0, 0, 0, 1), (0, 1, 1, 1), (0, 0, 1), (0, 0, math.inf, 1)],
           "nodata": ["0"], "resampling": ["near", "Nearest"], "mode": ["Grid"],
           "occlusion": ["on"], "dtype": ["Byte", "complex64"], "cog": [1], "crs": [" ", 4326],
           "co": ["A=1"]}
    for key, values in ok.items():
        for v in values:
            assert check_value(key, v) is v
    for key, values in bad.items():
        for v in values:
            with pytest.raises(OptionError, match=f"^--{key} .*: expected "):
                check_value(key, v)
    assert set(ok) | set(bad) | {"device", "tap", "dst-alpha", "occlusion-mask",
                                 "dem-resampling"} == set(OPTION_NAMES)


def test_nodata_of_the_type_and_cog_tiles():
    for dtype, (lo, hi) in INT_RANGES.items():
        for v in (lo, hi, 0):
            check_together({"nodata": float(v), "dtype": dtype})
        for v in (lo - 1, hi + 1, 0.5, math.nan, math.inf):
            with pytest.raises(OptionError, match=f"^--nodata .*: expected a value of the "
                                                  f"output type {dtype} "):
                check_together({"nodata": float(v), "dtype": dtype})
    for dtype, big in FLOAT_MAX.items():
        check_together({"nodata": math.nan, "dtype": dtype})
        check_together({"nodata": -big, "dtype": dtype})
        with pytest.raises(OptionError, match=dtype):
            check_together({"nodata": math.inf, "dtype": dtype})
    with pytest.raises(OptionError, match="with --cog"):
        check_together({"nodata": 300.0, "cog": True, "tile": 100})  # dtype unknown yet
    check_together({"cog": True, "tile": 100, "co": {"BLOCKSIZE": "256"}})
    check_together({"cog": True, "tile": 96})
    check_together({"cog": True, "tile": 1000})  # 512 and over: the COG's blocks are 512
    from orthorect.ortho.writer import cog_options

    assert cog_options(OrthoOptions())["BLOCKSIZE"] == "512"  # the default tile, 1024
    assert cog_options(OrthoOptions(tile=1000))["BLOCKSIZE"] == "512"
    assert cog_options(OrthoOptions(tile=256))["BLOCKSIZE"] == "256"
    assert cog_options(OrthoOptions(creation_options={"BLOCKSIZE": "1024"}))[
        "BLOCKSIZE"] == "1024"
    with pytest.raises(OptionError, match="uint16"):
        OrthoOptions(nodata=-1.0, dtype="UInt16").validate()


def test_the_library_refuses_what_the_command_line_refuses():
    with pytest.raises(OptionError, match="^--tile 8: "):
        OrthoOptions(tile=8).validate()
    with pytest.raises(OptionError, match="^--resampling sinc: "):
        OrthoOptions(resampling="sinc").validate()
    with pytest.raises(OptionError, match="^--dtype Complex64: "):
        OrthoOptions(dtype="Complex64").validate()
    with pytest.raises(OptionError, match="^--max-output-mpx 0: "):  # 0 was the default before
        OrthoOptions.from_mapping({"max-output-mpx": 0.0})
    with pytest.raises(OptionError, match="^--tile 0: "):
        OrthoOptions.from_mapping({"tile": 0})
    o = OrthoOptions.from_mapping({"resampling": "cubic", "dtype": "Float32", "tap": False})
    assert (o.resampling, o.dtype, o.tap) == ("bicubic", "float32", False)


def test_one_list_of_methods_and_of_type_ranges():
    from orthorect.engine.resample import METHODS
    from orthorect.gcps import HEIGHT_RANGE

    assert METHODS == {m: i for i, m in enumerate(RESAMPLING)}  # the kernels' codes
    for name, (lo, hi) in INT_RANGES.items():
        assert (lo, hi) == (np.iinfo(name).min, np.iinfo(name).max)
    for name, big in FLOAT_MAX.items():
        assert big == float(np.finfo(name).max)
    assert set(INT_RANGES) | set(FLOAT_MAX) == set(DTYPES.values())
    assert HEIGHTS == HEIGHT_RANGE


def test_the_defaults_are_orthooptions():
    """The command line's defaults and the manifest's are OrthoOptions' (no literals of their
    own): every ortho option shown with a default shows OrthoOptions'."""
    from orthorect.cli.ortho import ortho

    d = defaults_by_name()
    assert d == OrthoOptions().by_name()
    params = {p.name.replace("_", "-"): p for p in ortho.params}
    shown = {k: params[k].default for k in d if k in params and not params[k].multiple
             and params[k].default is not None}
    assert shown == {k: d[k] for k in shown} and len(shown) >= 9, shown
    assert {k: ORTHO_DEFAULTS[k] for k in ORTHO_DEFAULTS if k in d} == {
        k: d[k] for k in ORTHO_DEFAULTS if k in d}
    from orthorect.cli.batch import batch

    given = [p for p in batch.params if p.name.replace("_", "-") in d and not p.multiple]
    assert len(given) >= 14 and all(p.default is None for p in given)  # each job's own
