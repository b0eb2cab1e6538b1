"""Pictures of a workspace and a plan, in the style of the paper's Fig. 3.

Cells are drawn on their grid coordinates (x = column to the right, y = row
downwards); obstacles are dark, unobservable cells are hatched grey, regions
are filled by role (visit: orange, blue, ... one hue per disjunction; avoid:
yellow; final: green). Each robot's path is a solid line with arrows, its
twin a dashed line of the same colour; a circle marks a start, a star a
final cell, and the intruder's estimate is outlined in the robot's colour.

matplotlib is imported inside the functions (Agg backend, no display
needed), so ``import opaqueplan`` never pulls it in.

Examples
--------
>>> import opaqueplan, tempfile, pathlib
>>> p = opaqueplan.paper_problem()
>>> plan = opaqueplan.solve(p, engine="paper-ilp")
>>> out = pathlib.Path(tempfile.mkdtemp()) / "fig3.png"
>>> save_plot(p, plan, out)
>>> out.stat().st_size > 10_000
True
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import OpaqueplanError, ScenarioError
from .files import write_atomic
from .plan import Plan
from .problem import Problem
from .style import (
    FREE_COLOUR,
    OBSTACLE_COLOUR,
    UNOBS_COLOUR,
    RegionStyle,
    cell_points,
    hex_rgb,
    lane_points,
    region_styles,
    robot_colour,
)
from .style import compress as _compress

FORMATS = (".png", ".svg", ".pdf")


def _pyplot():
    """pyplot on the Agg backend: works without a display, never opens a window."""
    try:
        import matplotlib
    except ImportError:
        raise OpaqueplanError("plotting needs matplotlib: pip install 'opaqueplan[plot]'") from None

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def check_format(path: str | Path, option: str = "--plot", formats: Sequence[str] = FORMATS) -> None:
    """Refuse an output name whose extension we cannot write, or any picture without matplotlib.

    Called before solving, so a long solve never ends in a refusal to draw.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in formats:
        raise ScenarioError(f"{option}: {str(path)!r} must end in {', '.join(formats)}")
    if importlib.util.find_spec("matplotlib") is None or sys.modules.get("matplotlib", False) is None:
        raise OpaqueplanError(f"{option}: drawing needs matplotlib: pip install 'opaqueplan[plot]'")


class Canvas:
    """The drawn workspace: axes plus the mapping from cells to points."""

    def __init__(self, problem: Problem, ax: Any, compact: bool) -> None:
        self.problem = problem
        self.ax = ax
        self.compact = compact  # large map: no grid lines, no cell names
        self.xy = cell_points(problem)

    def point(self, cell: int) -> np.ndarray:
        return self.xy[cell]


def _cell_scale(problem: Problem) -> float:
    """Longest side of the map in cells (sets line widths and marker sizes)."""
    ws = problem.workspace
    if ws.rows is not None and ws.cols is not None:
        return float(max(ws.rows, ws.cols))
    return float(max(4, int(np.sqrt(ws.n_cells)) + 1))


def figure_size(problem: Problem) -> tuple[float, float]:
    """Inches: square-ish for small maps, as wide as 16 in for long maps like the warehouse."""
    ws = problem.workspace
    if ws.rows is None or ws.cols is None:
        return (7.5, 6.0)
    wide = ws.cols / ws.rows > 1.6  # the legend goes below; give the map the room beside it
    width = min(16.0, max(9.0 if wide else 6.5, ws.cols * 0.11 + 3.5))
    height = width * ws.rows / ws.cols
    legend = 1.6 if ws.cols / ws.rows > 1.6 else 0.0
    return (width + (0.0 if legend else 2.4), max(3.5, height + legend + 0.6))


