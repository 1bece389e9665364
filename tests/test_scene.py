"""The ``orthorect-scene/1`` loader (``orthorect/scene/``) against ``shared/scene-model.md``.

Valid documents come from ``tests/foreign_scenes.py`` (written from the spec, independently of
the production simulator); malformed ones are small edits of those.  Every malformed input must
give exactly one :class:`~orthorect.errors.SceneError` naming the file, the key path (with the
index) and the offending value.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math

import numpy as np
import pytest
from foreign_scenes import KINDS, make_scene

from orthorect import scene as sm
from orthorect.errors import SceneError

SOURCE = "bad-scene.json"


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------


def _base(kind: str = "j2000_table", seed: int = 0) -> dict:
    return make_scene(kind, seed)


def _scene_error(fn, *args, **kwargs) -> str:
    """Call ``fn``; it must raise a SceneError (exactly that type, nothing raw) -> its message."""
    try:
        fn(*args, **kwargs)
    except Exception as exc:  # whatever escapes: it must be a SceneError
        assert type(exc) is SceneError, f"raw {type(exc).__name__} escaped: {exc}"
        msg = str(exc)
        assert msg, "empty message"
        assert "Traceback" not in msg
        assert exc.__cause__ is None
        return msg
    pytest.fail("no SceneError raised")


# from_dict renormalises the quaternions every time it loads them, which moves ~1 ulp (see
# test_quaternions_round_trip_bit_exact); everything else must survive a round trip exactly.
QUAT = "scene.attitude.quaternions"


def _assert_same(a, b, path: str = "scene", *, exact_quaternions: bool = False) -> None:
    """Field-by-field equality of two SceneModels; arrays exactly equal and float64."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), path
        for f in dataclasses.fields(a):
            if f.name == "source":
                continue
            _assert_same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}",
                         exact_quaternions=exact_quaternions)
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), path
        assert a.dtype == np.float64 and b.dtype == np.float64, path
        assert a.shape == b.shape, path
        if path == QUAT and not exact_quaternions:
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-15, err_msg=path)
        else:
            np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert a == b, path


def _strict_json(text: str):
    def reject(token):
        raise ValueError(f"non-JSON constant {token}")

    return json.loads(text, parse_constant=reject)


def _write(path, doc: dict) -> None:
    path.write_text(json.dumps(doc, indent=1), encoding="utf-8")


# ----------------------------------------------------------------------------------------------
# 1. round trip
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_round_trip_dict(kind):
    doc = _base(kind, 3)
    first = sm.from_dict(doc, source="doc.json")
    out = sm.to_dict(first)
    json.dumps(out, allow_nan=False)  # plain JSON values only
    second = sm.from_dict(out, source="doc.json")
    _assert_same(first, second)
    again = sm.to_dict(second)
    again["attitude"].pop("quaternions")
    out["attitude"].pop("quaternions")
    assert again == out
    assert first.source == second.source == "doc.json"


@pytest.mark.parametrize("kind", KINDS)
def test_round_trip_file(kind, tmp_path):
    scene = sm.from_dict(_base(kind, 4))
    path = tmp_path / "scene.json"
    sm.save(scene, path)
    assert [p.name for p in tmp_path.iterdir()] == ["scene.json"]  # no temporary file left
    doc = _strict_json(path.read_text(encoding="utf-8"))
    assert doc["format"] == "orthorect-scene/1"
    loaded = sm.load(path)
    assert loaded.source == str(path)
    _assert_same(scene, loaded)

    # overwriting an existing file works the same and also leaves nothing behind
    sm.save(loaded, path)
    assert [p.name for p in tmp_path.iterdir()] == ["scene.json"]
    _assert_same(scene, sm.load(path))


def test_round_trip_keeps_the_form_of_every_section():
    for kind in KINDS:
        doc = _base(kind, 5)
        out = sm.to_dict(sm.from_dict(doc))
        assert out.keys() == doc.keys(), kind
        assert out["look_angles"].keys() == doc["look_angles"].keys(), kind
        assert out["line_time"].keys() == doc["line_time"].keys(), kind
        assert out["earth_orientation"].keys() == doc["earth_orientation"].keys(), kind
        assert out["extra"] == doc["extra"], kind


def test_quaternions_round_trip_bit_exact():
    for kind in KINDS:
        first = sm.from_dict(_base(kind, 3))
        second = sm.from_dict(sm.to_dict(first))
        np.testing.assert_array_equal(first.attitude.quaternions, second.attitude.quaternions,
                                      err_msg=kind)


