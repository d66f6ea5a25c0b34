#!/usr/bin/env python3
"""Seeds for the `mission` fuzz target that its mutations do not reach from the real files:
whole missions written with inline tables and dotted keys, every table written as an array
of its values (refused since these seeds first reached serde's positional form of a struct:
src/mission/table_only.rs), and the checker's branches behind a whole changed value (each
raster beside mission/ under each kind of placement, points out of range or half given,
obstacles and axes at their edges, a grid too large for the target's per-cell map).

Written to fuzz/corpus/mission/seed-forms-NNN-TAG.toml (scripts/fuzz-cmin.sh keeps those that
add coverage, under their hashes). The target parses a mission as if it were
mission/fuzz.toml, so `terrain.file` here is relative to mission/. Plain python, no packages:
    python3 fuzz/seeds-mission-forms.py [OUT_DIR]
"""
import os
import re
import sys

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
OUT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "fuzz", "corpus", "mission")


def read(rel):
    with open(os.path.join(ROOT, "mission", rel)) as f:
        return f.read()


# The sections of a small analytic mission, one value each, so any one can be rewritten.
BASE = {
    "name": 'name = "forms"',
    "grid": "grid = { x = { lo = -100.0, hi = 100.0, n = 20 }, y = { lo = -100.0, hi = 100.0, "
            "n = 20 }, psi = { lo = 90.0, hi = 270.0, n = 20 }, rate = { lo = -3.0, hi = 3.0, "
            "n = 7 } }",
    "vehicle": "vehicle = { alpha_deg_s2 = 0.05, a_h = 0.02, period_s = 20.0, v_x0 = 1.0, "
               "cruise_agl = 5.0 }",
    "terrain": 'terrain = { kind = "analytic", slope_x = 0.03, x0 = -100.0, hills = [ { name = '
               '"A", x = 0.0, y = 0.0, radius = 50.0, height = 30.0 } ] }',
    "wind": 'wind = { rule = "terrain", speed = 0.4, towards_deg = 0.0 }',
    "destination": "destination = { x = -95.0, y = -5.0 }",
    "starts": 'starts = [ { name = "I", x = 95.0, y = 5.0, heading_deg = 180.0 } ]',
}

# Each struct's fields in declaration order (src/mission/raw.rs), as TOML values.
SEQUENCES = {
    "grid": ["[-100.0, 100.0, 20]", "[-100.0, 100.0, 20]", "[90.0, 270.0, 20]",
             "[-3.0, 3.0, 7]"],
    "vehicle": ["0.05", "0.02", "20.0", "1.0", "5.0"],
    "terrain": ['"analytic"', "0.0", "0.03", "0.0", "-100.0", "0.0",
                '[["A", 0.0, 0.0, 50.0, 30.0]]', '"ridge.asc"', "0.0", "0.0"],
    "wind": ['"terrain"', "0.4", "0.0"],
    "destination": ["-95.0", "-5.0", "1.0", "2.0"],
    "site": ["-36.8", "174.7", '"amsl"', '"ltp-ned"'],
    "rewards": ["1.0", "-1.0", "-1.0", "-1.0"],
    "solver": ["0.95", "1e-6"],
}
# Arrays of tables: the element written as an array.
ELEMENTS = {
    "starts": ['"I"', "95.0", "5.0", "1.0", "2.0", "180.0"],
    "obstacles": ['"circle"', "0.0", "0.0", "5.0", "[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]"],
}

