"""``himos maps import``: map files from a real survey site (issue 27).

Input: a classified raster (GeoTIFF or any raster GDAL reads: one band of integer class codes in a
projected CRS in metres, e.g. a UTM zone, or in a geographic CRS with ``--utm``), a mapping of its
codes to the map contract's classes sand / hard / coral, optionally coral colony points (CSV,
GeoJSON, GeoPackage, Shapefile or any vector file GDAL reads) and an area (a window in the raster's
CRS, or a polygon file).  Output: map files (:mod:`himos_core.world.map_io`) with an ``earth`` block
(EPSG code, easting and northing of the map origin) and a ``source`` block saying what was read.
This is the dataset-to-simulator step of HIMoS Sec. VI-A (fig:dataset_generation) for a site of
one's own: classes rasterised onto 0.25 m cells, consolidated into sand / hard / coral, targets
from colony points or drawn per coral cell, and the site cut into sub-maps if asked.

One module per input, in the order the import reads them:

* :mod:`.options`  what was asked (:class:`~.options.ImportOptions`), the one error type
  (:class:`~.options.ImportInputError`) and the class mapping (``--classes``);
* :mod:`.raster`   the classified raster: the CRS, the grid laid over it, the resampling of its
  codes onto the cells and the classes of the cells;
* :mod:`.area`     ``--area``: a window or polygons, and the cells outside the polygons;
* :mod:`.points`   ``--targets``: colony points read, reprojected and snapped to cells;
* :mod:`.vector`   the vector-file reader that points and polygons share (pyogrio, WKB);
* :mod:`.site`     :func:`~.site.import_site` reads and checks everything and builds the map(s), the
  tiles and the report lines the command prints; :func:`~.site.write_site` writes them.

**Bad input** ends with :class:`~.options.ImportInputError`: one line naming the file and the
problem, and nothing is written (:func:`~.site.import_site` reads and checks everything; only
:func:`~.site.write_site` writes).
"""