# ----------------------------------------------------------------------------------------------
# 2. "@file.npy" arrays
# ----------------------------------------------------------------------------------------------


def test_npy_references(tmp_path, monkeypatch):
    doc = _base()
    expected = sm.from_dict(doc)
    np.save(tmp_path / "quaternions.npy", np.array(doc["attitude"]["quaternions"]))
    np.save(tmp_path / "psi_x.npy", np.array(doc["look_angles"]["psi_x"]))
    ref = copy.deepcopy(doc)
    ref["attitude"]["quaternions"] = "@quaternions.npy"
    ref["look_angles"]["psi_x"] = "@psi_x.npy"
    path = tmp_path / "scene.json"
    _write(path, ref)

    # the names are relative to the scene file, not to the working directory
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    loaded = sm.load(path)
    _assert_same(expected, loaded)

    # what is saved again is plain JSON arrays
    out = tmp_path / "plain.json"
    sm.save(loaded, out)
    again = _strict_json(out.read_text(encoding="utf-8"))
    assert isinstance(again["attitude"]["quaternions"], list)
    assert isinstance(again["look_angles"]["psi_x"], list)


@pytest.mark.parametrize(
    ("section", "key"), [("attitude", "quaternions"), ("look_angles", "psi_x")]
)
def test_npy_missing(tmp_path, section, key):
    doc = _base()
    doc[section][key] = "@absent.npy"
    path = tmp_path / "scene.json"
    _write(path, doc)
    msg = _scene_error(sm.load, path)
    assert str(path) in msg
    assert f"{section}.{key}" in msg
    assert "absent.npy" in msg


def test_npy_wrong_shape(tmp_path):
    doc = _base()
    np.save(tmp_path / "q3.npy", np.array(doc["attitude"]["quaternions"])[:, :3])
    doc["attitude"]["quaternions"] = "@q3.npy"
    path = tmp_path / "scene.json"
    _write(path, doc)
    msg = _scene_error(sm.load, path)
    assert str(path) in msg and "attitude.quaternions" in msg and "(n, 4)" in msg


# ----------------------------------------------------------------------------------------------
# 3. malformed input: one SceneError naming file, key path (with index) and value
# ----------------------------------------------------------------------------------------------


def _missing_psi_y(d):
    del d["look_angles"]["psi_y"]
    return ["look_angles.psi_y", "missing"]


def _quaternion_row_of_3(d):
    row = d["attitude"]["quaternions"][2][:3]
    d["attitude"]["quaternions"][2] = row
    return ["attitude.quaternions[2]", "4 numbers", json.dumps(row[0])]


def _attitude_times_not_increasing(d):
    t = d["attitude"]["times"]
    t[5] = t[4] - 0.125
    return ["attitude.times[5]", repr(t[5]), repr(t[4]), "not increasing"]


def _ephemeris_times_equal(d):
    t = d["ephemeris"]["times"]
    t[3] = t[2]
    return ["ephemeris.times[3]", repr(t[3]), "not increasing"]


def _nan_position(d):
    d["ephemeris"]["positions"][4][1] = float("nan")
    return ["ephemeris.positions[4][1]", "NaN"]


def _inf_velocity(d):
    d["ephemeris"]["velocities"][6][2] = float("inf")
    return ["ephemeris.velocities[6][2]", "Infinity"]


def _interp_cubic(d):
    d["attitude"]["interpolation"] = "cubic"
    return ["attitude.interpolation", "'cubic'"]


def _unknown_top_key(d):
    d["colour"] = "blue"
    return ["colour", "unknown key"]


def _wrong_format(d):
    d["format"] = "orthorect-scene/2"
    return ["format", "orthorect-scene/2"]


def _lines(value, shown):
    def edit(d):
        d["image"]["lines"] = value
        return ["image.lines", f"got {shown}"]

    edit.__name__ = f"_image_lines_{shown}"
    return edit


def _psi_x_count(d):
    n = len(d["look_angles"]["psi_x"])
    d["look_angles"]["psi_x"] = d["look_angles"]["psi_x"][:-3]
    return ["look_angles.psi_x", f"{n - 3} entries", f"{n} samples"]


def _hermite_no_velocities(d):
    del d["ephemeris"]["velocities"]
    d["ephemeris"]["interpolation"] = "hermite"
    return ["ephemeris.interpolation", "hermite", "velocities"]


