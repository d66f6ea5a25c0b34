#!/usr/bin/env python3
"""Writes the synthetic ramp missions under mission/ramps/ (plain python3, no packages).

Each is a straight climb into a headwind: flat ground north of x = 20 m, a ramp rising RISE m
over RUN m towards the south, and a plateau beyond it; the blimp starts at (50, 0) heading
south and the destination is (-45, 0) on the plateau, the centre of its cell. The three ramps are the terrain-safety
review's: 5 m in 17 m, 10 m in 35 m and 6 m in 12 m. Flown in the SITL with the truth wind
`uniform:0.6:0:-0.1` (a 0.6 m/s headwind towards north and a 0.1 m/s downdraft): the tests in
sitl/tests/ramps.rs. The rasters are local ESRI ASCII grids of 1 m cells.

    python3 scripts/make-ramps.py
"""
from pathlib import Path

RAMPS = [(5.0, 17.0), (10.0, 35.0), (6.0, 12.0)]
FOOT_X = 20.0  # local x (north) of the ramp's foot
X_LO, X_HI = -65.0, 65.0  # raster extent, north (a 5 m margin round the area)
Y_LO, Y_HI = -40.0, 40.0  # raster extent, east (a 5 m margin)
CELL = 1.0


def height(x: float, rise: float, run: float) -> float:
    """Ground height at local x: 0 north of the foot, RISE south of the top, linear between."""
    if x >= FOOT_X:
        return 0.0
    if x <= FOOT_X - run:
        return rise
    return rise * (FOOT_X - x) / run


def name(rise: float, run: float) -> str:
    return f"ramp-{rise:g}m-in-{run:g}m"


def asc(rise: float, run: float) -> str:
    ncols = int((Y_HI - Y_LO) / CELL)
    nrows = int((X_HI - X_LO) / CELL)
    lines = [
        f"ncols {ncols}",
        f"nrows {nrows}",
        f"xllcorner {Y_LO}",
        f"yllcorner {X_LO}",
        f"cellsize {CELL}",
    ]
    for row in range(nrows):  # the first row is the northernmost
        x = X_HI - (row + 0.5) * CELL
        h = f"{height(x, rise, run):.3f}"
        lines.append(" ".join([h] * ncols))
    return "\n".join(lines) + "\n"


def toml(rise: float, run: float) -> str:
    n = name(rise, run)
    return f"""# A synthetic ramp (scripts/make-ramps.py): flat ground north of x = {FOOT_X:g} m, rising
# {rise:g} m over {run:g} m towards the south (slope {rise / run:.2f}), then a plateau. The blimp flies
# south from (50, 0) into a 0.6 m/s headwind to (-45, 0) on the plateau. Flown by
# sitl/tests/ramps.rs in the truth wind `uniform:0.6:0:-0.1` (a 0.1 m/s downdraft as well).
name = "{n}"

[grid]
x = {{ lo = -60.0, hi = 60.0, n = 12 }}    # metres north
y = {{ lo = -35.0, hi = 35.0, n = 7 }}     # metres east (the track y = 0 is a cell's centre line)
psi = {{ lo = 90.0, hi = 270.0, n = 20 }}  # yaw, degrees from north towards east
rate = {{ lo = -3.0, hi = 3.0, n = 7 }}    # yaw rate, degrees per second

[vehicle]
alpha_deg_s2 = 0.05
a_h = 0.02
period_s = 20.0
v_x0 = 1.0
cruise_agl = 5.0

[terrain]
kind = "raster"
file = "{n}.asc"   # local metres: easting is y, northing is x

[wind]
rule = "uniform"
speed = 0.6
towards_deg = 0.0

[destination]
x = -45.0   # the centre of the goal cell
y = 0.0

[[starts]]
name = "north"
x = 50.0
y = 0.0
heading_deg = 180.0
"""


def main() -> None:
    out = Path(__file__).resolve().parent.parent / "mission" / "ramps"
    out.mkdir(parents=True, exist_ok=True)
    for rise, run in RAMPS:
        n = name(rise, run)
        (out / f"{n}.asc").write_text(asc(rise, run))
        (out / f"{n}.toml").write_text(toml(rise, run))
        print(f"wrote mission/ramps/{n}.toml and .asc")


if __name__ == "__main__":
    main()
