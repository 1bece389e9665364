"""A sweep of the command line (issue 14): every sub-command with every wrong kind of argument
the suite can make -- a missing file, a folder, an empty file, a file of another format (the
image where a model is expected ...), an out-of-range number -- must exit non-zero with one
``Error: ...`` line (click's own ``Usage:``/``Try`` header lines aside), no traceback, and
leave no new file in the output folder. One small simulated scene serves the whole module;
every mistake must be found before heavy work, so the sweep takes seconds.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from orthorect.cli import main

#: a valid command line of each command (some twice: with a scene model and with an RPC):
#: ``{name}`` is a file of the scene, ``{out}`` the output folder; each case below replaces one
#: of its files or adds options
BASE = {
    "info": ["info", "{model}"],
    "locate": ["locate", "{model}", "--to", "ground", "--in", "{pts}", "--out", "{out}/g.csv",
               "--dem", "{dem}"],
    "ortho": ["ortho", "{image}", "--model", "{model}", "--dem", "{dem}", "--out",
              "{out}/o.tif", "--quiet"],
    "compare": ["compare", "{ortho}", "{reference}", "--report", "{out}/c.json"],
    "refine": ["refine", "{model}", "--gcps", "{gcps}", "--out", "{out}/r.json", "--report",
               "{out}/r-report.json", "--plot", "{out}/r.png"],
    "rpc-fit": ["rpc-fit", "{model}", "--out", "{out}/f.RPB", "--dem", "{dem}", "--report",
                "{out}/f.json"],
    "import": ["import", "{product}", "-o", "{out}/i.json"],
    "locate-rpc": ["locate", "{rpb}", "--rpc", "--to", "ground", "--in", "{pts}", "--height",
                   "100", "--out", "{out}/g.csv"],
    "ortho-rpc": ["ortho", "{image}", "--rpc", "{rpb}", "--dem", "{dem}", "--out",
                  "{out}/o.tif", "--quiet"],
    "refine-rpc": ["refine", "{rpb}", "--rpc", "--method", "shift", "--gcps", "{gcps}",
                   "--out", "{out}/r.RPB"],
    "batch": ["batch", "{manifest}", "--out-dir", "{out}/b"],
    "simulate": ["simulate", "{out}/s", "--lines", "32", "--samples", "32", "--no-render",
                 "--gcps", "8", "--control", "4"],
    "devices": ["devices"],
    "bench": ["bench", "--size", "256", "--repeat", "1", "--no-peers", "--json",
              "{out}/b.json"],
}
#: per command, the file slots and what a file of the wrong format is there
SLOTS = {
    "info": {"model": ["image", "gcps", "rpb"]},
    "locate": {"model": ["image", "gcps"], "pts": ["image", "model"], "dem": ["model", "gcps"]},
    "ortho": {"image": ["model", "gcps"], "model": ["image", "gcps"], "dem": ["model", "gcps"]},
    "compare": {"ortho": ["model", "image"], "reference": ["model", "image"]},
    "refine": {"model": ["image", "gcps"], "gcps": ["image", "model", "geojson"]},
    "rpc-fit": {"model": ["image", "gcps"], "dem": ["model", "gcps"]},
    "import": {"product": ["image", "model", "gcps"]},
    "batch": {"manifest": ["image", "model", "gcps"]},
    "locate-rpc": {"rpb": ["image", "model", "gcps"]},
    "ortho-rpc": {"rpb": ["image", "model", "gcps"]},
    "refine-rpc": {"rpb": ["image", "model"], "gcps": ["image", "geojson"]},
}
#: options added to a command (the first with the value out of range, or that does not go with
#: the rest); ``!--opt`` drops an option of the command's base, ``~word`` is one more word
#: the message may name
NUMBERS = {
    "info": [["--height", "nan"], ["--height", "1e9"]],
    "locate": [["--height", "nan", "!--dem"], ["--height", "inf", "!--dem"]],
    "locate-rpc": [["--rpc-max-iterations", "0"], ["--rpc-threshold", "-1"],
                   ["--rpc-threshold", "nan"], ["--height", "-1e5", "!--height"]],
    "ortho-rpc": [["--res", "nan"]],
    "refine-rpc": [["--method", "los-affine"]],
    "ortho": [["--res", "0"], ["--res", "-2"], ["--res", "nan"], ["--res", "inf"],
              ["--tile", "3"], ["--tolerance", "0"], ["--tolerance", "nan"],
              ["--max-output-mpx", "0"], ["--bounds", "1", "1", "0", "0"],
              ["--bounds", "nan", "0", "1", "1"], ["--crs", "EPSG:0"],
              ["--height", "nan", "!--dem"], ["--height", "1e9", "!--dem"],
              ["--nodata", "1e400"], ["--co", "NOTKEYVALUE"], ["--tr", "2", "-3"],
              ["--tr", "0", "0"], ["--te", "1", "1", "0", "0"], ["-ot", "Complex64"],
              ["-r", "mode"], ["--res", "2", "--tr", "3", "3"],
              ["--bounds", "0", "0", "1", "1", "--te", "0", "0", "1", "1"],
              ["--cog", "--tile", "100"], ["--threads", "0"],
              ["--datetime", "yesterday", "--stac", "{out}/s.json"],
              ["--datetime", "2013-08-05T10:42:19Z"],
              ["--refine-report", "{model}", "--stac", "{out}/s.json"]],
    "devices": [["--threads", "0"], ["--json", "--threads", "x"]],
    "bench": [["--size", "10"], ["--repeat", "0"], ["--jobs", "nope"],
              ["--device", "no-such-device"]],
    "refine": [["--method", "qde", "--robust"], ["--method", "shift"],
               ["--method", "los-affine", "--rpc"]],
    "rpc-fit": [["--heights", "100", "0"], ["--heights", "nan", "1"],
                ["--heights", "-1e9", "1e9"], ["--max-error", "-1"], ["--max-error", "nan"]],
    "simulate": [["--lines", "8"], ["--lines", "100000000"], ["--samples", "10000000"],
                 ["--lat", "95"], ["--lon", "400"], ["--relief", "-100"],
                 ["--gcp-image-sigma", "-1"], ["--gcp-ground-sigma", "nan"],
                 ["--control", "40"], ["--dem-cell", "0"], ["--dem-cell", "nan"],
                 ["--sensor", "spot5-hrs-fore", "--zy3-aux", "{out}/aux"]],
    "batch": [["--res", "0"], ["--res", "nan"], ["--tile", "3"], ["--workers", "0"],
              ["--chunk-mpx", "0"], ["--split-mpx", "-1"], ["--tolerance", "-1"],
              ["--tolerance", "nan"], ["--workers", "2", "--scheduler", "tcp://x:1"]],
    "import": [["--format", "bogus"], ["--format", "pleiades", "~{product}"],
               ["--format", "spot5-geom", "~{product}"]],
    "compare": [],
}
BAD_FILES = ("missing", "folder", "empty")


@pytest.fixture(scope="module")
def files(tmp_path_factory, simulated) -> dict[str, Path]:
    """The scene's files (``model``, ``image``, ``dem``, ``gcps``, ``pts``, ``rpb``, a ZY-3
    ``product`` folder, a ``manifest``, an ``ortho`` and its ``reference``) and the bad ones."""
    from orthorect.model.sensor import SensorModel
    from orthorect.rpc.fit import fit_rpc
    from orthorect.rpc.write import write_rpb
    from orthorect.scene import load
    from orthorect.simulate.zy3_aux import write_zy3_aux

    root = tmp_path_factory.mktemp("sweep")
    sim = simulated("zy3-nadir", 0, lines=64, samples=48, render=False, n_gcps=12,
                    n_control=6)
    write_zy3_aux(load(sim / "truth.json"), root / "zy3")
    rpc, _ = fit_rpc(SensorModel(load(sim / "truth.json")), -100.0, 3000.0, n_xy=7)
    write_rpb(rpc, root / "sim.RPB")
    (root / "pts.csv").write_text("line,sample,height\n10,10,100\n20,30,200\n")
    (root / "jobs.csv").write_text(f"image,model,dem,out\n{sim / 'image.tif'},"
                                   f"{sim / 'truth.json'},{sim / 'dem.tif'},o.tif\n")
    (root / "gcps.geojson").write_text('{"type": "FeatureCollection", "features": []}\n')
    (root / "a_folder").mkdir()
    (root / "empty.json").write_bytes(b"")
    out = root / "out"
    out.mkdir()
    return {"model": sim / "truth.json", "image": sim / "image.tif", "dem": sim / "dem.tif",
            "gcps": sim / "gcps.csv", "pts": root / "pts.csv", "rpb": root / "sim.RPB",
            "product": root / "zy3", "manifest": root / "jobs.csv",
            "ortho": sim / "dem.tif", "reference": sim / "dem.tif",
            "geojson": root / "gcps.geojson", "missing": root / "absent.json",
            "folder": root / "a_folder", "empty": root / "empty.json", "out": out}


def _cases() -> list[tuple[str, str, str, str]]:
    """``(id, command, slot or "", bad kind or the option's index)``."""
    out = []
    for cmd, slots in SLOTS.items():
        for slot, wrong in slots.items():
            out += [(f"{cmd}-{slot}-{k}", cmd, slot, k) for k in BAD_FILES + tuple(wrong)]
    for cmd, opts in NUMBERS.items():
        out += [(f"{cmd}-{' '.join(o[:2])}", cmd, "", str(i)) for i, o in enumerate(opts)]
    return [pytest.param(*c, id=c[0], marks=pytest.mark.xfail(strict=True, reason=LEAD[c[0]]))
            if c[0] in LEAD else pytest.param(*c, id=c[0]) for c in out]


#: cases whose fix belongs in a module of the lead's (cli/ortho.py): reported to the lead
LEAD: dict[str, str] = {}  # cases known to fail, with the reason (none left)


CASES = _cases()


def _argv(files: dict[str, Path], cmd: str, slot: str, kind: str, out: Path
          ) -> tuple[list[str], list[str]]:
    """The command line of a case (outputs in ``out``) and the words of which its message
    must name one."""
    base = list(BASE[cmd])
    names = {k: str(v) for k, v in files.items()} | {"out": str(out)}
    if slot:
        bad = files[kind]
        base = [str(bad) if a == f"{{{slot}}}" else a for a in base]
        words = [bad.name, str(bad)]
        extra: list[str] = []
    elif kind:
        opt = list(NUMBERS[cmd][int(kind)])
        for o in opt:
            if o.startswith("!"):
                i = base.index(o[1:])
                del base[i:i + 2]
        extra = [o for o in opt if not o.startswith(("!", "~"))]
        words = [o for o in extra if o.startswith("--")] + [extra[1]] + [
            o[1:].format(**names) for o in opt if o.startswith("~")]
    else:
        extra, words = [], []
    argv = [a.format(**names) for a in base + extra]
    return argv, words + [w.lower() for w in words]


def _tree(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in folder.rglob("*")}


@pytest.mark.parametrize(("case", "cmd", "slot", "kind"), CASES)
def test_a_mistake_is_one_line_and_costs_no_file(files, case, cmd, slot, kind):
    out = files["out"] / case.replace(" ", "_")
    out.mkdir()
    argv, words = _argv(files, cmd, slot, kind, out)
    before = _tree(out)
    t0 = time.perf_counter()
    res = CliRunner().invoke(main, argv)
    took = time.perf_counter() - t0
    text = res.output
    assert res.exit_code not in (0, None), f"{case}: accepted: {argv}\n{text}"
    assert res.exception is None or isinstance(res.exception, SystemExit), (
        f"{case}: {type(res.exception).__name__}: {res.exception}\n{text}")
    assert "Traceback" not in text, text
    lines = [ln for ln in text.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("Error: ")]
    others = [ln for ln in lines if not ln.startswith(("Error: ", "Usage: ", "Try '"))]
    assert len(errors) == 1 and not others, f"{case}: not one error line:\n{text}"
    if words:
        assert any(w in errors[0] or w in errors[0].lower() for w in words), (
            f"{case}: the message names none of {words}: {errors[0]}")
    assert _tree(out) == before, f"{case}: left files behind: {argv}"
    assert took < 20, f"{case}: {took:.1f} s before the mistake was found"


def test_every_command_is_swept():
    from orthorect.cli import main as group

    assert {argv[0] for argv in BASE.values()} == set(group.commands)
    kinds = {c.values[3] for c in CASES}
    assert set(BAD_FILES) <= kinds and {"image", "model", "gcps"} <= kinds
    assert all(NUMBERS[c] or c == "compare" for c in BASE)


def test_the_base_command_lines_are_valid(files, tmp_path):
    """The cheap ones run as they are (so that each case's mistake is the only one)."""
    for cmd in ("info", "locate", "import", "locate-rpc", "refine-rpc"):
        (tmp_path / cmd).mkdir()
        argv, _ = _argv(files, cmd, "", "", tmp_path / cmd)
        res = CliRunner().invoke(main, argv)
        assert res.exit_code == 0, res.output


def test_the_command_line_limits_are_the_library_s():
    from orthorect.cli import options
    from orthorect.gcps import HEIGHT_RANGE
    from orthorect.scene import limits

    assert options.HEIGHTS == HEIGHT_RANGE
    assert (options.MAX_LINES, options.MAX_SAMPLES) == (limits.MAX_LINES, limits.MAX_SAMPLES)