# Whole missions written with every table, axis and point as an inline value or dotted keys.
INLINE = {
    "raster-site-latlon": """\
site = { lat_deg = -36.8766663, lon_deg = 174.7644447, datum = "amsl", frame = "ltp-ned" }
grid = { x = { lo = -90.0, hi = 110.0, n = 20 }, y = { lo = 20.0, hi = 220.0, n = 20 }, psi = { lo = 90.0, hi = 270.0, n = 20 }, rate = { lo = -3.0, hi = 3.0, n = 7 } }
vehicle = { alpha_deg_s2 = 0.05, a_h = 0.02, period_s = 20.0, v_x0 = 1.0, cruise_agl = 5.0 }
terrain = { kind = "raster", file = "maunga-whau.asc" }
wind = { rule = "terrain", speed = 0.4, towards_deg = 0.0 }
destination = { lat_deg = -36.8773, lon_deg = 174.7665 }
starts = [ { name = "I", lat_deg = -36.8757, lon_deg = 174.7667, heading_deg = 180.0 }, { name = "II", x = 100.0, y = 135.0, heading_deg = 180.0 } ]
obstacles = [ { kind = "circle", x = 0.0, y = 100.0, radius = 10.0 }, { kind = "polygon", vertices = [[0.0, 150.0], [10.0, 150.0], [10.0, 160.0]] } ]
rewards = { goal = 1.0, out = -1.0, obstacle = -1.0, steep = -1.0 }
solver = { gamma = 0.95, epsilon = 1e-6 }
""",
    "dotted-keys": """\
name = "b"
grid.x = { lo = -100.0, hi = 100.0, n = 20 }
grid.y = { lo = -100.0, hi = 100.0, n = 20 }
grid.psi.lo = 90.0
grid.psi.hi = 270.0
grid.psi.n = 20
grid.rate = { lo = -3.0, hi = 3.0, n = 7 }
vehicle.alpha_deg_s2 = 0.05
vehicle.a_h = 0.02
vehicle.period_s = 20.0
vehicle.v_x0 = 1.0
vehicle.cruise_agl = 5.0
terrain = { kind = "analytic", base = 10.0, slope_x = 0.03, slope_y = -0.01, x0 = -100.0, hills = [ { name = "A", x = 0.0, y = 0.0, radius = 50.0, height = 30.0 }, { name = "B", x = -20.0, y = 20.0, radius = 15.0, height = 40.0 } ] }
wind.rule = "terrain"
wind.speed = 0.4
wind.towards_deg = 0.0
destination.x = -95.0
destination.y = -5.0
rewards.goal = 2.0
solver.gamma = 0.9
[[starts]]
name = "I"
x = 95.0
y = 5.0
heading_deg = 180.0
""",
    "uniform-empty-tables": """\
name = "c"
site = { lat_deg = -35.363261, lon_deg = 149.165230, datum = "amsl" }
grid = { x = { lo = -29.25, hi = 3.75, n = 22 }, y = { lo = -15.75, hi = 14.25, n = 20 }, psi = { lo = 90.0, hi = 270.0, n = 20 }, rate = { lo = -3.0, hi = 3.0, n = 7 } }
vehicle = { alpha_deg_s2 = 0.05, a_h = 0.02, period_s = 20.0, v_x0 = 0.15, cruise_agl = 2.0 }
terrain = { kind = "analytic", base = 584.0 }
wind = { rule = "uniform", speed = 0.5, towards_deg = 45.0 }
destination = { x = -24.0, y = 0.0 }
starts = [ { name = "origin", x = 0.0, y = 0.0, heading_deg = 180.0 } ]
rewards = {}
solver = {}
obstacles = []
""",
}
# The same as written but with an empty name.
INLINE["empty-name"] = 'name = ""\n' + INLINE["raster-site-latlon"]


def mission(**over):
    sections = dict(BASE)
    sections.update(over)
    return "\n".join(v for v in sections.values() if v is not None) + "\n"


def wrong(value):
    return "1.0" if value.startswith('"') else '"s"'


def variants(fields):
    """Full, one too many, empty, the first field of the wrong type: before arrays were
    refused, each prefix and each wrong field reached a branch of its own; now any array is
    refused before its values are read."""
    return {"full": fields, "long": fields + ["0.0"], "empty": [],
            "wrong": [wrong(fields[0])] + fields[1:]}


def sub(text, pattern, repl):
    new, n = re.subn(pattern, repl, text, count=1, flags=re.M)
    assert n == 1, (pattern, text[:80])
    return new


