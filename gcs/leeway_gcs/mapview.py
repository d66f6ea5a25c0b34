"""The live map (matplotlib), drawn as leeway's own figures are (src/plot/map.rs, wind.rs,
trajectory.rs, colour.rs): north (x) up and east (y) right, the pale hypsometric terrain
shading with contours every "nice" step (every fifth heavier), calm cells shaded blue with a
ring, the designated wind as dark-blue arrows (the longest 80 % of a cell), obstacles hatched
dark, the destination as a red target, the starts as labelled black triangles; on top, the
track so far (the first track colour, a ring at its start), the vehicle now, and the active
action's predicted end point and cell.

The background is drawn once; `update(state)` moves only the flight's artists, so a frame
costs one render. Headless by default (Agg); `window=True` uses an interactive backend.
"""
import math
import os
import tempfile

import matplotlib

TRACK = (31 / 255, 119 / 255, 180 / 255)
PREDICTED = (255 / 255, 127 / 255, 14 / 255)
CALM = (40 / 255, 110 / 255, 220 / 255)
ARROW = (10 / 255, 40 / 255, 120 / 255)
CONTOUR = (120 / 255, 80 / 255, 40 / 255, 0.75)
RED = (200 / 255, 20 / 255, 20 / 255)
OBSTACLE = (60 / 255, 60 / 255, 60 / 255, 0.55)
#: The opacity of a destination a replan replaced.
OLD_ALPHA = 0.3
TERRAIN_STOPS = [(214, 234, 200), (236, 236, 196), (232, 214, 170), (214, 186, 150), (196, 170, 150)]


def nice_step(span, n):
    """A 1, 2 or 5 times a power of ten step giving about n intervals (colour.rs nice_step)."""
    if not (math.isfinite(span) and span > 0):
        return 1.0
    raw = span / n
    p = 10 ** math.floor(math.log10(raw))
    m = raw / p
    k = 1.0 if m < 1.5 else 2.0 if m < 3.5 else 5.0 if m < 7.5 else 10.0
    return k * p


