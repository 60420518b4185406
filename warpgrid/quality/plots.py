"""Pictures of a grid: what a run made, at a glance.

- :func:`plot_grid`: the grid over the surface (a 3D view and a top view), rods coloured by their
  length error (l - R) / R, boundary rods drawn dark;
- :func:`plot_rod_lengths`: the rod length distribution with the rods within each tolerance mu
  in green, as the paper's Figs. 7-10, 14, 18 and 19.

matplotlib is an optional extra (``pip install warpgrid[plot]``), imported inside the functions;
without it they raise ImportError naming the extra.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import checks
from ..grid import rod_lengths
from .figures import within_tolerance
from .metrics import INTERIOR_MARGIN
from .schedule import rod_types

__all__ = ["PLOT_EXTRA", "plot_grid", "plot_rod_lengths"]

PLOT_EXTRA = "pip install warpgrid[plot]"

_LEVELS = 65  # colour levels of the rods (odd: one is exactly 0)
_BACKDROP_FACES = 20_000  # surface triangles drawn at most (more are clustered down)
_GREEN, _GREY, _DARK = "#2e9d4f", "#b9bec5", "#1d232b"
_SEAM = "#f2c46d"  # the seam faces, where the growth met itself: amber under the rods
_CUT = "#a06cc0"  # rods cut at the boundary: apart from the error scale, which the interior sets
_CUT_GROUP, _FLAGGED_GROUP = _LEVELS, _LEVELS + 1  # draw groups past the colour levels
_DEPTH_SLICES = 12  # the 3D view is drawn far to near in this many slices (hidden lines)
_MIN_LIMIT = 0.001  # the colour scale spans at least +-0.1 %
_BIN_WIDTH = 0.001  # rod length histogram bins [m]
_TYPE_COLOUR = "#2f6db5"  # the rod types' marks: blue, apart from the green and grey of the bars
# Diverging colours of (l - R) / R, centred on 0: short rods blue, long rods red, rods on target a
# dark neutral grey (not white: they must stand out against the light grey surface).
_ERROR_COLOURS = ("#08306b", "#2f6db5", "#5b5f66", "#d2492f", "#7f0a12")


def _pyplot():
    """matplotlib's pyplot on the Agg backend (files only), or ImportError naming the extra."""
    try:
        import matplotlib
    except ImportError as err:
        raise ImportError(f"warpgrid.report needs matplotlib: {PLOT_EXTRA}") from err
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ---- the grid over the surface -----------------------------------------------------------------


@dataclass
class _RodView:
    """What both panels of :func:`plot_grid` draw: the rods by colour level, the box, the surface."""

    segments: np.ndarray  # (E, 2, 3) rod end points [m]
    flagged: np.ndarray  # (E,) bool boundary rods
    cut: np.ndarray  # (E,) bool rods cut at the boundary (touching a node the trimming made), not flagged
    level: np.ndarray  # (E,) colour level of every rod; -1 for flagged and cut rods
    cmap: object
    width: float  # rod line width [pt]
    backdrop: tuple | None  # (vertices, faces) of the surface drawn, or None
    points: np.ndarray  # the nodes and the backdrop's vertices: what the box holds
    lo: np.ndarray
    hi: np.ndarray
    seams: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 3)))  # (S, 3, 3) seam triangles [m]
    cut_range: tuple | None = None  # (min, max) (l - R) / R of the cut rods

    def colour(self, level: int):
        return self.cmap(level / (_LEVELS - 1))

    def groups(self) -> np.ndarray:
        """(E,) what each rod is drawn as: its colour level, or _CUT_GROUP, or _FLAGGED_GROUP."""
        return np.where(self.flagged, _FLAGGED_GROUP, np.where(self.cut, _CUT_GROUP, self.level))

    def style(self, group: int) -> tuple[str, float]:
        """(colour, line width) of a group of rods."""
        if group == _FLAGGED_GROUP:
            return _DARK, 2.0 * self.width
        if group == _CUT_GROUP:
            return _CUT, self.width
        return self.colour(group), self.width