def _lagrange8_five_samples(d):
    e = d["ephemeris"]
    for key in ("times", "positions", "velocities"):
        e[key] = e[key][:5]
    e["interpolation"] = "lagrange8"
    return ["ephemeris.times", "5 samples", "lagrange8"]


def _attitude_lagrange_five_samples(d):
    a = d["attitude"]
    for key in ("times", "quaternions"):
        a[key] = a[key][:5]
    a["interpolation"] = "lagrange"
    return ["attitude.times", "5 samples", "lagrange8"]


def _quaternion_norm_2(d):
    q = d["attitude"]["quaternions"]
    q[7] = [2.0 * x for x in q[7]]
    return ["attitude.quaternions[7]", "norm 2", json.dumps(q[7][0])]


def _frame_eci(d):
    d["attitude"]["frame"] = "ECI"
    return ["attitude.frame", "'ECI'"]


def _ephemeris_frame_eci(d):
    d["ephemeris"]["frame"] = "ECI"
    return ["ephemeris.frame", "'ECI'"]


def _epoch_yesterday(d):
    d["epoch"] = "yesterday"
    return ["epoch", "yesterday"]


def _eop_unknown_source(d):
    d["earth_orientation"] = {"source": "bulletin-a"}
    return ["earth_orientation.source", "bulletin-a"]


def _correction_two_numbers(d):
    d["correction"] = {"psi_x": [1e-6, 2e-9], "psi_y": [0.0, 0.0, 0.0]}
    return ["correction.psi_x", "3 numbers", "got 2"]


def _psi_x_too_large(d):
    d["look_angles"]["psi_x"][3] = 2.0
    return ["look_angles.psi_x[3]", "2.0", "pi/2"]


def _unknown_attitude_key(d):
    d["attitude"]["rate_hz"] = 4
    return ["attitude.rate_hz", "unknown key"]


MALFORMED = [
    _missing_psi_y,
    _quaternion_row_of_3,
    _attitude_times_not_increasing,
    _ephemeris_times_equal,
    _nan_position,
    _inf_velocity,
    _interp_cubic,
    _unknown_top_key,
    _wrong_format,
    _lines(0, "0"),
    _lines(-5, "-5"),
    _lines(2000.5, "2000.5"),
    _lines(2000.0, "2000.0"),
    _lines("2000", '"2000"'),
    _lines(True, "true"),
    _psi_x_count,
    _hermite_no_velocities,
    _lagrange8_five_samples,
    _attitude_lagrange_five_samples,
    _quaternion_norm_2,
    _frame_eci,
    _ephemeris_frame_eci,
    _epoch_yesterday,
    _eop_unknown_source,
    _correction_two_numbers,
    _unknown_attitude_key,
    _psi_x_too_large,
]


def _ids(fn):
    return fn.__name__.lstrip("_")


@pytest.mark.parametrize("edit", MALFORMED, ids=_ids)
def test_malformed_dict(edit):
    doc = _base()
    expected = edit(doc)
    msg = _scene_error(sm.from_dict, doc, source=SOURCE)
    assert msg.startswith(f"{SOURCE}: "), msg
    assert msg.count(SOURCE) == 1, msg
    for part in expected:
        assert part in msg, f"{part!r} not in {msg!r}"


@pytest.mark.parametrize("edit", MALFORMED, ids=_ids)
def test_malformed_file(edit, tmp_path):
    doc = _base()
    expected = edit(doc)
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc), encoding="utf-8")  # NaN / Infinity as Python writes them
    msg = _scene_error(sm.load, path)
    assert msg.startswith(f"{path}: "), msg
    for part in expected:
        assert part in msg, f"{part!r} not in {msg!r}"


def test_nan_token_in_file(tmp_path):
    doc = _base()
    doc["ephemeris"]["positions"][4][1] = 1234.5
    text = json.dumps(doc, indent=1).replace("1234.5", "NaN", 1)
    assert "NaN" in text
    path = tmp_path / "nan.json"
    path.write_text(text, encoding="utf-8")
    msg = _scene_error(sm.load, path)
    assert str(path) in msg and "ephemeris.positions[4][1]" in msg and "NaN" in msg


def test_correction_with_focal_plane():
    doc = _base("focal_j2000eph", 0)
    doc["correction"] = {"psi_x": [1e-6, 0.0, 0.0], "psi_y": [0.0, 0.0, 0.0]}
    msg = _scene_error(sm.from_dict, doc, source=SOURCE)
    assert msg.startswith(f"{SOURCE}: correction: ") and "focal_plane" in msg


