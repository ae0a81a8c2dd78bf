"""Drawings of a solved leg (like the paper's Fig. 3d): linkage at two keyframes, foot path, reference."""

from __future__ import annotations

import io
from pathlib import Path

from .fileio import atomic_write
from .leg import Leg

LINK_STYLE = {
    ("a", "b"): "crank", ("b", "c"): "coupler", ("c", "d"): "rocker", ("a", "d"): "ground",
    ("b", "e"): "foot link", ("a", "f"): "input link", ("f", "g"): "spring coupler",
    ("g", "h"): "parallel spring", ("a", "h"): "spring base", ("a", "j"): "series spring",
}
COLOURS = {
    "crank": "tab:blue", "coupler": "tab:orange", "rocker": "tab:green", "ground": "black",
    "foot link": "tab:red", "input link": "tab:purple", "spring coupler": "tab:brown",
    "parallel spring": "tab:pink", "spring base": "tab:gray", "series spring": "tab:olive", "femur": "tab:cyan",
}


def figure(leg: Leg, keyframes=(0, -1)):
    """A matplotlib Figure of the leg (mm); the caller owns it."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 7.5), dpi=120)
    draw(fig.add_subplot(1, 1, 1), leg, keyframes)
    return fig


def draw(ax, leg: Leg, keyframes=(0, -1), title: bool = True, legend: bool = True, point_labels: bool = True):
    """Draw the leg (mm) into matplotlib axes `ax`: links at the keyframes, hip, foot path and reference."""
    mm = 1e3
    for n, k in enumerate(keyframes):
        alpha = 1.0 if n == 0 else 0.45
        for link in leg.links:
            kind = LINK_STYLE[link]
            p, q = leg.points[link[0]][k] * mm, leg.points[link[1]][k] * mm
            ax.plot([p[0], q[0]], [p[1], q[1]], "-", lw=3 if kind != "ground" else 4, color=COLOURS[kind],
                    alpha=alpha, solid_capstyle="round", label=kind if n == 0 else None)
        for name, pts in leg.points.items():
            ax.plot(*(pts[k] * mm), "o", ms=4, color="k", alpha=alpha)
            if n == 0 and point_labels:
                ax.annotate(name, pts[k] * mm, textcoords="offset points", xytext=(4, 4), fontsize=9)
    o = leg.hip * mm
    ax.plot([0, o[0]], [0, o[1]], "--", lw=2, color=COLOURS["femur"], label="femur")
    ax.plot(*o, "s", ms=7, color=COLOURS["femur"])
    ax.annotate("o (hip)", o, textcoords="offset points", xytext=(5, 5), fontsize=9)
    foot = leg.points["e"] * mm
    ref = leg.foot_reference * mm
    ax.plot(ref[:, 0], ref[:, 1], "x:", color="0.3", label="foot reference")
    ax.plot(foot[:, 0], foot[:, 1], ".-", color="tab:red", lw=1, label="foot path")
    d = leg.design
    status = "valid" if leg.valid else "INVALID"
    if title:
        ax.set_title(
            f"l_oe'={d.travel_offset*mm:.0f} mm  l_ee'={d.travel_length*mm:.0f} mm  θ={d.input_range:.2f} rad\n"
            f"k_p={d.parallel_stiffness:.2f}  k_s={d.series_stiffness:.2f} N·m/rad  —  {status}, "
            f"total link length {leg.link_length_cost*mm:.0f} mm", fontsize=10)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm), foot retracts toward +y")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(fontsize=7, loc="lower left", ncol=2)
    return ax


def save_png(leg: Leg, path: str | Path) -> Path:
    fig = figure(leg)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    return atomic_write(path, buf.getvalue())


__all__ = ["figure", "draw", "save_png"]
