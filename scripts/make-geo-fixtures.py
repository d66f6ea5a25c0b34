#!/usr/bin/env python3
"""Write the georeferenced test rasters under mission/fixtures/geo/ (issue 15, point 2).

Each raster samples one known ground, defined in the local tangent plane (x north, y east) at
the site SITE, at its own pixel centres: every pixel centre is converted from the raster's CRS
to WGS84 and then to the local plane by PROJ (pyproj), independently of leeway's own geodesy
(map_3d + utm). So a test that reads a raster through leeway's mission loader and finds
`ground(x, y)` at local points checks the whole chain local -> WGS84 -> raster CRS -> bilinear.
GDAL (rasterio) writes the files, GeoKeys and .prj as it writes any DEM.

Run (not by the tests; the outputs are committed):
    python3 -m venv /tmp/geo && /tmp/geo/bin/pip install rasterio pyproj numpy
    /tmp/geo/bin/python scripts/make-geo-fixtures.py
"""
import os

import numpy as np
import rasterio
from pyproj import CRS, Transformer
from rasterio.transform import from_origin

SITE = (36.33, -84.18)  # lat, lon (near Jacksboro, Tennessee; UTM zone 16N)
OUT = os.path.join(os.path.dirname(__file__), "..", "mission", "fixtures", "geo")

# WGS84 lon/lat (h = 0) -> local east, north, up at the site, by PROJ's topocentric step.
TO_LOCAL = Transformer.from_pipeline(
    "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert +xy_in=deg "
    "+xy_out=rad +step +proj=cart +ellps=WGS84 "
    f"+step +proj=topocentric +ellps=WGS84 +lat_0={SITE[0]} +lon_0={SITE[1]} +h_0=0"
)


def ground(x, y):
    """The known ground, metres AMSL, at local x north, y east (metres)."""
    return 300.0 + 0.08 * x - 0.05 * y + 20.0 * np.exp(-((x - 30.0) ** 2 + (y + 20.0) ** 2) / (2 * 60.0**2))




def write(name, crs, west, north, dx, dy, cols, rows, nodata_cols=0, driver="GTiff", dtype="float32"):
    c = np.arange(cols) + 0.5
    r = np.arange(rows) + 0.5
    X, Y = np.meshgrid(west + c * dx, north - r * dy)
    if CRS(crs).is_geographic:
        to_local_lat, to_local_lon = Y, X
        e, n, _ = TO_LOCAL.transform(to_local_lat, to_local_lon, np.zeros_like(X))
        lx, ly = n, e
    else:
        to_wgs = Transformer.from_crs(crs, 4326, always_xy=True)
        lon, lat = to_wgs.transform(X, Y)
        e, n, _ = TO_LOCAL.transform(lat, lon, np.zeros_like(X))
        lx, ly = n, e
    z = ground(lx, ly).astype(dtype)
    profile = dict(driver=driver, width=cols, height=rows, count=1, dtype=dtype, crs=crs,
                   transform=from_origin(west, north, dx, dy))
    if nodata_cols:
        z[:, :nodata_cols] = -9999.0
        profile["nodata"] = -9999.0
    if driver == "GTiff":
        profile["compress"] = "deflate"
    path = os.path.join(OUT, name)
    with rasterio.open(path, "w", **profile) as f:
        f.write(z, 1)
    print("wrote", path, crs, cols, "x", rows)


def main():
    os.makedirs(OUT, exist_ok=True)
    # The site in UTM 16N, and a 300 m square of 5 m pixels around it, snapped to 5 m.
    e0, n0 = Transformer.from_crs(4326, 32616, always_xy=True).transform(SITE[1], SITE[0])
    west, north = np.floor((e0 - 150) / 5) * 5, np.ceil((n0 + 150) / 5) * 5
    write("utm16n.tif", "EPSG:32616", west, north, 5.0, 5.0, 60, 60)
    # The same with a no-data collar: the 8 westernmost columns (40 m) missing.
    write("utm16n-collar.tif", "EPSG:32616", west, north, 5.0, 5.0, 60, 60, nodata_cols=8)
    # An ESRI ASCII grid with a .prj (GDAL's AAIGrid driver writes both), 10 m cells.
    write("utm16n.asc", "EPSG:32616", west, north, 10.0, 10.0, 30, 30, driver="AAIGrid")
    # Geographic WGS 84: pixels of 0.00005 deg (5.6 m north, 4.5 m east at the site).
    d = 0.00005
    write("wgs84.tif", "EPSG:4326", SITE[1] - 0.0018, SITE[0] + 0.0015, d, d, 72, 60)
    # Geographic NAD83 as an ESRI ASCII grid with a .prj (heights from the same WGS84
    # positions: leeway takes NAD83 as WGS84, so the test measures only leeway's chain).
    write("nad83.asc", "EPSG:4269", SITE[1] - 0.0018, SITE[0] + 0.0015, d, d, 72, 60, driver="AAIGrid")
    # A CRS leeway does not read: Web Mercator.
    write("webmercator.tif", "EPSG:3857", -9370800.0, 4347300.0, 5.0, 5.0, 8, 8)


if __name__ == "__main__":
    main()
