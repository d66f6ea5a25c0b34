"""The GDAL cross-check of leeway's raster readers: GeoTIFFs written by GDAL (rasterio) over an
analytic ground, read by `leeway check MISSION --heights POINTS.csv`, compared with GDAL's own
reading of the same file at the same places through PROJ's transforms.

Each case writes one GeoTIFF (a CRS, a vertical unit, a data type with or without GDAL's
scale and offset, an orientation, a pixel model, a layout and a compression, maybe a no-data
collar) and a mission whose `[site]` lies inside it, asks leeway for the heights at a lattice
of local points over the mission area, and computes the same heights independently:

- local (x north, y east) -> WGS84 by PROJ's `topocentric` conversion at the site (the local
  tangent plane at height 0, as the mission format defines it; inverted by a few bounded
  Newton steps on PROJ's forward), then WGS84 -> the raster's horizontal CRS by a PROJ
  `Transformer` built from the CRS GDAL reads from the file;
- the height by bilinear interpolation between pixel centres of the pixels GDAL decodes
  (`rasterio` `read`, raw values), placed by the geotransform GDAL reports, times GDAL's band
  scale plus its offset, times the vertical unit's metres PROJ gives for the file's vertical
  CRS. Our own bilinear rather than GDAL's resampled read: rasterio's `sample` is nearest
  neighbour and a resampled `read` averages by its kernel over the output pixel, so neither is
  the point model; the bilinear between pixel centres of GDAL's decoded pixels is the model
  `gdallocationinfo -r bilinear` and leeway both state, and every input of it (the pixels, the
  geotransform with PixelIsPoint and orientation applied, the scale, offset and no-data, the
  CRS) is GDAL's reading, not ours.

Each case must agree within 5 cm everywhere, or (ellipsoidal heights, an unknown vertical CRS)
be refused with exit 2 and a message naming the GeoKey. Everything is written in pytest's
tmp_path; nothing touches the network (PROJ_NETWORK=OFF).
"""
import dataclasses
import math
import os
import subprocess

import numpy as np
import pytest

os.environ["PROJ_NETWORK"] = "OFF"

import rasterio  # noqa: E402
from pyproj import CRS, Transformer  # noqa: E402
from rasterio.transform import Affine  # noqa: E402

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
#: The agreement asked of every case, metres.
TOLERANCE_M = 0.05
#: The mission area: [-AREA, AREA] m north and east of the site.
AREA = 100.0
#: Half the raster's side, metres on the ground: the area, a margin, and room for a collar.
HALF_SIDE = 400.0
#: Pixels of no data round the edge of a case with a collar.
COLLAR = 6


def leeway_bin():
    p = os.environ.get("LEEWAY_BIN") or os.path.join(REPO, "target", "debug", "leeway")
    if not os.path.exists(p):
        pytest.fail("leeway not built (%s): run `cargo build --workspace --bins` first" % p)
    return p


def ground(x, y):
    """The analytic ground, metres AMSL, at local (x north, y east): a tilted plane and a
    Gaussian hill (40 m high, sigma 200 m: slopes to 0.12, curvature at most 1e-3 /m, so the
    bilinear of 10 m pixels is within 1.3 cm of it and a re-interpolation of it at 5 m within
    about as much)."""
    return 150.0 + 0.02 * x - 0.01 * y + 40.0 * np.exp(
        -((x - 30.0) ** 2 + (y + 20.0) ** 2) / (2.0 * 200.0**2)
    )