def plot_grid(grid, surface, path, *, R=None, title=None, dpi: int = 130) -> Path:
    """Draw the grid over the surface and save a PNG.

    Two panels: a 3D view (elevation 28, azimuth -60 degrees, equal aspect) with the surface as a
    light grey shaded mesh, and a top view (xy) with the surface in light grey. Rods are line
    segments coloured by their relative length error (l - target) / target on a diverging
    colour map centred on 0: short rods blue, long rods red, rods on target dark grey, so every
    rod stands out on the light surface (the scale is symmetric, set by the 99th percentile of
    the interior rods' |error|, at least 0.1 %: rods with both nodes at least R from the surface's
    boundary, as :func:`warpgrid.evaluate`'s interior; rods nearer the boundary beyond the scale
    take its end colours). Rods flagged in ``grid.boundary_rods`` are drawn thicker in near-black,
    rods cut at the boundary (touching a node the trimming made) purple, each with its count in
    the legend. The 3D view is drawn far to near in depth slices, so the near surface hides the
    rods behind it. Rods are drawn as one NaN-broken line per colour level (65 levels) and slice,
    so 100k rods render in a few seconds.

    Parameters
    ----------
    grid : Grid
        Nodes (N, 3) [m], rods (E, 2), optionally ``rod_rest`` (E,) [m] and ``boundary_rods``.
    surface : Surface or None
        Drawn under the grid (world coordinates); None draws the grid alone.
    path : str or Path
        The PNG to write (folders are made).
    R : float, keyword-only, optional
        Target rod length [m] for every rod; default ``grid.rod_rest`` (else ``grid.R``).
    title : str, keyword-only, optional
        Figure title; default the grid's repr.
    dpi : int, keyword-only
        Resolution of the PNG (the figure is 14 x 6.4 inches).

    Returns
    -------
    Path
        The PNG written, ``path``.

    Raises
    ------
    ImportError
        Without matplotlib (``pip install warpgrid[plot]``).
    """
    plt = _pyplot()
    from matplotlib.colors import LinearSegmentedColormap, Normalize

    path = Path(path)
    nodes, rods, target, flagged = _rod_data(grid, R, "plot_grid")
    error = (rod_lengths(nodes, rods) - target) / target
    cut, interior = _rod_classes(grid, surface, nodes, rods, target, flagged)
    limit = _colour_limit(error[interior])
    norm = Normalize(-limit, limit)
    level = np.clip(np.rint(norm(error) * (_LEVELS - 1)), 0, _LEVELS - 1).astype(np.int64)
    segments = nodes[rods]
    backdrop = _backdrop(surface)
    points = nodes if backdrop is None else np.concatenate([nodes, backdrop[0]])
    lo, hi = (points.min(axis=0), points.max(axis=0)) if len(points) else (np.zeros(3), np.ones(3))
    # a flat grid keeps a sliver of height (4 % of its size) so its 3D box and z axis stay readable
    sliver = 0.02 * max(float(np.max(hi - lo)), 1e-6)
    lo, hi = np.minimum(lo, 0.5 * (lo + hi) - sliver), np.maximum(hi, 0.5 * (lo + hi) + sliver)
    view = _RodView(
        segments=segments, flagged=flagged, cut=cut, level=np.where(~flagged & ~cut, level, -1),
        cmap=LinearSegmentedColormap.from_list("warpgrid_rod_error", _ERROR_COLOURS),
        width=float(np.clip(1.6 * math.sqrt(2000.0 / max(len(rods), 1)), 0.15, 1.6)),
        backdrop=backdrop, points=points, lo=lo, hi=hi, seams=_seam_triangles(grid, nodes),
    )
    view.cut_range = (float(error[cut].min()), float(error[cut].max())) if cut.any() else None

    fig = plt.figure(figsize=(14.0, 6.4))
    ax3 = fig.add_axes((0.0, 0.02, 0.49, 0.84), projection="3d", computed_zorder=False)
    ax2 = fig.add_axes((0.565, 0.08, 0.325, 0.78))
    cax = fig.add_axes((0.91, 0.12, 0.012, 0.72))
    _draw_3d(ax3, view)
    fig.text(0.245, 0.885, "3D view", ha="center", fontsize=11)
    _draw_top(ax2, view)
    fig.text(0.7275, 0.885, "top view", ha="center", fontsize=11)

    mappable = plt.cm.ScalarMappable(norm=norm, cmap=view.cmap)
    extend = "both" if len(error) and np.abs(error[interior]).max(initial=0.0) > limit else "neither"
    bar = fig.colorbar(mappable, cax=cax, extend=extend)
    bar.set_label("(l - R) / R, interior rods", fontsize=10)
    bar.ax.yaxis.set_major_formatter(_percent_formatter())
    bar.ax.tick_params(labelsize=8)

    fig.suptitle(title or _default_title(grid, surface), fontsize=12)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, facecolor="white")
    plt.close(fig)
    return path