def _draw_cells(cv: Canvas, styles: list[RegionStyle], show_names: bool) -> None:
    """Free cells, obstacles, region fills and unobservable shading, as one image (fast on big maps)."""
    problem, ax = cv.problem, cv.ax
    ws = problem.workspace
    if ws.rows is None or ws.cols is None:
        for a, b in ws.edges:
            pa, pb = cv.point(a), cv.point(b)
            ax.plot([pa[0], pb[0]], [pa[1], pb[1]], color="#999999", lw=0.8, zorder=1)
        colours = [FREE_COLOUR] * ws.n_cells
        for st in styles:
            for c in problem.regions[st.name]:
                colours[c] = st.colour
        for c in problem.observation.unobservable:
            colours[c] = UNOBS_COLOUR
        ax.scatter(cv.xy[:, 0], cv.xy[:, 1], s=260, c=colours, edgecolors="#555555", zorder=2)
        for i, name in enumerate(ws.cells):
            ax.text(*cv.xy[i], name, ha="center", va="center", fontsize=7, zorder=3)
        ax.set_aspect("equal")
        return
    rows, cols = ws.rows, ws.cols
    img = np.empty((rows, cols, 3))
    img[:] = hex_rgb(OBSTACLE_COLOUR)
    free = hex_rgb(FREE_COLOUR)
    for x, y in ws.coords or ():
        img[y, x] = free
    for st in styles:
        rgb = hex_rgb(st.colour)
        for c in problem.regions[st.name]:
            x, y = ws.coords[c]  # type: ignore[index]
            img[y, x] = rgb
    unobs = sorted(problem.observation.unobservable)
    for c in unobs:
        x, y = ws.coords[c]  # type: ignore[index]
        if img[y, x].tolist() == list(free):
            img[y, x] = hex_rgb(UNOBS_COLOUR)
    extent = (-0.5, cols - 0.5, rows - 0.5, -0.5)
    pixels = ws.metadata.get("pixels")
    if pixels is not None and ws.metadata.get("pixels_per_cell", 1) > 1:
        # A ROS map: show its own pixels underneath, cells on top half-transparent.
        k = ws.metadata["pixels_per_cell"]
        h, w = np.shape(pixels)
        bg = np.where(np.asarray(pixels)[..., None], 1.0, 0.55) * np.ones(3)
        top = rows - 0.5 - h / k
        ax.imshow(bg, extent=(-0.5, -0.5 + w / k, top + h / k, top), interpolation="nearest", zorder=0)
        alpha = np.where(img.sum(axis=2) >= 2.99, 0.0, 0.75)
        ax.imshow(np.dstack([img, alpha]), extent=extent, interpolation="nearest", zorder=1)
    else:
        ax.imshow(img, extent=extent, interpolation="nearest", zorder=0)
    if unobs:
        # Hatching marks unobservable cells even where a region colour fills them.
        from matplotlib.patches import Rectangle

        for c in unobs:
            x, y = ws.coords[c]  # type: ignore[index]
            ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, fill=False, hatch="///", edgecolor="#666666",
                                   lw=0, zorder=1.5))
    if not cv.compact:
        ax.set_xticks(range(cols))
        ax.set_yticks(range(rows))
        ax.set_xticks(np.arange(-0.5, cols, 1), minor=True)
        ax.set_yticks(np.arange(-0.5, rows, 1), minor=True)
        ax.grid(which="minor", color="#888888", lw=0.6)
        ax.tick_params(which="minor", length=0)
    if show_names:
        for i, name in enumerate(ws.cells):
            x, y = ws.coords[i]  # type: ignore[index]
            ax.text(x - 0.42, y - 0.42, name, ha="left", va="top", fontsize=8, color="#444444", zorder=2)
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(rows - 0.5, -0.5)
    ax.set_aspect("equal")


def line_sizes(scale: float) -> tuple[float, float]:
    """Line width and marker size (points) for a map whose longest side is ``scale`` cells."""
    return (3.0, 11.0) if scale <= 12 else ((2.0, 8.0) if scale <= 40 else (1.8, 8.0))