class Local:
    """The mission's local frame at a site: WGS84 (lon, lat) at height 0 <-> local (x north,
    y east) on the tangent plane, by PROJ's topocentric conversion."""

    def __init__(self, lat, lon):
        self.fwd = Transformer.from_pipeline(
            "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
            "+step +proj=cart +ellps=WGS84 "
            "+step +proj=topocentric +ellps=WGS84 +lat_0=%.12f +lon_0=%.12f +h_0=0" % (lat, lon)
        )

    def to_local(self, lon, lat):
        e, n, _ = self.fwd.transform(lon, lat, np.zeros_like(np.asarray(lon, dtype=float)))
        return np.asarray(n), np.asarray(e)

    def to_wgs84(self, x, y):
        """The (lon, lat) at height 0 whose tangent-plane (north, east) is (x, y): PROJ's
        inverse of the plane's point (which lies d^2/2R above the ellipsoid), then Newton
        steps on the forward by the metres per degree (bounded: 6 steps)."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        u = -(x**2 + y**2) / (2 * 6371e3)
        lon, lat, _ = self.fwd.transform(y, x, u, direction="INVERSE")
        lon, lat = np.asarray(lon), np.asarray(lat)
        for _ in range(6):
            n, e = self.to_local(lon, lat)
            lat = lat + np.degrees((x - n) / 6378137.0)
            lon = lon + np.degrees((y - e) / (6378137.0 * np.cos(np.radians(lat))))
        n, e = self.to_local(lon, lat)
        assert np.max(np.hypot(n - x, e - y)) < 1e-6, "local -> WGS84 did not converge"
        return lon, lat


@dataclasses.dataclass
class Case:
    name: str
    crs: str
    lat: float
    lon: float
    dtype: str = "float32"
    scale: float = 1.0
    offset: float = 0.0
    bottom_up: bool = False
    point: bool = False
    tiled: bool = False
    compress: str = "deflate"
    collar: bool = False
    #: None: leeway must agree with GDAL; else the exit-2 message must contain this.
    refused: str = None


CASES = [
    Case("utm-north", "EPSG:32633", 47.07, 15.44),
    Case("utm-south", "EPSG:32760", -36.8767, 174.7644, tiled=True, compress="lzw"),
    Case("nad83-geographic", "EPSG:4269", 39.74, -105.0, compress="lzw"),
    Case("wgs84-geographic", "EPSG:4326", 61.2, 10.3, tiled=True),
    Case("wgs84-egm96", "EPSG:4326+5773", -3.07, 37.35, compress="none"),
    Case("navd88-us-survey-feet", "EPSG:26917+6360", 35.6, -82.55, tiled=True),
    Case("int16-scale-offset", "EPSG:32632", 46.5, 8.0, dtype="int16", scale=0.1, offset=100.0),
    Case("bottom-up", "EPSG:32631", 45.0, 3.5, bottom_up=True, compress="lzw"),
    Case("pixel-is-point", "EPSG:32617", 35.6, -82.55, point=True, tiled=True),
    Case("nodata-collar", "EPSG:32618", 44.27, -71.3, collar=True, tiled=True, compress="lzw"),
    Case("ellipsoidal-4979", "EPSG:4979", 47.07, 15.44, refused="4979"),
    Case("unknown-vertical", "EPSG:32654+6695", 35.36, 138.73, refused="VerticalCSTypeGeoKey"),
]


def horizontal(crs):
    """The horizontal part of a pyproj CRS and the vertical unit in metres (1 without one)."""
    if crs.is_compound:
        h, v = crs.sub_crs_list
        return h, v.axis_info[0].unit_conversion_factor
    return crs, 1.0


def write_raster(case, path):
    """The case's GeoTIFF over `ground`, 10 m pixels (0.0001 deg geographic) covering
    HALF_SIDE round the site; returns nothing, the file is the result."""
    crs = CRS(case.crs)
    hcrs, unit_m = horizontal(crs)
    local = Local(case.lat, case.lon)
    to_map = Transformer.from_crs("EPSG:4326", hcrs, always_xy=True)
    to_geo = Transformer.from_crs(hcrs, "EPSG:4326", always_xy=True)
    cx, cy = to_map.transform(case.lon, case.lat)
    if hcrs.is_geographic:
        px = py = 1e-4
        half = [HALF_SIDE / (111320.0 * math.cos(math.radians(case.lat))), HALF_SIDE / 110570.0]
    else:
        px = py = 10.0
        half = [HALF_SIDE, HALF_SIDE]
    cols, rows = int(2 * half[0] / px), int(2 * half[1] / py)
    x0, ytop = cx - half[0], cy + half[1]
    # Pixel centres, north row first.
    mx = x0 + (np.arange(cols) + 0.5) * px
    my = ytop - (np.arange(rows) + 0.5) * py
    gx, gy = np.meshgrid(mx, my)
    lon, lat = to_geo.transform(gx, gy)
    n, e = local.to_local(lon, lat)
    metres = ground(n, e)
    raw = (metres / unit_m - case.offset) / case.scale
    nodata = None
    if case.dtype == "int16":
        raw = np.round(raw)
        nodata = -32768
    else:
        nodata = -9999.0
    data = raw.astype(case.dtype)
    if case.collar:
        data[:COLLAR, :] = nodata
        data[-COLLAR:, :] = nodata
        data[:, :COLLAR] = nodata
        data[:, -COLLAR:] = nodata
    transform = Affine(px, 0.0, x0, 0.0, -py, ytop)
    if case.bottom_up:
        data = data[::-1, :]
        transform = Affine(px, 0.0, x0, 0.0, py, ytop - rows * py)
    profile = dict(
        driver="GTiff",
        width=cols,
        height=rows,
        count=1,
        dtype=case.dtype,
        crs=rasterio.crs.CRS.from_wkt(crs.to_wkt()),
        transform=transform,
        nodata=nodata,
        compress=case.compress,
    )
    if case.tiled:
        profile.update(tiled=True, blockxsize=128, blockysize=128)
    else:
        profile.update(tiled=False, blockysize=7)
    with rasterio.open(path, "w", **profile) as dst:
        if case.point:
            dst.update_tags(AREA_OR_POINT="Point")
        if case.scale != 1.0 or case.offset != 0.0:
            dst.scales = (case.scale,)
            dst.offsets = (case.offset,)
        dst.write(data, 1)


def check_written(case, tif):
    """That GDAL wrote what the case is about (so a case cannot pass by testing less): the
    layout, the compression, the orientation, the pixel model, the scale and offset."""
    with rasterio.open(tif) as src:
        assert src.profile.get("tiled", False) == case.tiled, src.profile
        want = None if case.compress == "none" else case.compress
        got = src.compression.value.lower() if src.compression else None
        assert got == want, (got, want)
        assert (src.transform.e > 0) == case.bottom_up, src.transform
        assert (src.scales[0], src.offsets[0]) == (case.scale, case.offset)
        point = src.tags().get("AREA_OR_POINT") == "Point"
        assert point == case.point, src.tags()
        area_transform = src.transform
    if case.point:
        # The file's tiepoint is a pixel centre: read as a corner, it moves by half a pixel.
        with rasterio.Env(GTIFF_POINT_GEO_IGNORE=True):
            with rasterio.open(tif) as src:
                assert src.transform.c == pytest.approx(area_transform.c + area_transform.a / 2)


def write_mission(case, tif, path):
    with open(path, "w") as f:
        f.write(
            """name = "gdal-%s"