def seeds():
    for tag, text in INLINE.items():
        yield f"inline-{tag}", text
    for key, fields in SEQUENCES.items():
        for tag, v in variants(fields).items():
            yield f"{key}-array-{tag}", mission(**{key: f"{key} = [{', '.join(v)}]"})
    for key, fields in ELEMENTS.items():
        for tag, v in variants(fields).items():
            yield f"{key}-array-{tag}", mission(**{key: f"{key} = [[{', '.join(v)}]]"})
    yield "axes-as-arrays", mission(grid="grid = { x = [-100.0, 100.0], y = [-100.0, 100.0, "
                                        '"n"], psi = [90.0, 270.0, 20, 1], rate = [] }')
    for tag, hills in [("short", '[["A", 0.0]]'), ("wrong", "[[1.0, 0.0, 0.0, 1.0, 1.0]]"),
                       ("full", '[["A", 0.0, 0.0, 10.0, 10.0]]'), ("empty", "[]")]:
        yield f"hill-array-{tag}", mission(
            terrain=f'terrain = {{ kind = "analytic", hills = {hills} }}')

    # Every raster beside mission/, under a site (georeferenced placement) and under an
    # origin (local placement), and the two mixed.
    rasters = ["fixtures/geo/utm16n.tif", "fixtures/geo/utm16n.asc",
               "fixtures/geo/utm16n-collar.tif", "fixtures/geo/webmercator.tif",
               "fixtures/geo/wgs84.tif", "fixtures/geo/nad83.asc", "fixtures/nodata.tif",
               "fixtures/ridge-int16-point.tif", "ridge.tif", "ridge.asc", "maunga-whau.asc",
               "missing.asc", "ridge.toml", "", "fixtures"]
    utm = read("fixtures/geo/utm16n.toml")
    ridge = read("ridge.toml")
    for i, r in enumerate(rasters):
        yield f"raster-site-{i}", sub(utm, r'^file = .*$', f'file = "{r}"')
        yield f"raster-origin-{i}", sub(ridge, r'^file = .*$', f'file = "{r}"')
    yield "raster-site-and-origin", sub(utm, r'^file = .*$',
                                        'file = "fixtures/geo/utm16n.tif"\norigin_north = 1.0')
    yield "raster-origin-and-site", sub(ridge, r'^name = .*$',
                                        'name = "ridge"\nsite = { lat_deg = 36.33, lon_deg = -84.18 }')
    yield "raster-origin-north-only", sub(ridge, r'^origin_east = .*$', "")
    yield "raster-no-origin", sub(sub(ridge, r'^origin_east = .*$', ""),
                                  r'^origin_north = .*$', "")
    yield "raster-origin-far", sub(ridge, r'^origin_north = .*$', "origin_north = 1e9")
    yield "raster-with-hills", sub(ridge, r'^file = .*$',
                                   'file = "ridge.asc"\nslope_x = 0.1\nhills = []')
    yield "analytic-with-file", mission(terrain='terrain = { kind = "analytic", file = "r.asc",'
                                                ' origin_north = 0.0 }')
    yield "terrain-kind-other", mission(terrain='terrain = { kind = "dem" }')

    # Points: out of range, half given, mixed, without a site.
    mw = read("maunga-whau.toml")
    dest = r'^\[destination\]\nx = .*\ny = .*$'
    for tag, point in [("lat-91", "lat_deg = 91.0\nlon_deg = 174.7"),
                       ("lon-181", "lat_deg = -36.8\nlon_deg = 181.0"),
                       ("lat-only", "lat_deg = -36.8"), ("x-only", "x = 1.0"),
                       ("x-and-lat", "x = 1.0\nlat_deg = -36.8"),
                       ("all-four", "x = 1.0\ny = 2.0\nlat_deg = -36.8\nlon_deg = 174.7"),
                       ("far", "lat_deg = -36.0\nlon_deg = 174.0"), ("none", ""),
                       ("nan", "x = nan\ny = 0.0"), ("inf", "lat_deg = inf\nlon_deg = 0.0")]:
        yield f"point-{tag}", sub(mw, dest, f"[destination]\n{point}")
        yield f"point-nosite-{tag}", mission(destination=f"destination = {{ {point.replace(chr(10), ', ')} }}")
    yield "start-lat-lon-nosite", mission(
        starts='starts = [ { name = "I", lat_deg = 1.0, lon_deg = 2.0, heading_deg = 0.0 } ]')
    yield "start-unnamed-twice", mission(
        starts='starts = [ { name = "", x = 95.0, y = 5.0, heading_deg = 180.0 }, '
               '{ name = "", x = 95.0, y = 5.0, heading_deg = 180.0 } ]')
    yield "start-heading-off-axis", mission(
        starts='starts = [ { name = "I", x = 95.0, y = 5.0, heading_deg = 0.0 } ]')
    yield "start-heading-big", mission(
        starts='starts = [ { name = "I", x = 95.0, y = 5.0, heading_deg = 1e300 } ]')

    # Obstacles at their edges.
    for tag, obs in [("two-vertices", '{ kind = "polygon", vertices = [[0.0, 0.0], [1.0, 1.0]] }'),
                     ("zero-area", '{ kind = "polygon", vertices = [[0.0, 0.0], [1.0, 1.0], '
                                   '[2.0, 2.0]] }'),
                     ("clockwise", '{ kind = "polygon", vertices = [[0.0, 0.0], [0.0, 30.0], '
                                   '[30.0, 30.0], [30.0, 0.0]] }'),
                     ("outside", '{ kind = "polygon", vertices = [[500.0, 500.0], '
                                 '[600.0, 500.0], [600.0, 600.0]] }'),
                     ("straddling", '{ kind = "polygon", vertices = [[90.0, -150.0], '
                                    '[150.0, -150.0], [150.0, 150.0], [90.0, 150.0]] }'),
                     ("on-goal", '{ kind = "circle", x = -95.0, y = -5.0, radius = 3.0 }'),
                     ("on-start", '{ kind = "polygon", vertices = [[90.0, 0.0], [100.0, 0.0], '
                                  '[100.0, 10.0], [90.0, 10.0]] }'),
                     ("radius-0", '{ kind = "circle", x = 0.0, y = 0.0, radius = 0.0 }'),
                     ("radius-huge", '{ kind = "circle", x = 0.0, y = 0.0, radius = 1e300 }'),
                     ("circle-vertices", '{ kind = "circle", x = 0.0, y = 0.0, radius = 1.0, '
                                         'vertices = [] }'),
                     ("polygon-radius", '{ kind = "polygon", radius = 1.0, vertices = '
                                        '[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]] }'),
                     ("kind-other", '{ kind = "square" }')]:
        yield f"obstacle-{tag}", mission(obstacles=f"obstacles = [ {obs} ]")

    # Axes at their edges, and a grid larger than the target's per-cell map.
    for tag, axes in [("psi-wraps", "psi = { lo = 0.0, hi = 360.0, n = 24 }"),
                      ("psi-over-360", "psi = { lo = 0.0, hi = 720.0, n = 24 }"),
                      ("psi-one", "psi = { lo = 90.0, hi = 270.0, n = 1 }"),
                      ("psi-negative", "psi = { lo = -270.0, hi = -90.0, n = 20 }"),
                      ("rate-one", "rate = { lo = -3.0, hi = 3.0, n = 1 }"),
                      ("rate-backwards", "rate = { lo = 3.0, hi = -3.0, n = 7 }"),
                      ("n-zero", "psi = { lo = 90.0, hi = 270.0, n = 0 }"),
                      ("n-negative", "psi = { lo = 90.0, hi = 270.0, n = -1 }"),
                      ("n-huge", "psi = { lo = 90.0, hi = 270.0, n = 9223372036854775807 }")]:
        grid = BASE["grid"]
        name = axes.split(" ")[0]
        grid = re.sub(name + r" = \{[^}]*\}", axes, grid)
        yield f"axis-{tag}", mission(grid=grid)
    yield "grid-300x300", mission(
        grid="grid = { x = { lo = -100.0, hi = 100.0, n = 300 }, y = { lo = -100.0, hi = 100.0,"
             " n = 300 }, psi = { lo = 90.0, hi = 270.0, n = 4 }, rate = { lo = -3.0, hi = 3.0,"
             " n = 3 } }")


def main():
    os.makedirs(OUT, exist_ok=True)
    n = 0
    for n, (tag, text) in enumerate(seeds(), 1):
        with open(os.path.join(OUT, f"seed-forms-{n:03d}-{tag}.toml"), "w") as f:
            f.write(text)
    print(f"{n} seeds in {OUT}")


if __name__ == "__main__":
    main()
