"""Georeference of a map frame: the ``earth -> map`` transform (REP-105) and UTM zones.

A map file's optional ``earth`` block (:class:`himos_core.world.map_io.EarthAnchor`) gives the
projected CRS (an EPSG code, metres) and the easting / northing of the map frame's origin; the map's
x axis runs along the CRS's easting axis, y along its northing axis, z up.

REP-105 puts ``earth`` above ``map`` and defines it as ECEF.  So :func:`earth_transform` returns the
rigid transform from ECEF (WGS 84, EPSG:4978) to the map frame: its translation is the map origin in
ECEF (on the ellipsoid, height 0: the simulation is planar), its rotation has the columns

* x = the direction of grid east at the origin, in the tangent plane of the ellipsoid,
* z = the ellipsoid normal (geodetic up),
* y = z x x, which is grid north, because UTM (like every conformal projection) keeps grid east
  and grid north perpendicular; grid north differs from true north by the meridian convergence.

A projection is not rigid: UTM scales distances by 0.9996-1.001, so a map point d metres from the
origin lands up to 0.1 % of d (5 cm at 50 m) away from where the CRS puts it; the ellipsoid's
curvature adds d^2 / 2R (0.2 mm at 50 m).  The tests check both bounds with pyproj.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["GeorefError", "EarthTransform", "projected_crs", "earth_transform", "utm_epsg", "quaternion_of"]

WGS84_ECEF = "EPSG:4978"


class GeorefError(ValueError):
    """A CRS cannot anchor a map frame (one line)."""


@dataclass(frozen=True)
class EarthTransform:
    """The map frame in ECEF: ``translation`` [m] and ``rotation`` (3 x 3, columns = map axes),
    ``quaternion`` (x, y, z, w) of that rotation; ``lon``, ``lat`` [deg] of the origin and the
    ``convergence_deg`` (angle from true north to grid north, positive east)."""

    translation: tuple[float, float, float]
    rotation: np.ndarray
    quaternion: tuple[float, float, float, float]
    lon: float
    lat: float
    convergence_deg: float

    def to_ecef(self, x, y, z=0.0) -> np.ndarray:
        """ECEF coordinates [m] of map-frame points (x, y, z) (arrays broadcast)."""
        p = np.stack(np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(z, float)), axis=-1)
        return p @ self.rotation.T + np.asarray(self.translation)


def projected_crs(epsg: int):
    """``pyproj.CRS`` of ``EPSG:epsg`` if it is a projected CRS with metre axes, east then north;
    :class:`GeorefError` otherwise (the map's x, y are metres along easting and northing)."""
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        crs = CRS.from_epsg(int(epsg))
    except CRSError:
        raise GeorefError(f"EPSG:{epsg} is not a known CRS") from None
    if not crs.is_projected:
        raise GeorefError(f"EPSG:{epsg} ({crs.name}) is not a projected CRS; the map frame needs metres")
    axes = crs.axis_info[:2]
    if any(a.unit_name not in ("metre", "meter") for a in axes):
        raise GeorefError(f"EPSG:{epsg} ({crs.name}) has axes in {axes[0].unit_name}, not metres")
    if [a.direction.lower() for a in axes] != ["east", "north"]:
        # e.g. a CRS with northing first: the map's x must be the easting, so say so rather than swap silently
        dirs = ", ".join(a.direction for a in axes)
        raise GeorefError(f"EPSG:{epsg} ({crs.name}) has axes ({dirs}), not (east, north)")
    return crs


def quaternion_of(r: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w), w >= 0, of the rotation matrix ``r`` (Shepperd's method: divide by the largest term)."""
    r = np.asarray(r, dtype=float)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
    elif r[0, 0] >= r[1, 1] and r[0, 0] >= r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = (0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
    elif r[1, 1] >= r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s)
    n = math.sqrt(sum(c * c for c in q))
    if q[3] < 0:            # q and -q are the same rotation; w >= 0 by convention
        n = -n
    return tuple(float(c / n) for c in q)  # type: ignore[return-value]


def earth_transform(epsg: int, easting: float, northing: float) -> EarthTransform:
    """The ``earth -> map`` transform of a map whose origin is (easting, northing) in ``EPSG:epsg``
    (module docstring).  :class:`GeorefError` for a CRS that is not projected in metres."""
    from pyproj import Transformer

    crs = projected_crs(epsg)
    to_ecef = Transformer.from_crs(crs, WGS84_ECEF, always_xy=True)
    to_geo = Transformer.from_crs(crs, crs.geodetic_crs, always_xy=True)
    lon, lat = to_geo.transform(easting, northing)
    if not (math.isfinite(lon) and math.isfinite(lat)):
        raise GeorefError(f"({easting}, {northing}) lies outside EPSG:{epsg}'s domain")
    origin = np.array(to_ecef.transform(easting, northing, 0.0))
    lo, la = math.radians(lon), math.radians(lat)
    up = np.array([math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)])
    # grid east: the central difference of +-1 m in easting, projected into the tangent plane
    e_plus = np.array(to_ecef.transform(easting + 1.0, northing, 0.0))
    e_minus = np.array(to_ecef.transform(easting - 1.0, northing, 0.0))
    x = e_plus - e_minus
    x -= up * (x @ up)
    x /= np.linalg.norm(x)
    y = np.cross(up, x)
    rot = np.column_stack([x, y, up])
    true_east = np.array([-math.sin(lo), math.cos(lo), 0.0])
    true_north = np.cross(up, true_east)
    # the angle from true north to grid north, positive towards east
    conv = math.degrees(math.atan2(float(y @ true_east), float(y @ true_north)))
    return EarthTransform(tuple(float(v) for v in origin), rot, quaternion_of(rot), float(lon), float(lat), conv)


def utm_epsg(lon: float, lat: float) -> int:
    """EPSG code of the WGS 84 UTM zone of (lon, lat) [deg] by the 6 degree rule (326zz north of the
    equator, 327zz south; without the Norway / Svalbard exceptions)."""
    if not (math.isfinite(lon) and math.isfinite(lat) and -80.0 <= lat <= 84.0):
        raise GeorefError(f"({lon:g}, {lat:g}) lies outside the UTM latitudes (80 S to 84 N)")
    zone = int(math.floor((((lon + 180.0) % 360.0)) / 6.0)) + 1
    return (32600 if lat >= 0 else 32700) + min(zone, 60)