[site]
lat_deg = %.10f
lon_deg = %.10f

[grid]
x = { lo = %r, hi = %r, n = 10 }
y = { lo = %r, hi = %r, n = 10 }
psi = { lo = 0.0, hi = 360.0, n = 8 }
rate = { lo = -3.0, hi = 3.0, n = 3 }

[vehicle]
alpha_deg_s2 = 0.05
a_h = 0.02
period_s = 20.0
v_x0 = 1.0
cruise_agl = 5.0

[terrain]
kind = "raster"
file = "%s"

[wind]
rule = "uniform"
speed = 0.4
towards_deg = 0.0

[destination]
x = 50.0
y = 50.0

[[starts]]
name = "A"
x = -50.0
y = -50.0
heading_deg = 0.0
"""
            % (case.name, case.lat, case.lon, -AREA, AREA, -AREA, AREA, os.path.basename(tif))
        )


def points():
    """A lattice over the mission area, off the planning grid's nodes and leeway's resampling
    lattice (a step of 200/37 m), and its corners."""
    s = np.linspace(-AREA, AREA, 38)
    x, y = np.meshgrid(s, s)
    return x.ravel(), y.ravel()


def gdal_heights(case, tif, x, y):
    """GDAL's reading of `tif` at local (x, y): see the module doc."""
    with rasterio.Env(GTIFF_REPORT_COMPD_CS=True):
        with rasterio.open(tif) as src:
            raw = src.read(1).astype(np.float64)
            nodata = src.nodata
            scale, offset = src.scales[0], src.offsets[0]
            inverse = ~src.transform
            crs = CRS(src.crs.to_wkt())
            tags = src.tags()
    if case.point:
        assert tags.get("AREA_OR_POINT") == "Point", tags
    hcrs, unit_m = horizontal(crs)
    lon, lat = Local(case.lat, case.lon).to_wgs84(x, y)
    mx, my = Transformer.from_crs("EPSG:4326", hcrs, always_xy=True).transform(lon, lat)
    col, row = inverse @ (np.asarray(mx), np.asarray(my))
    # Pixel centres at (j + 0.5, i + 0.5).
    u, v = col - 0.5, row - 0.5
    j, i = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = u - j, v - i
    assert i.min() >= 0 and j.min() >= 0
    assert i.max() + 1 < raw.shape[0] and j.max() + 1 < raw.shape[1]
    z00, z01 = raw[i, j], raw[i, j + 1]
    z10, z11 = raw[i + 1, j], raw[i + 1, j + 1]
    if nodata is not None:
        for z in (z00, z01, z10, z11):
            assert not np.any(z == nodata), "a test point needs a pixel without data"
    z = (z00 * (1 - fu) + z01 * fu) * (1 - fv) + (z10 * (1 - fu) + z11 * fu) * fv
    return (z * scale + offset) * unit_m


