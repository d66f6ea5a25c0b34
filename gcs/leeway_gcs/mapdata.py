"""The map document `leeway policy map POLICY --mission M` writes (src/cli/gcs_map.rs): the
grid, terrain lattice, designated wind, destination, starts, obstacles and each action's
displacement from each state's cell centre. leeway itself computes all of it; this module
only reads it and answers questions on plain data (heights, cells, predicted end cells).

Chosen over a Python copy of the terrain and displacement models so that the ground station
can never disagree with the planner about the terrain or a prediction's model.
"""
import json
import math
import os
import subprocess


class MapDataError(Exception):
    pass


class Axis:
    def __init__(self, d):
        self.lo, self.hi, self.n = float(d["lo"]), float(d["hi"]), int(d["n"])
        self.width = (self.hi - self.lo) / self.n

    def index_of(self, v):
        """The cell holding v, or None outside [lo, hi)."""
        if not (v >= self.lo and v < self.hi):
            return None
        return min(int((v - self.lo) / self.width), self.n - 1)

    def clamped(self, v):
        i = int(math.floor((v - self.lo) / self.width))
        return max(0, min(self.n - 1, i))

    def centre(self, i):
        return self.lo + (i + 0.5) * self.width

    def cell_lo(self, i):
        return self.lo + i * self.width


def _catmull_rom(p0, p1, p2, p3, t):
    return p1 + 0.5 * t * (p2 - p0 + t * (2 * p0 - 5 * p1 + 4 * p2 - p3 + t * (3 * (p1 - p2) + p3 - p0)))