def lanes(scale: float) -> tuple[float, float]:
    """Lane offsets (in cells) of robots and twins: wider, relative to the cell, on larger maps
    where a cell is only a few pixels across."""
    return (0.07, 0.18) if scale <= 12 else (0.14, 0.34)


def _draw_path(cv: Canvas, cells: Sequence[int], colour: str, lane: float, dashed: bool, lw: float,
               arrows: bool) -> None:
    from matplotlib.patches import FancyArrowPatch

    centres = np.array([cv.point(c) for c in _compress(cells)])
    if len(centres) < 2:
        return
    pts = lane_points(centres, lane)
    ax = cv.ax
    ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=lw, ls=(0, (3.5, 2)) if dashed else "-",
            solid_capstyle="round", solid_joinstyle="round", zorder=3.5 if dashed else 4, alpha=0.95)
    if not arrows:
        return
    segs = [(a, b) for a, b in zip(pts, pts[1:]) if float(np.hypot(*(b - a))) > 0.5]  # not the U-turn links
    step = max(1, len(segs) // 14)  # at most about a dozen arrow heads per path
    head = 7 + 3.2 * lw
    for a, b in segs[::step]:
        mid = a + 0.5 * (b - a)
        u = (b - a) / (float(np.hypot(*(b - a))) or 1.0)
        ax.add_patch(FancyArrowPatch(mid - 0.02 * u, mid + 0.02 * u, arrowstyle="-|>", color=colour,
                                     mutation_scale=head, lw=0, zorder=5))


def _outline(cv: Canvas, cells: Sequence[int], colour: str, lw: float, offset: float = 0.0) -> None:
    """A rectangle around each cell (a circle on graphs): the intruder's estimate."""
    from matplotlib.patches import Circle, Rectangle

    ws = cv.problem.workspace
    for c in cells:
        x, y = cv.point(c)
        if ws.coords is None or ws.rows is None:
            cv.ax.add_patch(Circle((x, y), 0.6 + offset, fill=False, ec=colour, lw=lw, ls=":", zorder=6))
        else:
            # On a large map a cell is a few pixels: outline a wider square so the estimate stands out.
            d = (1.1 if _cell_scale(cv.problem) > 60 else 0.46) - offset
            cv.ax.add_patch(Rectangle((x - d, y - d), 2 * d, 2 * d, fill=False, ec=colour, lw=lw, ls=(0, (1.5, 1)),
                                      zorder=6))


def draw(problem: Problem, plan: Plan | None, ax: Any, *, title: str | None = None, legend: bool = True,
         names: bool | None = None) -> Canvas:
    """Draw the workspace (and the plan, if given) on matplotlib axes ``ax``."""
    ws = problem.workspace
    scale = _cell_scale(problem)
    compact = scale > 24
    show_names = (scale <= 12) if names is None else names
    cv = Canvas(problem, ax, compact)
    styles = region_styles(problem)
    _draw_cells(cv, styles, show_names and ws.coords is not None)
    lw, marker = line_sizes(scale)
    lane, twin_lane = lanes(scale)
    robots = plan.robots if plan is not None else ()
    index = {r: i for i, r in enumerate(problem.robots)}
    for r in robots:
        j = index[r.name]
        colour = robot_colour(j)
        path = [ws.index[c] for c in r.path]
        _draw_path(cv, path, colour, lane, False, lw, True)
        if r.twin is not None:
            tpath = [ws.index[c] for c in r.twin.path]
            _draw_path(cv, tpath, colour, twin_lane, True, lw * 0.85, True)
            if plan is not None and plan.hide == "initial":
                p0 = cv.point(tpath[0])
                ax.plot(*p0, marker="o", ms=marker * 0.8, mfc="white", mec=colour, mew=2, zorder=7)
            else:
                p1 = cv.point(tpath[-1])
                ax.plot(*p1, marker="*", ms=marker * 1.3, mfc="white", mec=colour, mew=1.5, zorder=7)
        if r.intruder_estimate:
            _outline(cv, [ws.index[c] for c in r.intruder_estimate], colour, max(1.2, lw * 0.7),
                     offset=0.05 * (j % 3))
        ax.plot(*cv.point(path[0]), marker="o", ms=marker, mfc=colour, mec="white", mew=1.5, zorder=8)
        ax.plot(*cv.point(path[-1]), marker="*", ms=marker * 1.45, mfc=colour, mec="white", mew=1.0, zorder=8)
        if not compact:
            x, y = cv.point(path[0])
            ax.annotate(r.name, (x, y), xytext=(6, 6), textcoords="offset points", fontsize=10,
                        color=colour, weight="bold", zorder=9)
    if robots == () and ws.coords is not None:
        for j, s in enumerate(problem.starts):
            ax.plot(*cv.point(s), marker="o", ms=marker, mfc=robot_colour(j), mec="white", mew=1.5, zorder=8)
    if ws.coords is not None and ws.rows is not None:
        geometry = ws.metadata.get("geometry")
        unit = f" of {geometry.cell_size:g} m cells" if geometry is not None else ""
        ax.set_xlabel(f"x (column{unit})")
        ax.set_ylabel("y (row)")
    else:
        ax.set_axis_off()
    if title is not None:
        ax.set_title(title, fontsize=11)
    if legend:
        _legend(cv, styles, plan, marker)
    return cv


def _map_handles(problem: Problem, styles: list[RegionStyle]) -> list[Any]:
    from matplotlib.patches import Patch

    handles: list[Any] = []
    role_text = {"visit": "visit", "avoid": "avoid", "final": "final", "other": "region"}
    for st in styles:
        cells = problem.regions[st.name]
        names = [problem.workspace.cells[c] for c in sorted(cells)]
        what = ", ".join(names) if len(names) <= 3 else f"{len(names)} cells"
        handles.append(Patch(fc=st.colour, ec="#555555", label=f"{st.name}: {role_text[st.role]} ({what})"))
    if problem.observation.unobservable:
        handles.append(Patch(fc=UNOBS_COLOUR, ec="#666666", hatch="///", label="unobservable"))
    if problem.workspace.rows is not None:
        handles.append(Patch(fc=OBSTACLE_COLOUR, ec=OBSTACLE_COLOUR, label="obstacle"))
    return handles


def _plan_handles(problem: Problem, plan: Plan | None, markers: bool = True) -> list[Any]:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles: list[Any] = []
    index = {r: i for i, r in enumerate(problem.robots)}
    for r in plan.robots if plan is not None else ():
        c = robot_colour(index[r.name])
        handles.append(Line2D([], [], color=c, lw=2.5, label=f"{r.name} path ({len(r.firings)} moves)"))
        if r.twin is not None:
            handles.append(Line2D([], [], color=c, lw=2.2, ls=(0, (3.5, 2)), label=f"{r.name} twin"))
        if r.intruder_estimate:
            what = "final" if plan.hide == "final" else "start"
            est = r.intruder_estimate
            shown = ", ".join(est) if len(est) <= 4 else f"{len(est)} cells"
            handles.append(Patch(fc="none", ec=c, ls=":", lw=1.8, label=f"intruder's {what} estimate of {r.name}: "
                                 f"{{{shown}}}"))
    if not markers:
        return handles
    handles.append(Line2D([], [], ls="", marker="o", ms=8, mfc="#777777", mec="white", label="start"))
    handles.append(Line2D([], [], ls="", marker="*", ms=11, mfc="#777777", mec="white", label="final"))
    if plan is not None and any(r.twin is not None for r in plan.robots):
        what = "twin start" if plan.hide == "initial" else "twin final"
        mk = "o" if plan.hide == "initial" else "*"
        handles.append(Line2D([], [], ls="", marker=mk, ms=10, mfc="white", mec="#777777", mew=1.5, label=what))
    return handles


def _legend(cv: Canvas, styles: list[RegionStyle], plan: Plan | None, marker: float) -> None:
    problem, ax = cv.problem, cv.ax
    handles = _map_handles(problem, styles) + _plan_handles(problem, plan)
    ws = problem.workspace
    wide = ws.rows is not None and ws.cols is not None and ws.cols / ws.rows > 1.6
    if wide:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=min(4, len(handles)),
                  fontsize=8, frameon=False)
    else:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)