def _seam_triangles(grid, nodes: np.ndarray) -> np.ndarray:
    """(S, 3, 3) corners of the grid's seam faces (where its growth met itself) [m]."""
    seams = np.asarray(getattr(grid, "seam_faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    return nodes[seams] if len(seams) else np.zeros((0, 3, 3))


def _draw_3d(ax3, view: _RodView) -> None:
    """The 3D panel, drawn far to near in depth slices (a painter's algorithm: matplotlib draws
    each artist at one depth), so the near surface hides the rods behind it and near rods lie
    over far ones; in each slice the shaded surface, then its rods, boundary rods thicker."""
    from matplotlib.ticker import FormatStrFormatter, MaxNLocator
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    elev, azim = 28.0, -60.0
    eye = np.array([math.cos(math.radians(elev)) * math.cos(math.radians(azim)),
                    math.cos(math.radians(elev)) * math.sin(math.radians(azim)), math.sin(math.radians(elev))])
    light = np.array([-0.4, -0.5, 1.0]) / np.linalg.norm([-0.4, -0.5, 1.0])
    rod_depth = view.segments.mean(axis=1) @ eye if len(view.segments) else np.zeros(0)
    tri = view.backdrop[0][view.backdrop[1]] if view.backdrop is not None else np.zeros((0, 3, 3))
    tri_depth = tri.mean(axis=1) @ eye
    depth = np.concatenate([rod_depth, tri_depth])
    edges = np.linspace(depth.min(), depth.max(), _DEPTH_SLICES + 1) if len(depth) else np.zeros(2)
    rod_slice = np.clip(np.searchsorted(edges, rod_depth, side="right") - 1, 0, _DEPTH_SLICES - 1)
    tri_slice = np.clip(np.searchsorted(edges, tri_depth, side="right") - 1, 0, _DEPTH_SLICES - 1)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    shade = np.repeat((0.80 + 0.16 * np.abs(n @ light))[:, None], 3, axis=1)
    seam_slice = np.clip(np.searchsorted(edges, view.seams.mean(axis=1) @ eye, side="right") - 1, 0,
                         _DEPTH_SLICES - 1) if len(view.seams) else np.zeros(0, dtype=np.int64)
    groups = view.groups()
    for k in range(_DEPTH_SLICES):  # far (small depth) first
        faces = tri_slice == k
        if faces.any():
            ax3.add_collection3d(Poly3DCollection(tri[faces], facecolors=shade[faces], edgecolors="none",
                                                  linewidths=0.0, zorder=2 * k))
        if (seam_slice == k).any():  # the seams over the surface, under the rods
            ax3.add_collection3d(Poly3DCollection(view.seams[seam_slice == k], facecolors=_SEAM, edgecolors="none",
                                                  zorder=2 * k + 0.5))
        here = rod_slice == k
        for group, xyz in _rod_polylines(view.segments[here], groups[here]):
            colour, width = view.style(group)
            ax3.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color=colour, lw=width, solid_capstyle="round",
                     zorder=2 * k + 1)
    lo, hi, points = view.lo, view.hi, view.points
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(lo[2], hi[2])
    extent = hi - lo
    ax3.set_box_aspect(extent, zoom=1.05)  # equal aspect
    z_lo, z_hi = (float(points[:, 2].min()), float(points[:, 2].max())) if len(points) else (0.0, 0.0)
    if z_hi - z_lo < 0.05 * extent.max():  # flat: one z tick
        ax3.set_zticks([0.5 * (z_lo + z_hi)])
        ax3.zaxis.set_major_formatter(FormatStrFormatter("%.3g"))
    elif extent[2] < 0.15 * extent.max():  # a low shell: its squeezed z axis gets its two ends only
        ax3.set_zticks([z_lo, z_hi])
        ax3.zaxis.set_major_formatter(FormatStrFormatter("%.3g"))
    else:
        ax3.zaxis.set_major_locator(MaxNLocator(nbins=4))
    ax3.view_init(elev=elev, azim=azim)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.tick_params(labelsize=8)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.pane.set_facecolor((1.0, 1.0, 1.0, 0.0))
        axis.pane.set_edgecolor("#d0d0d0")
    ax3.grid(False)


def _draw_top(ax2, view: _RodView) -> None:
    """The top (xy) panel: the surface flat in light grey, the rods, the boundary rods' legend."""
    from matplotlib.collections import PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if view.backdrop is not None:
        v, f = view.backdrop
        ax2.add_collection(PolyCollection(v[f][:, :, :2], facecolors="#e4e6e9", edgecolors="#e4e6e9",
                                          linewidths=0.3, zorder=1))
    groups = view.groups()
    for group, xyz in _rod_polylines(view.segments, groups):  # levels, then cut rods, boundary rods last
        colour, width = view.style(group)
        ax2.plot(xyz[:, 0], xyz[:, 1], color=colour, lw=0.9 * width if group == _FLAGGED_GROUP else width,
                 solid_capstyle="round", zorder=3 if group == _FLAGGED_GROUP else 2)
    handles = []
    if len(view.seams):
        ax2.add_collection(PolyCollection(view.seams[:, :, :2], facecolors=_SEAM, edgecolors="none", zorder=1.5))
        handles.append(Patch(facecolor=_SEAM, label=f"seam faces ({len(view.seams)})"))
    if view.flagged.any():
        handles.append(Line2D([], [], color=_DARK, lw=2.0, label=f"boundary rods ({int(view.flagged.sum())})"))
    if view.cut.any():
        lo_cut, hi_cut = view.cut_range
        handles.append(Line2D([], [], color=_CUT, lw=1.5, label=f"rods cut at the boundary ({int(view.cut.sum())}): "
                              f"{100 * lo_cut:+.0f} % to {100 * hi_cut:+.0f} %"))
    if handles:
        ax2.legend(handles=handles, loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8,
                   frameon=False, borderaxespad=0.2)
    lo, hi = view.lo, view.hi
    pad = 0.03 * max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), 1e-9)
    ax2.set_xlim(lo[0] - pad, hi[0] + pad)
    ax2.set_ylim(lo[1] - pad, hi[1] + pad)
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.tick_params(labelsize=8)


