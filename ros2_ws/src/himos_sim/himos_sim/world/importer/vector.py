"""The vector files of an import: colony points and area polygons, read with pyogrio.

:func:`read_vector` returns a layer's geometries as GeoJSON-like mappings and its pyproj CRS; the
geometries come as WKB, decoded here (:func:`_wkb`) so that shapely is not needed.
"""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

from himos_sim.world.importer.options import ImportInputError


def _wkb(buf: bytes, off: int = 0) -> tuple[dict, int]:
    """One WKB / EWKB / ISO-WKB geometry at ``off`` as a GeoJSON-like mapping (x, y only), and the
    offset after it.  pyogrio returns geometries as WKB; reading them here keeps shapely out."""
    e = "<" if buf[off] == 1 else ">"
    (t,) = struct.unpack_from(e + "I", buf, off + 1)
    off += 5
    has_z, has_m = bool(t & 0x80000000), bool(t & 0x40000000)
    if t & 0x20000000:                  # EWKB SRID
        off += 4
    t &= 0x0FFFFFFF
    base, dims = t % 1000, t // 1000    # ISO: 1000 Z, 2000 M, 3000 ZM
    has_z |= dims in (1, 3)
    has_m |= dims in (2, 3)
    n = 2 + has_z + has_m

    def coords(count: int) -> list[tuple[float, float]]:
        nonlocal off
        vals = struct.unpack_from(e + "d" * (n * count), buf, off)
        off += 8 * n * count
        return [(vals[i * n], vals[i * n + 1]) for i in range(count)]

    def count() -> int:
        nonlocal off
        (k,) = struct.unpack_from(e + "I", buf, off)
        off += 4
        return k

    if base == 1:
        return {"type": "Point", "coordinates": coords(1)[0]}, off
    if base == 2:
        return {"type": "LineString", "coordinates": coords(count())}, off
    if base == 3:
        return {"type": "Polygon", "coordinates": [coords(count()) for _ in range(count())]}, off
    if base in (4, 5, 6, 7):
        parts = []
        for _ in range(count()):
            g, off = _wkb(buf, off)
            parts.append(g)
        kind = {4: "MultiPoint", 5: "MultiLineString", 6: "MultiPolygon", 7: "GeometryCollection"}[base]
        if base == 7:
            return {"type": kind, "geometries": parts}, off
        return {"type": kind, "coordinates": [g["coordinates"] for g in parts]}, off
    return {"type": f"WKB type {t}", "coordinates": []}, off


def crs_of(spec: Any, where: str):
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        return CRS.from_user_input(spec)
    except (CRSError, TypeError):
        raise ImportInputError(f"{where}: unknown CRS {spec!r}") from None


def read_vector(path: Path, layer: str | None, what: str, crs: str | None = None) -> tuple[list[dict | None], Any]:
    """Geometries (None for a feature without one) and the pyproj CRS of a vector file's layer
    (``crs`` if given, else the file's; a file without one is an error)."""
    import pyogrio
    from pyogrio.errors import DataLayerError, DataSourceError

    if not path.is_file():
        raise ImportInputError(f"{path}: the {what} file does not exist")
    try:
        layers = pyogrio.list_layers(path)
        if layer is None and len(layers) > 1:
            names = ", ".join(str(n) for n, _ in layers[:5])
            raise ImportInputError(f"{path}: has {len(layers)} layers ({names}); choose one with --targets-layer")
        meta, _, geometry, _ = pyogrio.raw.read(path, layer=layer, read_geometry=True, columns=[])
    except (DataSourceError, DataLayerError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise ImportInputError(f"{path}: cannot read the {what} file as a vector file ({first})") from None
    if meta.get("geometry_type") in (None, "None") or geometry is None:
        raise ImportInputError(f"{path}: the {what} file has no geometry column")
    if crs is not None:
        file_crs = crs_of(crs, "--targets-crs")
    elif meta.get("crs") is None:
        raise ImportInputError(f"{path}: the {what} file has no CRS; give it one"
                               + (", or pass --targets-crs" if what == "points" else ""))
    else:
        file_crs = crs_of(meta["crs"], str(path))
    return [None if g is None else _wkb(bytes(g))[0] for g in geometry], file_crs