def _save_figure(plt: Any, fig: Any, path: Path, dpi: int, **savefig: Any) -> None:
    """Write ``fig`` atomically in the format of ``path``'s suffix (PNGs palette-shrunk), then close it."""

    def write(tmp: Path) -> None:
        fig.savefig(tmp, dpi=dpi, format=path.suffix[1:].lower(), **savefig)
        if path.suffix.lower() == ".png":
            _shrink_png(tmp)

    try:
        write_atomic(path, write)
    finally:
        plt.close(fig)


def save_panels(panels: Sequence[tuple[Problem, Plan, str]], path: str | Path, *, dpi: int = 100) -> None:
    """Several plans on the same workspace side by side, like the paper's Fig. 3 (a), (b), (c).

    ``panels`` holds ``(problem, plan, title)``; each panel gets its robots'
    legend below it, and the regions are listed once, at the bottom.
    """
    path = Path(path)
    check_format(path)
    plt = _pyplot()
    n = len(panels)
    w, h = figure_size(panels[0][0])
    fig, axes = plt.subplots(1, n, figsize=(0.62 * w * n, 0.8 * h + 2.0), dpi=dpi, layout="constrained",
                             squeeze=False)
    for ax, (problem, plan, title) in zip(axes[0], panels):
        draw(problem, plan, ax, title=title, legend=False)
        ax.legend(handles=_plan_handles(problem, plan, markers=False), loc="upper center",
                  bbox_to_anchor=(0.5, -0.1), fontsize=8, frameon=False)
    problem, plan = panels[-1][0], panels[-1][1]
    handles = _map_handles(problem, region_styles(problem)) + _plan_handles(problem, plan)[-3:]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(5, len(handles)), fontsize=8, frameon=False)
    _save_figure(plt, fig, path, dpi)