def leeway_heights(mission, csv):
    r = subprocess.run(
        [leeway_bin(), "check", mission, "--heights", csv],
        capture_output=True,
        text=True,
        timeout=120,
    )
    return r


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_leeway_reads_the_raster_as_gdal_does(case, tmp_path):
    tif = str(tmp_path / ("%s.tif" % case.name))
    mission = str(tmp_path / ("%s.toml" % case.name))
    csv = str(tmp_path / "points.csv")
    write_raster(case, tif)
    check_written(case, tif)
    write_mission(case, tif, mission)
    x, y = points()
    with open(csv, "w") as f:
        f.write("x,y\n")
        for a, b in zip(x, y):
            f.write("%r,%r\n" % (float(a), float(b)))
    r = leeway_heights(mission, csv)
    if case.refused is not None:
        assert r.returncode == 2, (r.returncode, r.stdout[:500], r.stderr)
        assert case.refused in r.stderr and "GeoKey" in r.stderr, r.stderr
        assert r.stdout == "", r.stdout[:500]
        print("%s: refused: %s" % (case.name, r.stderr.strip().splitlines()[-1]))
        return
    assert r.returncode == 0, (r.returncode, r.stderr)
    rows = r.stdout.strip().splitlines()
    assert rows[0] == "x,y,height_m"
    got = np.array([[float(v) for v in row.split(",")] for row in rows[1:]])
    assert got.shape == (len(x), 3)
    assert np.allclose(got[:, 0], x) and np.allclose(got[:, 1], y)
    want = gdal_heights(case, tif, x, y)
    err = np.abs(got[:, 2] - want)
    # How well this test's own chain (PROJ, GDAL's pixels) reproduces the ground it wrote: a
    # check of the test itself (the bilinear of 10 m pixels, and int16's 5 cm steps).
    own = np.max(np.abs(want - ground(x, y)))
    print(
        "%s: max |leeway - GDAL| %.1f mm (mean %.1f mm) over %d points; |GDAL - ground| %.1f mm"
        % (case.name, 1e3 * err.max(), 1e3 * err.mean(), len(x), 1e3 * own)
    )
    assert own < 0.1, "the test's own chain is %.3f m from the ground it wrote" % own
    worst = int(np.argmax(err))
    assert err.max() < TOLERANCE_M, "at x %.2f y %.2f: leeway %.4f m, GDAL %.4f m" % (
        x[worst],
        y[worst],
        got[worst, 2],
        want[worst],
    )