# ---- the rod length distribution ---------------------------------------------------------------


@dataclass
class _Histogram:
    """The shared x axis of :func:`plot_rod_lengths`' panels."""

    x: np.ndarray  # (E,) rod length [m], or length - target under size control
    deviation: np.ndarray  # (E,) |l - target| [m]
    flagged: np.ndarray  # (E,) bool boundary rods
    shown: np.ndarray  # (E,) bool rods inside the axis
    bins: np.ndarray
    centre: float  # R, or 0 under size control
    uniform: bool  # one target for all rods


def plot_rod_lengths(grid, path, *, tolerances=(0.01, 0.03, 0.05, 0.08), title=None, dpi: int = 130) -> Path:
    """The rod length distribution with the rods within each tolerance highlighted, as a PNG.

    One panel per tolerance mu (the paper's Figs. 8-10): a histogram of rod lengths (of
    l - target where the targets differ, under size control), rods with |l - target| <= mu in
    green, the others grey (boundary rods among them dark), the band target +- mu shaded, and the
    share within in the panel title ("mu = 0.01 m: 61.1 % within"; over all rods, as
    :func:`warpgrid.evaluate`'s full grid). The title also counts the rod types of the schedule
    at mu (:func:`warpgrid.quality.rod_schedule`), and with one target for all rods blue marks
    along the top show the types' nominal lengths (boundary types dark). The length axis spans the
    regular rods (not flagged boundary rods, not touching a node the trimming added, ``rounds``
    -1) and every band; rods at the boundary beyond it (pieces cut at the boundary) are counted in
    a note.

    Parameters
    ----------
    grid : Grid
        Nodes, rods, optionally ``rod_rest`` (E,) [m] and ``boundary_rods`` (E,).
    path : str or Path
        The PNG to write (folders are made).
    tolerances : sequence of float, keyword-only
        The tolerances mu [m], one panel each.
    title : str, keyword-only, optional
        Figure title; default "rod lengths" and the grid's repr.
    dpi : int, keyword-only
        Resolution of the PNG.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        No tolerance, or a negative one.
    ImportError
        Without matplotlib (``pip install warpgrid[plot]``).
    """
    tolerances = checks.lengths(tolerances, "tolerances", "plot_rod_lengths", at_least_one=True)
    plt = _pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    path = Path(path)
    nodes, rods, target, flagged = _rod_data(grid, None, "plot_rod_lengths")
    lengths = rod_lengths(nodes, rods)
    hist = _histogram_axis(grid, rods, lengths, target, flagged, tolerances)

    count = len(tolerances)
    columns = 1 if count == 1 else 2
    rows = math.ceil(count / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6.2 * columns, 3.1 * rows + 0.6), sharex=True,
                             squeeze=False)
    for k, mu in enumerate(tolerances):
        _, nominal, boundary = rod_types(lengths, flagged, mu)
        _draw_tolerance_panel(axes[k // columns, k % columns], hist, mu, nominal, boundary)
    for k in range(count, rows * columns):
        axes[k // columns, k % columns].set_visible(False)
    label = "rod length (m)" if hist.uniform else "rod length - target (m)"
    for ax in axes[-1]:
        ax.set_xlabel(label, fontsize=9)
    if count % columns and rows > 1:  # the panel above the empty slot carries the x labels
        axes[-2, -1].set_xlabel(label, fontsize=9)
        axes[-2, -1].xaxis.set_tick_params(labelbottom=True)

    handles = [Patch(color=_GREEN, label="within mu"), Patch(color=_GREY, label="outside mu")]
    if flagged.any():
        handles.append(Patch(color=_DARK, label=f"boundary rods outside mu (of {int(flagged.sum())} boundary rods)"))
    if hist.uniform:
        handles.append(Line2D([], [], ls="none", marker="v", ms=5, color=_TYPE_COLOUR,
                              label="rod types (nominal lengths)"))
    target_text = f"target R = {hist.centre:g} m" if hist.uniform else "targets from size control"
    note = f"{target_text} (dashed)"
    hidden = ~hist.shown
    if hidden.any():
        beyond = int((hidden & flagged).sum()), int((hidden & ~flagged).sum())
        note += (f"; beyond the axis: {beyond[0]} boundary rods and {beyond[1]} rods cut at the boundary"
                 f" (from {lengths[hidden].min():.3g} to {lengths[hidden].max():.3g} m)")
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9, frameon=False,
               bbox_to_anchor=(0.5, 0.0))
    fig.text(0.5, 0.045, note, ha="center", fontsize=8.5, color="#444444")
    fig.suptitle(title or f"rod lengths: {_default_title(grid, None)}", fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 0.96))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, facecolor="white")
    plt.close(fig)
    return path