class MapData:
    def __init__(self, doc):
        if doc.get("format") != "leeway-map" or doc.get("version") != 1:
            raise MapDataError(
                "not a leeway map document (format %r, version %r): expected "
                "format 'leeway-map', version 1 (written by `leeway policy map`)"
                % (doc.get("format"), doc.get("version"))
            )
        g = doc["grid"]
        self.x, self.y, self.psi, self.rate = (Axis(g[k]) for k in ("x", "y", "psi", "rate"))
        self.name = doc["mission"]
        self.period_s = float(doc["period_s"])
        self.destination = tuple(doc["destination"])
        self.goal_cell = tuple(doc["goal_cell"])
        self.starts = doc["starts"]
        self.obstacles = doc["obstacles"]
        self.blocked = doc["blocked"]
        self.wind = doc["wind"]
        self.wind_rule = doc.get("wind_rule")
        #: The mission's [site] ({"lat_deg", "lon_deg"}), or None: with one, positions are
        #: about its anchor and heights above sea level, as leeway flies them.
        self.site = doc.get("site")
        t = doc["terrain"]
        self.tx, self.ty = Axis(t["x"]), Axis(t["y"])
        self.tz = t["z"]
        if len(self.tz) != self.tx.n * self.ty.n:
            raise MapDataError("terrain.z has %d values, expected %d" % (len(self.tz), self.tx.n * self.ty.n))
        self.actions = doc["displacement"]["actions"]
        self.dxy = doc["displacement"]["dxy"]

    # Terrain lattice: n points from lo to hi inclusive.
    def _lattice_step(self, a):
        return (a.hi - a.lo) / (a.n - 1)

    def height(self, x, y):
        """Ground height at (x, y): Catmull-Rom (bicubic) in the lattice, edge values held
        outside. On the paper mission's 0.5 m lattice it is within 1 cm of leeway's terrain
        model (bilinear would be 5 cm off on the steep hill)."""
        tx, ty, z = self.tx, self.ty, self.tz
        sx, sy = self._lattice_step(tx), self._lattice_step(ty)
        u = min(max((x - tx.lo) / sx, 0.0), tx.n - 1.0)
        v = min(max((y - ty.lo) / sy, 0.0), ty.n - 1.0)
        i, j = min(int(u), tx.n - 2), min(int(v), ty.n - 2)
        fu, fv = u - i, v - j
        nx, ny = tx.n, ty.n

        def at(a, b):
            return z[max(0, min(nx - 1, a)) * ny + max(0, min(ny - 1, b))]

        rows = [_catmull_rom(at(a, j - 1), at(a, j), at(a, j + 1), at(a, j + 2), fv)
                for a in (i - 1, i, i + 1, i + 2)]
        return _catmull_rom(rows[0], rows[1], rows[2], rows[3], fu)

    def lattice(self, at_most=241):
        """(xs, ys, Z) with Z[i][j] the height at (xs[i], ys[j]), every k-th sample so that
        no axis has more than `at_most` (enough to draw; heights use the whole lattice)."""
        sx, sy = self._lattice_step(self.tx), self._lattice_step(self.ty)
        ny = self.ty.n
        ki = max(1, -(-(self.tx.n - 1) // (at_most - 1)))
        kj = max(1, -(-(ny - 1) // (at_most - 1)))
        ii, jj = range(0, self.tx.n, ki), range(0, ny, kj)
        xs = [self.tx.lo + i * sx for i in ii]
        ys = [self.ty.lo + j * sy for j in jj]
        z = [[self.tz[i * ny + j] for j in jj] for i in ii]
        return xs, ys, z

    def xy_index(self, ix, iy):
        return ix * self.y.n + iy

    def state_index(self, c):
        return ((c[0] * self.y.n + c[1]) * self.psi.n + c[2]) * self.rate.n + c[3]

    def cell_of(self, x, y):
        """The x-y cell (ix, iy) holding a point, None outside the grid: a destination's goal
        cell, as the planner places it."""
        ix, iy = self.x.index_of(x), self.y.index_of(y)
        return None if ix is None or iy is None else (ix, iy)

    def in_goal(self, x, y, goal_cell=None):
        """Whether (x, y) is in the goal cell: `goal_cell`, or the mission's."""
        goal = self.goal_cell if goal_cell is None else goal_cell
        return (self.x.index_of(x), self.y.index_of(y)) == goal

    def classify_xy(self, x, y, goal_cell=None):
        """'out', 'goal', 'obstacle' or the x-y cell (ix, iy) of a point; the goal is
        `goal_cell` (a replanned destination's), else the mission's."""
        ix, iy = self.x.index_of(x), self.y.index_of(y)
        if ix is None or iy is None:
            return "out"
        if (ix, iy) == (self.goal_cell if goal_cell is None else goal_cell):
            return "goal"
        if self.blocked[self.xy_index(ix, iy)]:
            return "obstacle"
        return (ix, iy)

    def predicted_end(self, cell, action, df, at_xy, goal_cell=None):
        """Where the action is predicted to end: the point `at_xy` (the measured position)
        plus the action's displacement from the cell's centre with the designated wind plus
        `df T` (eqs. 15-16), and its x-y class. The daemon integrates the displacement from
        the measured point itself, so this can differ from its s'_e near a cell edge."""
        try:
            k = self.actions.index(int(round(action)))
            row = self.dxy[self.state_index([int(round(c)) for c in cell])]
        except (ValueError, IndexError):
            return None
        dx, dy = row[2 * k], row[2 * k + 1]
        px = at_xy[0] + dx + df[0] * self.period_s
        py = at_xy[1] + dy + df[1] * self.period_s
        return (px, py), self.classify_xy(px, py, goal_cell)

    def class_point(self, cls, fallback, goal_cell=None):
        """A point for a predicted class: the centre of an (ix, iy) cell or of the goal cell
        (`goal_cell`, else the mission's), else `fallback` (an exit or an obstacle has no cell
        of its own)."""
        if cls == "goal":
            cls = self.goal_cell if goal_cell is None else goal_cell
        if isinstance(cls, tuple):
            return (self.x.centre(cls[0]), self.y.centre(cls[1]))
        return fallback


def load(path):
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except OSError as e:
        raise MapDataError("cannot read map document %s: %s" % (path, e)) from e
    except ValueError as e:
        raise MapDataError("map document %s is not JSON: %s" % (path, e)) from e
    try:
        return MapData(doc)
    except (KeyError, TypeError) as e:
        raise MapDataError("map document %s: missing or bad field %s" % (path, e)) from e


def leeway_binary():
    """The `leeway` binary: $LEEWAY_BIN, else `leeway` on PATH."""
    return os.environ.get("LEEWAY_BIN", "leeway")


def export(mission, policy, out_path, leeway=None, timeout=120):
    """Run `leeway policy map POLICY --mission MISSION -o OUT` and load the result."""
    cmd = [leeway or leeway_binary(), "policy", "map", policy, "--mission", mission, "-o", out_path]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise MapDataError("cannot run %s: %s (set LEEWAY_BIN or --leeway)" % (cmd[0], e)) from e
    if r.returncode != 0:
        raise MapDataError("`%s` failed (exit %d): %s" % (" ".join(cmd), r.returncode, r.stderr.strip()))
    return load(out_path)