def test_correction_with_look_vectors():
    doc = _base("iers_lookvec", 0)
    doc["correction"] = {"psi_x": [1e-6, 0.0, 0.0], "psi_y": [0.0, 0.0, 0.0]}
    msg = _scene_error(sm.from_dict, doc, source=SOURCE)
    assert msg.startswith(f"{SOURCE}: correction: ") and "look_vectors" in msg


def test_not_json(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"format": "orthorect-scene/1",\n  "image": }\n', encoding="utf-8")
    msg = _scene_error(sm.load, path)
    assert str(path) in msg
    assert "line 2" in msg and "column 12" in msg


def test_missing_file(tmp_path):
    path = tmp_path / "nope.json"
    msg = _scene_error(sm.load, path)
    assert str(path) in msg and "cannot read" in msg


def test_directory_instead_of_file(tmp_path):
    msg = _scene_error(sm.load, tmp_path)
    assert str(tmp_path) in msg


def test_top_level_not_an_object():
    msg = _scene_error(sm.from_dict, [1, 2, 3], source=SOURCE)
    assert msg.startswith(f"{SOURCE}: ") and "object" in msg


# ----------------------------------------------------------------------------------------------
# 4. sign consistency of the quaternions
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("start", [0, 1])
def test_quaternion_signs(kind, start):
    doc = _base(kind, 7)
    reference = sm.from_dict(doc).attitude.quaternions
    flipped = copy.deepcopy(doc)
    qs = flipped["attitude"]["quaternions"]
    for i in range(start, len(qs), 2):
        qs[i] = [-x for x in qs[i]]
    q = sm.from_dict(flipped).attitude.quaternions
    sign = math.copysign(1.0, float(np.dot(q[0], reference[0])))
    np.testing.assert_array_equal(sign * q, reference)
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=0, atol=1e-15)


# ----------------------------------------------------------------------------------------------
# further inputs that still escape as raw exceptions or are mishandled (production bugs; see the
# reasons).  strict=True: when orthorect/scene/ is fixed these XPASS and the marker must go.
# ----------------------------------------------------------------------------------------------


def test_binary_file(tmp_path):
    path = tmp_path / "image.tif"
    path.write_bytes(b"II*\x00\x08\x00\x00\x00\xff\xfe\x00\x01")
    msg = _scene_error(sm.load, path)
    assert str(path) in msg


def test_huge_integer(tmp_path):
    doc = _base()
    doc["mounting"]["roll"] = 10**400
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    msg = _scene_error(sm.load, path)
    assert "mounting.roll" in msg


def test_npy_of_strings(tmp_path):
    doc = _base()
    np.save(tmp_path / "psi_x.npy", np.array(["a"] * len(doc["look_angles"]["psi_x"])))
    doc["look_angles"]["psi_x"] = "@psi_x.npy"
    path = tmp_path / "scene.json"
    _write(path, doc)
    msg = _scene_error(sm.load, path)
    assert "look_angles.psi_x" in msg and "psi_x.npy" in msg


def test_numpy_scalar_in_dict():
    doc = _base()
    doc["image"]["lines"] = np.int64(2000)
    try:
        sm.from_dict(doc, source=SOURCE)  # accepting it would be fine too
    except SceneError:
        pass


@pytest.mark.parametrize("edit", [_attitude_times_not_increasing, _psi_x_too_large], ids=_ids)
def test_values_shown_as_plain_numbers(edit):
    doc = _base()
    edit(doc)
    msg = _scene_error(sm.from_dict, doc, source=SOURCE)
    assert "np.float64" not in msg, msg


def test_epoch_impossible_date():
    doc = _base()
    doc["epoch"] = "2021-02-30T00:00:00Z"
    msg = _scene_error(sm.from_dict, doc, source=SOURCE)
    assert "epoch" in msg and "2021-02-30" in msg


def test_copy_is_deep():
    scene = sm.from_dict(_base())
    dup = scene.copy()
    dup.extra["perturbed"] = True
    assert "perturbed" not in scene.extra


def test_save_writes_strict_json_only(tmp_path):
    scene = sm.from_dict(_base())
    scene.extra = {"note": float("nan")}
    path = tmp_path / "scene.json"
    try:
        sm.save(scene, path)
    except SceneError:
        return
    _strict_json(path.read_text(encoding="utf-8"))
