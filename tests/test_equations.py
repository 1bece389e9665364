"""Each equation of seed 000 (and seed 001 eq. 2) on numbers checked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orthorect.earth import WGS84_A, WGS84_B
from orthorect.model import interp
from orthorect.model.locate import ellipsoid_scale, ray_at_height
from orthorect.model.los import (
    camera_vector,
    corrected_angles,
    focal_plane_vector,
    line_time,
    look_angles,
    matrix_quaternion,
    mounting_matrix,
    quaternion_matrix,
    table_vector,
    time_line,
)
from orthorect.scene import Correction, Interpolation, LineTime, LookAngles, Mounting


def test_eq1_line_time():
    lt = LineTime(reference_line=100.0, reference_time=45.0, line_period=0.0003125)
    # t = t0 + dt (l - l0): line 1100 is 1000 periods = 0.3125 s after line 100
    assert line_time(lt, 1100.0) == pytest.approx(45.3125, abs=1e-12)
    assert line_time(lt, 100.0) == 45.0
    assert time_line(lt, 45.3125) == pytest.approx(1100.0, abs=1e-9)


def test_line_time_table_piecewise_linear():
    lt = LineTime(lines=np.array([0.0, 10.0, 20.0]), times=np.array([1.0, 2.0, 4.0]))
    assert line_time(lt, 5.0) == pytest.approx(1.5)
    assert line_time(lt, 15.0) == pytest.approx(3.0)
    assert line_time(lt, 25.0) == pytest.approx(5.0)  # end segment extended
    assert time_line(lt, 3.0) == pytest.approx(15.0)


def test_eq2_3_camera_vector():
    # psi = 0: straight down the camera -z axis
    np.testing.assert_allclose(camera_vector(np.array(0.0), np.array(0.0)), [0, 0, -1])
    # psi_y = 45 deg: (-tan psi_y, 0, -1)/sqrt(2)
    u = camera_vector(np.array(0.0), np.array(math.pi / 4))
    np.testing.assert_allclose(u, [-1 / math.sqrt(2), 0, -1 / math.sqrt(2)], atol=1e-15)
    # psi_x = 30 deg: (0, tan 30, -1) / sqrt(1 + 1/3)
    u = camera_vector(np.array(math.radians(30)), np.array(0.0))
    np.testing.assert_allclose(u, [0, 0.5, -math.sqrt(3) / 2], atol=1e-15)


def test_look_angle_forms():
    la = LookAngles("table", psi_x=np.array([0.0, 0.1, 0.3]), psi_y=np.array([1.0, 2.0, 4.0]))
    px, py = look_angles(la, np.array([0.5, 1.5, 2.5, -1.0]))
    np.testing.assert_allclose(px, [0.05, 0.2, 0.4, -0.1])
    np.testing.assert_allclose(py, [1.5, 3.0, 5.0, 0.0])
    poly = LookAngles("polynomial", coeffs_x=np.array([0.1, 0.2]),
                      coeffs_y=np.array([0.0, 0.0, 0.5]), center=100.0, scale=50.0)
    px, py = look_angles(poly, np.array([150.0]))  # x = 1
    assert px[0] == pytest.approx(0.3) and py[0] == pytest.approx(0.5)
    fp = LookAngles("focal_plane", focal_length=0.58, pixel_size=6.5e-6, center_sample=5999.5)
    u = focal_plane_vector(fp, np.array(5999.5 + 1000))
    x = 1000 * 6.5e-6
    np.testing.assert_allclose(u, np.array([x, 0, -0.58]) / math.hypot(x, 0.58), atol=1e-15)
    lv = LookAngles("look_vectors", vectors=np.array([[0.0, 0, -2], [2.0, 0, -2]]))
    u = table_vector(lv, np.array(0.5))  # (1, 0, -2) normalised
    np.testing.assert_allclose(u, np.array([1, 0, -2]) / math.sqrt(5), atol=1e-15)


def test_eq14_linear_correction():
    corr = Correction(psi_x=np.array([1e-5, 2e-9, 3e-9]), psi_y=np.array([-1e-5, 0.0, 1e-9]))
    px, py = corrected_angles(np.array(0.1), np.array(0.2), corr, np.array(1000.0),
                              np.array(2000.0))
    assert px == pytest.approx(0.1 + 1e-5 + 2e-6 + 6e-6, abs=1e-15)
    assert py == pytest.approx(0.2 - 1e-5 + 2e-6, abs=1e-15)


def test_eq4_mounting_signs():
    # roll 90 deg about X: Rx maps y -> z (second column of Rx is (0, cos r, sin r))
    r = mounting_matrix(Mounting(roll=math.pi / 2))
    np.testing.assert_allclose(r @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    # pitch 90 deg: eq. 4's Ry = [[c,0,-s],[0,1,0],[s,0,c]] maps x -> (c, 0, s) = z
    r = mounting_matrix(Mounting(pitch=math.pi / 2))
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 0, 1], atol=1e-15)
    # yaw 90 deg: Rz maps x -> y
    r = mounting_matrix(Mounting(yaw=math.pi / 2))
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # order Rx Ry Rz: yaw applied first
    r = mounting_matrix(Mounting(roll=math.pi / 2, yaw=math.pi / 2))
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 0, 1], atol=1e-15)


def test_seed001_eq2_quaternion_matrix():
    c = math.cos(math.pi / 4)
    # 90 deg about z, scalar first: x -> y
    r = quaternion_matrix(np.array([c, 0, 0, c]))
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # 180 deg about x: y -> -y, z -> -z
    r = quaternion_matrix(np.array([0.0, 1, 0, 0]))
    np.testing.assert_allclose(r, np.diag([1, -1, -1]), atol=1e-15)
    rng = np.random.default_rng(3)
    q = rng.normal(size=(100, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.sign(q[:, :1])
    np.testing.assert_allclose(matrix_quaternion(quaternion_matrix(q)), q, atol=1e-14)


def test_lagrange_window_and_exactness():
    t = np.arange(12.0)
    y = (0.5 * t**3 - 2 * t**2 + t - 4)[:, None]
    # N = 4 is exact for cubics anywhere, including the ends
    q = np.array([0.3, 5.7, 10.9])
    np.testing.assert_allclose(interp.lagrange(t, y, q, 4)[:, 0],
                               0.5 * q**3 - 2 * q**2 + q - 4, rtol=1e-13)
    # the window: k = 5 for t = 5.5, N = 4 -> start = clamp(5 - 2 + 1) = 4, samples 4..7.
    # Put a spike at sample 3 and 8: outside the window, so it must not be seen.
    z = np.zeros((12, 1))
    z[3] = z[8] = 1.0
    assert interp.lagrange(t, z, np.array([5.5]), 4)[0, 0] == 0.0
    z[4] = 1.0  # inside: the cubic through (4,1),(5,0),(6,0),(7,0) at 5.5 is -0.0625
    assert interp.lagrange(t, z, np.array([5.5]), 4)[0, 0] == pytest.approx(-0.0625)


def test_hermite_and_linear():
    t = np.array([0.0, 2.0])
    p = np.array([[1.0, 0, 0], [9.0, 0, 0]])  # x = t^3 + 1
    v = np.array([[0.0, 0, 0], [12.0, 0, 0]])
    assert interp.hermite(t, p, v, np.array([1.0]))[0, 0] == pytest.approx(2.0)
    assert interp.linear(t, p, np.array([0.5]))[0, 0] == pytest.approx(3.0)


def test_slerp_halfway():
    z90 = np.array([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
    q = interp.slerp(np.array([0.0, 1.0]), np.array([[1.0, 0, 0, 0], z90]), np.array([0.5]))
    np.testing.assert_allclose(q[0], [math.cos(math.pi / 8), 0, 0, math.sin(math.pi / 8)])
    # linear + normalise differs from slerp off the middle: at f = 0.25 the angle is not 22.5
    ql = interp.interpolate_quaternions(np.array([0.0, 1.0]), np.array([[1.0, 0, 0, 0], z90]),
                                        Interpolation("linear"), np.array([0.25]))
    qs = interp.slerp(np.array([0.0, 1.0]), np.array([[1.0, 0, 0, 0], z90]), np.array([0.25]))
    assert 2 * math.degrees(math.atan2(qs[0, 3], qs[0, 0])) == pytest.approx(22.5)
    assert abs(2 * math.degrees(math.atan2(ql[0, 3], ql[0, 0])) - 22.5) > 0.1


def test_out_of_range_is_an_error():
    from orthorect.errors import OutOfRangeError

    t = np.arange(10.0)
    with pytest.raises(OutOfRangeError, match=r"outside the ephemeris samples \[0.000000, 9"):
        interp.interpolate_positions(t, np.zeros((10, 3)), None, Interpolation("lagrange", 8),
                                     np.array([9.5]))


def test_eq11_and_exact_height():
    # a ray straight down onto the equator at lon 0: lands at (a + h, 0, 0)
    s = np.array([[WGS84_A + 500e3, 0.0, 0.0]])
    v = np.array([[-1.0, 0.0, 0.0]])
    assert ellipsoid_scale(s, v, np.array([0.0]))[0] == pytest.approx(500e3)
    assert ellipsoid_scale(s, v, np.array([1000.0]))[0] == pytest.approx(499e3)
    # down onto the pole: (0, 0, b + h)
    s = np.array([[0.0, 0.0, WGS84_B + 600e3]])
    v = np.array([[0.0, 0.0, -1.0]])
    p, _ = ray_at_height(s, v, np.array([250.0]))
    assert p[0, 2] == pytest.approx(WGS84_B + 250.0, abs=1e-6)
    # an oblique ray at 45 deg latitude: eq. 11 alone is off by metres, the refined point is
    # at the height to 0.1 mm (checked with pyproj, not with the code under test)
    import pyproj

    to_geo = pyproj.Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)
    to_xyz = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    g = np.array(to_xyz.transform(10.0, 45.0, 0.0))
    s = g + np.array([3e5, -2e5, 4e5])
    v = (g - s) / np.linalg.norm(g - s)
    first_guess = []
    for h in (-100.0, 0.0, 1500.0, 3000.0):
        m0 = ellipsoid_scale(s[None], v[None], np.array([h]))[0]
        h0 = to_geo.transform(*(s + m0 * v))[2]
        p, _ = ray_at_height(s[None], v[None], np.array([h]))
        h1 = to_geo.transform(*p[0])[2]
        assert abs(h1 - h) < 1e-4
        first_guess.append(abs(h0 - h))
    assert max(first_guess) > 1e-3  # the first guess alone is not good enough at 3000 m