class MapView:
    def __init__(self, mapdata, window=False):
        if not window:
            matplotlib.use("Agg", force=True)
        import matplotlib.pyplot as plt
        from matplotlib.colors import LinearSegmentedColormap

        self.plt = plt
        self.m = m = mapdata
        w_in = 9.9
        aspect = min(max((m.x.hi - m.x.lo) / (m.y.hi - m.y.lo), 0.3), 1.6)
        self.fig, self.ax = plt.subplots(figsize=(w_in, 7.6 * aspect + 1.2), dpi=100)
        ax = self.ax
        xs, ys, z = m.lattice()
        flat = [v for row in z for v in row]
        lo, hi = min(flat), max(flat)
        cmap = LinearSegmentedColormap.from_list(
            "leeway-terrain", [tuple(c / 255 for c in s) for s in TERRAIN_STOPS]
        )
        mesh = ax.imshow(z, origin="lower", extent=(ys[0], ys[-1], xs[0], xs[-1]), cmap=cmap,
                         vmin=lo, vmax=hi if hi > lo else lo + 1, interpolation="bilinear",
                         aspect="auto", zorder=0)
        # Calm cells and the wind arrows.
        wx, wy = m.x.width, m.y.width
        fmax = max((math.hypot(*f) for f in m.wind), default=0.0)
        calm = 0
        from matplotlib.patches import Polygon, Rectangle

        from matplotlib.collections import PatchCollection

        ax_arrows = ([], [], [], [])
        calm_rects, rings = [], ([], [])
        for ix in range(m.x.n):
            for iy in range(m.y.n):
                f = m.wind[m.xy_index(ix, iy)]
                cx, cy = m.x.centre(ix), m.y.centre(iy)
                if f[0] == 0 and f[1] == 0:
                    calm += 1
                    calm_rects.append(Rectangle((m.y.cell_lo(iy), m.x.cell_lo(ix)), wy, wx))
                    rings[0].append(cy)
                    rings[1].append(cx)
                elif fmax > 0:
                    s = 0.8 * min(wx, wy) / fmax
                    dx, dy = f[0] * s, f[1] * s
                    ax_arrows[0].append(cy - dy / 2)
                    ax_arrows[1].append(cx - dx / 2)
                    ax_arrows[2].append(dy)
                    ax_arrows[3].append(dx)
        ax.add_collection(PatchCollection(calm_rects, facecolor=CALM + (0.28,), edgecolor="none",
                                          zorder=1))
        ax.plot(rings[0], rings[1], "o", mfc="none", mec=CALM, ms=5, mew=1.5, zorder=3)
        if ax_arrows[0]:
            ax.quiver(*ax_arrows, angles="xy", scale_units="xy", scale=1, color=ARROW,
                      width=0.0025, headwidth=4, headlength=4, zorder=4)
        # Contours.
        step = nice_step(hi - lo, 10.0)
        if hi > lo:
            first, last = math.ceil(lo / step), math.floor(hi / step)
            levels = [k * step for k in range(first, last + 1)]
            widths = [2.0 if k % 5 == 0 else 1.0 for k in range(first, last + 1)]
            if levels:
                ax.contour(ys, xs, z, levels=levels, colors=[CONTOUR], linewidths=widths, zorder=2)
        # Faint cell lines.
        gx, gy = [], []
        for i in range(1, m.x.n):
            gx += [m.y.lo, m.y.hi, float("nan")]
            gy += [m.x.cell_lo(i)] * 2 + [float("nan")]
        for j in range(1, m.y.n):
            gx += [m.y.cell_lo(j)] * 2 + [float("nan")]
            gy += [m.x.lo, m.x.hi, float("nan")]
        ax.plot(gx, gy, color=(0, 0, 0, 0.12), lw=0.8, zorder=2)
        for o in m.obstacles:
            ax.add_patch(Polygon([(p[1], p[0]) for p in o], closed=True, facecolor=OBSTACLE,
                                 edgecolor="black", lw=2, zorder=3))
        d = m.destination
        (self.dest_ring,) = ax.plot([d[1]], [d[0]], "o", mfc="none", mec=RED, ms=18, mew=3,
                                    zorder=6, label="destination")
        (self.dest_dot,) = ax.plot([d[1]], [d[0]], "o", color=RED, ms=5, zorder=6)
        # Destinations a replan replaced: the same target, faded.
        (self.old_dest,) = ax.plot([], [], "o", mfc="none", mec=RED + (OLD_ALPHA,), ms=18, mew=3,
                                   zorder=5)
        self.goal_cell = Rectangle((m.y.cell_lo(m.goal_cell[1]), m.x.cell_lo(m.goal_cell[0])),
                                   wy, wx, fill=False, edgecolor=RED, lw=1.5, ls=":", zorder=5)
        ax.add_patch(self.goal_cell)
        for s0 in m.starts:
            ax.plot([s0["y"]], [s0["x"]], "^", color="black", ms=9, zorder=6)
            ax.annotate(s0["name"], (s0["y"], s0["x"]), xytext=(7, 5), textcoords="offset points",
                        fontsize=11, zorder=6)
        # The flight.
        (self.track,) = ax.plot([], [], "-", color=TRACK, lw=3, zorder=7, label="track")
        (self.first,) = ax.plot([], [], "o", mfc="none", mec=TRACK, ms=11, mew=2, zorder=7)
        (self.now,) = ax.plot([], [], "x", color=TRACK, ms=12, mew=3, zorder=8)
        (self.pred_line,) = ax.plot([], [], "--", color=PREDICTED, lw=2, zorder=7)
        (self.pred,) = ax.plot([], [], "D", color=PREDICTED, ms=8, zorder=8,
                               label="predicted end of the action")
        self.pred_cell = Rectangle((0, 0), wy, wx, fill=False, edgecolor=PREDICTED, lw=2.5,
                                   visible=False, zorder=7)
        ax.add_patch(self.pred_cell)
        ax.set_xlim(m.y.lo, m.y.hi)
        ax.set_ylim(m.x.lo, m.x.hi)
        ax.set_aspect("equal")
        ax.set_xlabel("y, east [m]")
        ax.set_ylabel("x, north [m]")
        self.title_base = "%s: live, %d of %d cells calm" % (m.name, calm, m.x.n * m.y.n)
        ax.set_title(self.title_base)
        ax.legend(loc="upper right", framealpha=0.75, edgecolor="black", fontsize=9)
        bar = self.fig.colorbar(mesh, ax=ax, fraction=0.046, pad=0.03)
        bar.set_label("ground [m]")
        self.fig.tight_layout()

    def update(self, state):
        """Move the flight's artists to `state`."""
        pts = state.track
        ys = [p[2] for p in pts]
        xs = [p[1] for p in pts]
        self.track.set_data(ys, xs)
        self.first.set_data(ys[:1], xs[:1])
        if state.position is not None:
            self.now.set_data([state.position[1]], [state.position[0]])
        dests = state.destinations()
        if dests:
            (gx, gy), old = dests[-1], dests[:-1]
            self.dest_ring.set_data([gy], [gx])
            self.dest_dot.set_data([gy], [gx])
            self.old_dest.set_data([p[1] for p in old], [p[0] for p in old])
            cell = state.goal_cell()
            if cell is not None:
                self.goal_cell.set_xy((self.m.y.cell_lo(cell[1]), self.m.x.cell_lo(cell[0])))
        d = state.last_decision
        if d is not None and d.predicted is not None:
            (px, py), cls = d.predicted
            ax0 = d.at_xy
            self.pred_line.set_data([ax0[1], py], [ax0[0], px])
            self.pred.set_data([py], [px])
            if isinstance(cls, tuple):
                m = self.m
                self.pred_cell.set_xy((m.y.cell_lo(cls[1]), m.x.cell_lo(cls[0])))
                self.pred_cell.set_visible(True)
            else:
                self.pred_cell.set_visible(False)
        title = self.title_base
        if state.phase_text:
            title = "%s: %s, %d decisions" % (self.m.name, state.phase_text, len(state.decisions))
        self.ax.set_title(title)

    def save(self, path):
        """Write the current frame to `path` (PNG) atomically."""
        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".map-", suffix=".png", dir=d)
        os.close(fd)
        try:
            self.fig.savefig(tmp, format="png")
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    def show(self):
        """Redraw an interactive window (window=True)."""
        self.fig.canvas.draw_idle()
        self.plt.pause(0.001)
