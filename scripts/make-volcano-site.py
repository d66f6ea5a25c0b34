#!/usr/bin/env python3
"""Write mission/maunga-whau.asc + .prj: R's `datasets::volcano` (Maunga Whau / Mt Eden,
Auckland) as an ESRI ASCII grid in WGS 84 / UTM zone 60S (EPSG:32760), heights in metres
above mean sea level (issue 15, point 5).

The data (R's own documentation, `?volcano` and the examples of `?persp`): an 87 x 61 matrix
of heights in metres on a 10 m x 10 m grid, "digitized from a topographic map by Ross Ihaka.
These data should not be regarded as accurate."; its rows run S to N (row 1 southmost) and
its columns E to W (column 1 eastmost): `?persp` says `x <- 10 * (1:nrow(z))   # 10 meter
spacing (S to N)`, `y <- 10 * (1:ncol(z))   # 10 meter spacing (E to W)`, and `?filled.contour`
labels the same axes "Meters North" and "Meters West".

R gives no georeference, so this script makes one, and says so: the highest cell (195 m, row
20, column 31; the summit is 196 m AMSL) is put at the summit's published position, 36°52'36"S
174°45'52"E (to about 30 m), converted to UTM 60S by PROJ and rounded to the metre; the grid's
rows and columns follow UTM grid north and east (the map it was digitized from was on a
national grid; grid north there and in UTM differ by about a degree). Heights are taken as
metres AMSL (the summit cell, 195 m, against the published 196 m).

Run (not by the tests; the outputs are committed), with R (Debian `r-base-core`) installed:
    python="$(tests/pyenv.sh)" && "$python" -m pip install pyproj
    "$python" scripts/make-volcano-site.py
It prints the georeference and a few known points (latitude, longitude, height) that
`tests/cli_mission.rs` checks through leeway's own reader.
"""
import os
import subprocess

from pyproj import Transformer

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "mission")
NAME = "maunga-whau"
SUMMIT = (-(36 + 52 / 60 + 36 / 3600), 174 + 45 / 60 + 52 / 3600)  # lat, lon, degrees
CELL = 10.0  # metres (R's documentation)
TO_UTM = Transformer.from_crs("EPSG:4326", "EPSG:32760", always_xy=True)
TO_GEO = Transformer.from_crs("EPSG:32760", "EPSG:4326", always_xy=True)
# WGS 84 / UTM zone 60S as ESRI WKT 1 (what leeway's .prj reader takes, src/terrain/prj.rs).
PRJ = (
    'PROJCS["WGS_1984_UTM_Zone_60S",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",'
    'SPHEROID["WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],'
    'UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],'
    'PARAMETER["False_Easting",500000.0],PARAMETER["False_Northing",10000000.0],'
    'PARAMETER["Central_Meridian",177.0],PARAMETER["Scale_Factor",0.9996],'
    'PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]'
)


def volcano():
    """R's matrix as rows of ints, volcano[i][j] = row i+1, column j+1."""
    text = subprocess.run(
        ["Rscript", "-e", "write.table(datasets::volcano, sep=',', row.names=FALSE, col.names=FALSE)"],
        check=True, capture_output=True, text=True,
    ).stdout
    rows = [[int(v) for v in line.split(",")] for line in text.splitlines() if line.strip()]
    if len(rows) != 87 or any(len(r) != 61 for r in rows):
        raise SystemExit(f"volcano: {len(rows)} rows, expected 87 x 61")
    return rows


def main():
    v = volcano()
    top = max(max(r) for r in v)
    peaks = [(i, j) for i, r in enumerate(v) for j, h in enumerate(r) if h == top]
    if top != 195 or len(peaks) != 1:
        raise SystemExit(f"volcano: highest {top} at {peaks}, expected one cell of 195 m")
    (pi, pj) = peaks[0]  # 0-based row (S to N) and column (E to W)
    e0, n0 = (round(c) for c in TO_UTM.transform(SUMMIT[1], SUMMIT[0]))
    rows, cols = len(v), len(v[0])

    def centre(i, j):
        """UTM (easting, northing) of cell (i, j)'s centre."""
        return e0 - (j - pj) * CELL, n0 + (i - pi) * CELL

    west, south = centre(0, cols - 1)[0] - CELL / 2, centre(0, 0)[1] - CELL / 2
    lines = [
        f"ncols        {cols}",
        f"nrows        {rows}",
        f"xllcorner    {west:.1f}",
        f"yllcorner    {south:.1f}",
        f"cellsize     {CELL:.1f}",
    ]
    # ESRI ASCII: the first line is the northmost row, each line from west to east.
    for i in reversed(range(rows)):
        lines.append(" ".join(str(v[i][j]) for j in reversed(range(cols))))
    asc = os.path.join(OUT, f"{NAME}.asc")
    with open(asc, "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(OUT, f"{NAME}.prj"), "w") as f:
        f.write(PRJ)
    lon, lat = TO_GEO.transform(e0, n0)
    print(f"wrote {asc}: {cols} x {rows} cells of {CELL} m, EPSG:32760")
    print(f"extent E {west:.1f}..{west + cols * CELL:.1f}, N {south:.1f}..{south + rows * CELL:.1f}")
    print(f"summit cell (row {pi + 1}, column {pj + 1}) centre E {e0} N {n0} = {lat:.7f}, {lon:.7f}: {top} m")
    for i, j in [(0, 0), (0, cols - 1), (rows - 1, 0), (rows - 1, cols - 1), (pi + 10, pj - 5)]:
        e, n = centre(i, j)
        lo, la = TO_GEO.transform(e, n)
        print(f"  row {i + 1:2} column {j + 1:2}: E {e:.0f} N {n:.0f} = {la:.7f}, {lo:.7f}: {v[i][j]} m")


if __name__ == "__main__":
    main()