def _histogram_axis(grid, rods, lengths, target, flagged, tolerances) -> _Histogram:
    """The x values, the axis range and the bins: the bulk of the regular rods and every band."""
    uniform = len(target) == 0 or np.ptp(target) <= 1e-9 * max(float(target.max()), 1.0)
    centre = float(target[0]) if uniform and len(target) else (float(grid.R) if uniform else 0.0)
    x = lengths if uniform else lengths - target
    mu_max = max(tolerances)
    # rods at the boundary (flagged, or touching a node the trimming added) are counted but do not
    # stretch the axis: their length is the boundary's, not the method's
    regular = ~flagged & ~_cut_rods(grid, rods, flagged)
    core = x[regular] if regular.any() else x
    if len(core):
        lo, hi = float(core.min()), float(core.max())
    else:
        lo = hi = centre
    lo, hi = min(lo, centre - 1.25 * mu_max), max(hi, centre + 1.25 * mu_max)
    if hi - lo <= 0.0:
        lo, hi = centre - 0.01 * max(abs(centre), 1.0), centre + 0.01 * max(abs(centre), 1.0)
    pad = 0.04 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    return _Histogram(x=x, deviation=np.abs(lengths - target), flagged=flagged, shown=(x >= lo) & (x <= hi),
                      bins=_bins(lo, hi, centre, tolerances), centre=centre, uniform=uniform)


