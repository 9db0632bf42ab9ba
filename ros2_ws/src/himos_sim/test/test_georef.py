"""The earth -> map transform (REP-105: earth is ECEF) of a map's earth block, checked against a hand
computation and against pyproj's own projection of map points."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pyproj", reason="pyproj is not installed (run `make setup`)")

from himos_sim.world.georef import GeorefError, earth_transform, projected_crs, quaternion_of, utm_epsg  # noqa: E402

A = 6378137.0  # WGS 84 semi-major axis [m]


def test_on_the_equator_at_a_central_meridian_by_hand():
    # UTM zone 31N (central meridian 3 deg E): easting 500000, northing 0 is lat 0, lon 3 deg; there
    # the grid is true east / north (no convergence), so the map axes in ECEF are east, north, up
    tf = earth_transform(32631, 500000.0, 0.0)
    lo = math.radians(3.0)
    assert np.allclose(tf.translation, [A * math.cos(lo), A * math.sin(lo), 0.0], atol=1e-6)
    assert np.allclose(tf.rotation[:, 0], [-math.sin(lo), math.cos(lo), 0.0], atol=1e-9)
    assert np.allclose(tf.rotation[:, 1], [0.0, 0.0, 1.0], atol=1e-9)
    assert np.allclose(tf.rotation[:, 2], [math.cos(lo), math.sin(lo), 0.0], atol=1e-9)
    assert abs(tf.convergence_deg) < 1e-6 and abs(tf.lat) < 1e-9 and abs(tf.lon - 3.0) < 1e-9


@pytest.mark.parametrize("epsg, easting, northing", [(32755, 334000.0, 8376000.0), (32631, 700000.0, 5500000.0),
                                                     (25832, 400000.0, 6000000.0)])
def test_map_points_land_where_the_projection_puts_them(epsg, easting, northing):
    from pyproj import Transformer

    tf = earth_transform(epsg, easting, northing)
    r = tf.rotation
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(r), 1.0)
    q = np.array(tf.quaternion)
    assert np.isclose(np.linalg.norm(q), 1.0)
    back = Transformer.from_crs("EPSG:4978", f"EPSG:{epsg}", always_xy=True)
    for x, y in [(50.0, 0.0), (0.0, 50.0), (37.0, -12.0), (-200.0, 150.0)]:
        e, n, h = back.transform(*tf.to_ecef(x, y))
        d = math.hypot(x, y)
        # UTM's scale factor (0.9996-1.001) and the ellipsoid's curvature d^2 / 2R (module docstring)
        assert math.hypot(e - (easting + x), n - (northing + y)) <= 1e-3 * d + 1e-6
        assert abs(h) <= d * d / (2 * 6.3e6) + 1e-6
    # the convergence away from the central meridian (147 E; the site is 1.55 deg west of it, 14.7 S):
    # gamma ~ (lon - lon0) sin(lat), here ~ +0.39 deg: grid north lies east of true north
    if epsg == 32755:
        assert abs(tf.convergence_deg - (tf.lon - 147.0) * math.sin(math.radians(tf.lat))) < 0.01


def test_quaternion_of_rotations():
    for axis, angle in [((0, 0, 1), 0.3), ((1, 0, 0), 2.9), ((0, 1, 0), -3.1), ((1, 1, 1), 3.14159)]:
        u = np.array(axis, float) / np.linalg.norm(axis)
        k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        r = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
        q = quaternion_of(r)
        want = np.r_[u * math.sin(angle / 2), math.cos(angle / 2)]
        assert np.allclose(q, want, atol=1e-12) or np.allclose(q, -want, atol=1e-12)


def test_crs_checks_and_utm_zones():
    with pytest.raises(GeorefError, match="not a projected CRS"):
        projected_crs(4326)
    with pytest.raises(GeorefError, match="not metres"):
        projected_crs(2263)            # NAD83 / New York Long Island (US survey feet)
    with pytest.raises(GeorefError, match="not a known CRS"):
        projected_crs(999999)
    assert utm_epsg(145.45, -14.67) == 32755 and utm_epsg(3.0, 45.0) == 32631 and utm_epsg(-179.9, 1.0) == 32601
    assert utm_epsg(179.99, -1.0) == 32760
    with pytest.raises(GeorefError):
        utm_epsg(0.0, 85.0)