def plot_title(problem: Problem, plan: Plan | None) -> str:
    ws = problem.workspace
    size = f"{ws.cols}x{ws.rows} map, {ws.n_cells} cells" if ws.rows is not None else f"{ws.n_cells} cells"
    if plan is None:
        return f"{problem.name} ({size})"
    secret = ", ".join(problem.secret) or "none"
    return f"{problem.name}: {size}, h = {plan.horizon}, cost {plan.cost:g}, secret: {secret}"


def plot_plan(problem: Problem, plan: Plan | None = None, *, title: str | None = None) -> Any:
    """A matplotlib Figure of the workspace and (optionally) the plan."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=figure_size(problem), dpi=100)
    draw(problem, plan, ax, title=plot_title(problem, plan) if title is None else title)
    fig.tight_layout()
    return fig


def save_plot(problem: Problem, plan: Plan | None, path: str | Path, *, title: str | None = None,
              dpi: int = 100) -> None:
    """Write the picture to ``path`` (.png, .svg or .pdf) without a display."""
    path = Path(path)
    check_format(path)
    plt = _pyplot()
    fig = plot_plan(problem, plan, title=title)
    _save_figure(plt, fig, path, dpi, bbox_inches="tight")


def _shrink_png(path: Path) -> None:
    """Re-save a PNG with a 128-colour palette: a third of the size, no visible change for flat plots."""
    try:
        from PIL import Image
    except ImportError:  # pillow is optional for plots; the full-colour PNG is fine too
        return
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    small.save(path, format="PNG", optimize=True)