def _draw_tolerance_panel(ax, hist: _Histogram, mu: float, nominal: np.ndarray, boundary: np.ndarray) -> None:
    """One tolerance's histogram: within mu green, outside grey, boundary rods outside dark; the
    rod types of the schedule at mu (:func:`warpgrid.quality.rod_schedule`) counted in the title
    and, with one target for all rods, their nominal lengths marked along the top."""
    within = within_tolerance(hist.deviation, mu)
    bins = hist.bins
    base = np.zeros(len(bins) - 1)
    for select, colour in ((within, _GREEN), (~within & ~hist.flagged, _GREY), (~within & hist.flagged, _DARK)):
        counts, _ = np.histogram(hist.x[hist.shown & select], bins=bins)
        if counts.any():
            ax.stairs(base + counts, bins, baseline=base.copy(), fill=True, color=colour, lw=0)
        base = base + counts
    ax.axvspan(hist.centre - mu, hist.centre + mu, color=_GREEN, alpha=0.10, lw=0)
    ax.axvline(hist.centre, color="#333333", lw=0.8, ls="--")
    share = 100.0 * within.mean() if len(within) else 0.0
    ax.set_title(f"mu = {mu:g} m: {share:.1f} % within  ({int(within.sum())} of {len(within)} rods), "
                 f"{len(nominal)} rod types", fontsize=10)
    if hist.uniform:
        on_axis = (nominal >= hist.bins[0]) & (nominal <= hist.bins[-1])
        for select, colour in ((on_axis & ~boundary, _TYPE_COLOUR), (on_axis & boundary, _DARK)):
            ax.plot(nominal[select], np.ones(int(select.sum())), transform=ax.get_xaxis_transform(), ls="none",
                    marker="v", ms=5, color=colour, clip_on=False, zorder=4)
    ax.set_ylabel("rods", fontsize=9)
    ax.tick_params(labelsize=8)
    ax.spines[["top", "right"]].set_visible(False)


# ---- helpers -----------------------------------------------------------------------------------


def _rod_data(grid, R, where: str):
    """Nodes (N, 3), rods (E, 2), each rod's target length [m] (``R`` for all when given, else
    ``grid.rod_rest``, else ``grid.R``) and its boundary flag."""
    nodes = np.asarray(grid.nodes, dtype=np.float64).reshape(-1, 3)
    rods = np.asarray(grid.rods, dtype=np.int64).reshape(-1, 2)
    e = (len(rods),)
    if R is not None:
        target = np.full(e, float(R))
    else:
        target = checks.shaped(getattr(grid, "rod_rest", None), "rod_rest", where, shape=e, dtype=np.float64,
                               fill=float(grid.R))
    flagged = checks.shaped(getattr(grid, "boundary_rods", None), "boundary_rods", where, shape=e, dtype=bool,
                            fill=False)
    return nodes, rods, target, flagged


def _cut_rods(grid, rods: np.ndarray, flagged: np.ndarray) -> np.ndarray:
    """(E,) rods touching a node the trimming made or moved (``rounds`` -1): pieces cut at the
    boundary, whose length is the boundary's, not the method's (``flagged`` without rounds)."""
    rounds = getattr(grid, "rounds", None)
    if rounds is None or not len(rods):
        return flagged.copy()
    return (np.asarray(rounds)[rods] < 0).any(axis=1)


def _rod_classes(grid, surface, nodes, rods, target, flagged) -> tuple[np.ndarray, np.ndarray]:
    """(E,) rods cut at the boundary (not flagged) and (E,) interior rods, which set the colour
    scale of :func:`plot_grid`."""
    cut = _cut_rods(grid, rods, flagged) & ~flagged
    typical = float(np.median(target)) if len(target) else 0.0
    return cut, ~flagged & ~cut & _far_from_boundary(surface, nodes, rods, typical)


def _far_from_boundary(surface, nodes: np.ndarray, rods: np.ndarray, R: float) -> np.ndarray:
    """(E,) rods with both nodes at least INTERIOR_MARGIN R from the surface's boundary: the
    interior of :func:`warpgrid.evaluate`, which sets the colour scale. All rods without a surface."""
    if surface is None or not hasattr(surface, "distance_to_boundary") or not len(rods):
        return np.ones(len(rods), dtype=bool)
    far = np.asarray(surface.distance_to_boundary(nodes), dtype=np.float64).reshape(-1) >= INTERIOR_MARGIN * R
    return far[rods].all(axis=1)


def _colour_limit(error: np.ndarray) -> float:
    """Symmetric colour scale: the 99th percentile of |error| (of the interior rods), at least 0.1 %."""
    if not len(error):
        return 0.01
    return max(float(np.percentile(np.abs(error), 99.0)), _MIN_LIMIT)


def _rod_polylines(segments: np.ndarray, group: np.ndarray):
    """For each group id >= 0: (id, (3 k, 3) points), the group's k segments as one polyline broken
    by NaN rows. One Line2D a colour level draws 100k rods in a fraction of the time a
    LineCollection takes (which makes a Path object per segment)."""
    for k in np.unique(group[group >= 0]):
        seg = segments[group == k]
        xyz = np.full((len(seg), 3, 3), np.nan)
        xyz[:, :2] = seg
        yield int(k), xyz.reshape(-1, 3)


def _bins(lo: float, hi: float, centre: float, tolerances) -> np.ndarray:
    """Histogram bins over [lo, hi] of 1 mm (finer for a narrow axis, about 70 bins; 70 bins where
    1 mm would make over 600), with centre +- the smallest positive mu on bin edges, so the
    tightest band's rods fill whole bins."""
    positive_mu = [mu for mu in tolerances if mu > 0.0]
    if not positive_mu:
        return np.linspace(lo, hi, 71)
    mu = min(positive_mu)
    wanted = min(_BIN_WIDTH, (hi - lo) / 70.0)  # millimetre bins: the detail a fabricator reads
    width = 2.0 * mu / max(1, round(2.0 * mu / wanted))
    first = centre - mu - math.ceil((centre - mu - lo) / width) * width
    count = math.ceil((hi - first) / width)
    if count > 600:
        return np.linspace(lo, hi, 71)
    return first + width * np.arange(count + 1)


def _percent_formatter():
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda v, _: f"{100.0 * v:+.0f} %" if abs(v) >= 0.1 else f"{100.0 * v:+.1f} %")


def _default_title(grid, surface) -> str:
    text = repr(grid)
    name = getattr(surface, "name", None)
    return f"{text} on {name}" if name else text


def _backdrop(surface):
    """(vertices (V, 3), faces (F, 3)) of the surface to draw, world [m]: the mesh itself, or,
    beyond ``_BACKDROP_FACES`` triangles, the mesh clustered onto a coarser vertex grid (a
    backdrop, not a measurement). None without a surface."""
    if surface is None:
        return None
    v = np.asarray(surface.vertices, dtype=np.float64)
    f = np.asarray(surface.faces, dtype=np.int64)
    if len(f) <= _BACKDROP_FACES:
        return v, f
    area = float(getattr(surface, "area", 0.0)) or float(np.ptp(v, axis=0)[:2].prod())
    cell = math.sqrt(2.0 * area / _BACKDROP_FACES)
    keys = np.floor((v - v.min(axis=0)) / cell).astype(np.int64)
    _, cluster, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    cluster = cluster.reshape(-1)
    centres = np.zeros((len(counts), 3))
    np.add.at(centres, cluster, v)
    centres /= counts[:, None]
    g = cluster[f]
    g = g[(g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 0] != g[:, 2])]
    return centres, np.unique(g, axis=0)
