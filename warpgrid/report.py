"""Pictures and a Markdown report of a grid: what a run made, at a glance.

- :func:`plot_grid`: the grid over the surface (a 3D view and a top view), rods coloured by their
  length error (l - R) / R, boundary rods drawn dark;
- :func:`plot_rod_lengths`: the rod length distribution with the rods within each tolerance mu
  in green, as the paper's Figs. 7-10, 14, 18 and 19;
- :func:`write_report`: ``report.md`` with the run summary, the quality table of
  :func:`warpgrid.evaluate` and both pictures.

matplotlib is an optional extra (``pip install warpgrid[plot]``), imported inside the functions;
without it :func:`write_report` still writes the Markdown and says how to get the pictures.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from .metrics import TOLERANCE_SLACK, evaluate

__all__ = ["plot_grid", "plot_rod_lengths", "write_report"]

PLOT_EXTRA = "pip install warpgrid[plot]"

_LEVELS = 65  # colour levels of the rods (odd: one is exactly 0)
_BACKDROP_FACES = 20_000  # surface triangles drawn at most (more are clustered down)
_GREEN, _GREY, _DARK = "#2e9d4f", "#b9bec5", "#1d232b"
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


def plot_grid(grid, surface, path, *, R=None, title=None, dpi: int = 130) -> Path:
    """Draw the grid over the surface and save a PNG.

    Two panels: a 3D view (elevation 28, azimuth -60 degrees, equal aspect) with the surface as a
    light grey shaded mesh, and a top view (xy) with the surface in light grey. Rods are line
    segments coloured by their relative length error (l - target) / target on a diverging
    colour map centred on 0: short rods blue, long rods red, rods on target dark grey, so every
    rod stands out on the light surface (the scale is symmetric, set by the 99th percentile of
    the non-boundary rods' |error|, at least 1 %). Rods flagged in ``grid.boundary_rods`` are
    drawn thicker in near-black. Rods are drawn as one NaN-broken line per colour level (65
    levels), so 100k rods render in about two seconds.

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
        ``path``.

    Raises
    ------
    ImportError
        Without matplotlib (``pip install warpgrid[plot]``).
    """
    plt = _pyplot()
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import LinearSegmentedColormap, Normalize
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FormatStrFormatter, MaxNLocator
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    path = Path(path)
    nodes, rods, target, flagged = _rod_data(grid, R)
    segments = nodes[rods]
    error = _relative_error(segments, target)
    limit = _colour_limit(error[~flagged])
    norm = Normalize(-limit, limit)
    cmap = LinearSegmentedColormap.from_list("warpgrid_rod_error", _ERROR_COLOURS)
    width = float(np.clip(1.6 * math.sqrt(2000.0 / max(len(rods), 1)), 0.15, 1.6))

    backdrop = _backdrop(surface)
    points = nodes if backdrop is None else np.concatenate([nodes, backdrop[0]])
    lo, hi = (points.min(axis=0), points.max(axis=0)) if len(points) else (np.zeros(3), np.ones(3))
    # a flat grid keeps a sliver of height (4 % of its size) so its 3D box and z axis stay readable
    sliver = 0.02 * max(float(np.max(hi - lo)), 1e-6)
    lo, hi = np.minimum(lo, 0.5 * (lo + hi) - sliver), np.maximum(hi, 0.5 * (lo + hi) + sliver)

    fig = plt.figure(figsize=(14.0, 6.4))
    ax3 = fig.add_axes((0.0, 0.02, 0.49, 0.84), projection="3d", computed_zorder=False)
    ax2 = fig.add_axes((0.565, 0.08, 0.325, 0.78))
    cax = fig.add_axes((0.91, 0.12, 0.012, 0.72))

    # 3D view: shaded surface, then the rods on top
    light = np.array([-0.4, -0.5, 1.0]) / np.linalg.norm([-0.4, -0.5, 1.0])
    if backdrop is not None:
        v, f = backdrop
        tri = v[f]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        shade = 0.80 + 0.16 * np.abs(n @ light)
        colours = np.repeat(shade[:, None], 3, axis=1)
        ax3.add_collection3d(Poly3DCollection(tri, facecolors=colours, edgecolors="none",
                                              linewidths=0.0, zorder=1))
    normal = ~flagged
    level = np.clip(np.rint(norm(error) * (_LEVELS - 1)), 0, _LEVELS - 1).astype(np.int64)
    lines = list(_rod_polylines(segments, np.where(normal, level, -1)))
    for k, xyz in lines:
        ax3.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color=cmap(k / (_LEVELS - 1)), lw=width,
                 solid_capstyle="round", zorder=2)
    for _, xyz in _rod_polylines(segments, np.where(flagged, 0, -1)):
        ax3.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color=_DARK, lw=2.0 * width, solid_capstyle="round",
                 zorder=3)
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
    ax3.view_init(elev=28, azim=-60)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.tick_params(labelsize=8)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.pane.set_facecolor((1.0, 1.0, 1.0, 0.0))
        axis.pane.set_edgecolor("#d0d0d0")
    ax3.grid(False)
    fig.text(0.245, 0.885, "3D view", ha="center", fontsize=11)

    # top view
    if backdrop is not None:
        v, f = backdrop
        ax2.add_collection(PolyCollection(v[f][:, :, :2], facecolors="#e4e6e9", edgecolors="#e4e6e9",
                                          linewidths=0.3, zorder=1))
    for k, xyz in lines:
        ax2.plot(xyz[:, 0], xyz[:, 1], color=cmap(k / (_LEVELS - 1)), lw=width, solid_capstyle="round",
                 zorder=2)
    if flagged.any():
        for _, xyz in _rod_polylines(segments, np.where(flagged, 0, -1)):
            ax2.plot(xyz[:, 0], xyz[:, 1], color=_DARK, lw=1.8 * width, solid_capstyle="round", zorder=3)
        handle = Line2D([], [], color=_DARK, lw=2.0, label=f"boundary rods ({int(flagged.sum())})")
        ax2.legend(handles=[handle], loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8,
                   frameon=False, borderaxespad=0.2)
    pad = 0.03 * max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), 1e-9)
    ax2.set_xlim(lo[0] - pad, hi[0] + pad)
    ax2.set_ylim(lo[1] - pad, hi[1] + pad)
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.tick_params(labelsize=8)
    fig.text(0.7275, 0.885, "top view", ha="center", fontsize=11)

    mappable = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    extend = "both" if len(error) and np.abs(error[normal]).max(initial=0.0) > limit else "neither"
    bar = fig.colorbar(mappable, cax=cax, extend=extend)
    bar.set_label("(l - R) / R", fontsize=10)
    bar.ax.yaxis.set_major_formatter(_percent_formatter())
    bar.ax.tick_params(labelsize=8)

    fig.suptitle(title or _default_title(grid, surface), fontsize=12)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, facecolor="white")
    plt.close(fig)
    return path


# ---- the rod length distribution ---------------------------------------------------------------


def plot_rod_lengths(grid, path, *, tolerances=(0.01, 0.03, 0.05, 0.08), title=None, dpi: int = 130) -> Path:
    """The rod length distribution with the rods within each tolerance highlighted, as a PNG.

    One panel per tolerance mu (the paper's Figs. 8-10): a histogram of rod lengths (of
    l - target where the targets differ, under size control), rods with |l - target| <= mu in
    green, the others grey (boundary rods among them dark), the band target +- mu shaded, and the
    share within in the panel title ("mu = 0.01 m: 61.1 % within"; over all rods, as
    :func:`warpgrid.evaluate`'s full grid). The length axis spans the regular rods (not flagged
    boundary rods, not touching a node the trimming added, ``rounds`` -1) and every band; rods at
    the boundary beyond it (pieces cut at the boundary) are counted in a note.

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
    tolerances = tuple(float(mu) for mu in tolerances)
    if not tolerances or any(not math.isfinite(mu) or mu < 0.0 for mu in tolerances):
        raise ValueError(f"plot_rod_lengths: tolerances must be one or more lengths >= 0, got {tolerances}")
    plt = _pyplot()
    from matplotlib.patches import Patch

    path = Path(path)
    nodes, rods, target, flagged = _rod_data(grid, None)
    lengths = np.linalg.norm(nodes[rods[:, 1]] - nodes[rods[:, 0]], axis=1)
    uniform = len(target) == 0 or np.ptp(target) <= 1e-9 * max(float(target.max()), 1.0)
    centre = float(target[0]) if uniform and len(target) else (float(grid.R) if uniform else 0.0)
    x = lengths if uniform else lengths - target
    deviation = np.abs(lengths - target)
    mu_max = max(tolerances)

    # the axis: the bulk of the non-boundary rods and every tolerance band
    # rods at the boundary (flagged, or touching a node the trimming added) are counted but do not
    # stretch the axis: their length is the boundary's, not the method's
    rounds = getattr(grid, "rounds", None)
    cut = (np.asarray(rounds)[rods] < 0).any(axis=1) if rounds is not None and len(rods) else flagged
    regular = ~flagged & ~cut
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
    shown = (x >= lo) & (x <= hi)
    bins = _bins(lo, hi, centre, tolerances)

    count = len(tolerances)
    columns = 1 if count == 1 else 2
    rows = math.ceil(count / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6.2 * columns, 3.1 * rows + 0.6), sharex=True,
                             squeeze=False)
    for k, mu in enumerate(tolerances):
        ax = axes[k // columns, k % columns]
        within = deviation <= mu + TOLERANCE_SLACK
        base = np.zeros(len(bins) - 1)
        for select, colour in ((within, _GREEN), (~within & ~flagged, _GREY), (~within & flagged, _DARK)):
            counts, _ = np.histogram(x[shown & select], bins=bins)
            if counts.any():
                ax.stairs(base + counts, bins, baseline=base.copy(), fill=True, color=colour, lw=0)
            base = base + counts
        ax.axvspan(centre - mu, centre + mu, color=_GREEN, alpha=0.10, lw=0)
        ax.axvline(centre, color="#333333", lw=0.8, ls="--")
        share = 100.0 * within.mean() if len(within) else 0.0
        ax.set_title(f"mu = {mu:g} m: {share:.1f} % within  ({int(within.sum())} of {len(within)} rods)",
                     fontsize=10)
        ax.set_ylabel("rods", fontsize=9)
        ax.tick_params(labelsize=8)
        ax.spines[["top", "right"]].set_visible(False)
    for k in range(count, rows * columns):
        axes[k // columns, k % columns].set_visible(False)
    label = "rod length (m)" if uniform else "rod length - target (m)"
    for ax in axes[-1]:
        ax.set_xlabel(label, fontsize=9)
    if count % columns and rows > 1:  # the panel above the empty slot carries the x labels
        axes[-2, -1].set_xlabel(label, fontsize=9)
        axes[-2, -1].xaxis.set_tick_params(labelbottom=True)

    handles = [Patch(color=_GREEN, label="within mu"), Patch(color=_GREY, label="outside mu")]
    if flagged.any():
        handles.append(Patch(color=_DARK, label="boundary rods outside mu"))
    target_text = f"target R = {centre:g} m" if uniform else "targets from size control"
    note = f"{target_text} (dashed)"
    hidden = int((~shown).sum())
    if hidden:
        note += (f"; {hidden} boundary rod(s) beyond the axis (from {lengths[~shown].min():.3g} to "
                 f"{lengths[~shown].max():.3g} m)")
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9, frameon=False,
               bbox_to_anchor=(0.5, 0.0))
    fig.text(0.5, 0.045, note, ha="center", fontsize=8.5, color="#444444")
    fig.suptitle(title or f"rod lengths: {_default_title(grid, None)}", fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 0.96))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, facecolor="white")
    plt.close(fig)
    return path


# ---- the report ---------------------------------------------------------------------------------


def write_report(grid, surface, out_dir, *, name: str = "grid", title=None, extra=None) -> Path:
    """Write ``out_dir/report.md``: run summary, quality table and pictures of a grid.

    Parameters
    ----------
    grid : Grid
        The grid; its ``meta`` gives the run summary (method, R, parameters, rounds, iterations,
        stop reason, folds and stops, trimming).
    surface : Surface or None
        The surface it lies on: measured from (``evaluate(grid, surface)``) and drawn under it.
    out_dir : str or Path
        Folder of ``report.md``, ``grid.png`` and ``rods.png`` (made if missing).
    name : str, keyword-only
        What the grid is called in the default title.
    title : str, keyword-only, optional
        Report title; default "<name>: <method> on <surface name>".
    extra : str, keyword-only, optional
        Markdown appended at the end.

    Returns
    -------
    Path
        The path of ``report.md``. Without matplotlib the pictures are left out and the report
        says they need ``pip install warpgrid[plot]``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    method = grid.meta.get("method", grid.method) or "grid"
    surface_name = getattr(surface, "name", None)
    title = title or f"{name}: {method}" + (f" on {surface_name}" if surface_name else "")
    quality = evaluate(grid, surface)

    lines = [f"# {title}", "", "## Run", ""]
    lines += [f"- {item}" for item in _summary(grid)]
    lines += ["", "## Quality", "", quality.table(), ""]
    try:
        plot_grid(grid, surface, out_dir / "grid.png", title=title)
        plot_rod_lengths(grid, out_dir / "rods.png", tolerances=quality.tolerances,
                         title=f"{title}: rod lengths")
    except ImportError:
        lines += ["## Pictures", "",
                  f"The pictures (grid.png, rods.png) need matplotlib: `{PLOT_EXTRA}`.", ""]
    else:
        lines += ["## Grid", "",
                  "Rods coloured by their length error (l - R) / R; boundary rods dark.", "",
                  "![grid over the surface](grid.png)", "",
                  "## Rod lengths", "",
                  "Rods within each tolerance mu in green (the paper's Figs. 8-10).", "",
                  "![rod length distribution](rods.png)", ""]
    if extra:
        lines += [str(extra).rstrip(), ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path


# ---- helpers -----------------------------------------------------------------------------------

_SHOWN = ("method", "R", "rings", "fronts", "iterations", "final_iterations", "stop", "folds", "stops",
          "trim", "device", "relax_seconds", "launches")
_HIDDEN = ("rings", "fronts", "base_points")


def _summary(grid) -> list[str]:
    """Bullet items of the run from ``grid.meta``."""
    meta = dict(grid.meta)
    faces = {3: "triangles", 4: "quads"}.get(grid.faces.shape[1] if grid.faces.ndim == 2 else 3, "faces")
    items = [f"method: **{meta.get('method', grid.method) or '?'}**, R = {float(grid.R):g} m",
             f"grid: {len(grid.nodes)} nodes, {len(grid.rods)} rods, {len(grid.faces)} {faces}"
             + (f" + {len(grid.boundary_faces)} boundary triangles" if len(grid.boundary_faces) else "")]
    params = [f"{key} = {_value(value)}" for key, value in meta.items()
              if key not in _SHOWN and key not in _HIDDEN and _short(value)]
    if params:
        items.append("parameters: " + ", ".join(params))
    rounds = meta.get("fronts", meta.get("rings"))
    if isinstance(rounds, list):
        kind = "fronts" if "fronts" in meta else "rings"
        unconverged = sum(1 for r in rounds if isinstance(r, dict) and r.get("converged") is False)
        items.append(f"{kind}: {len(rounds)}" + (f" ({unconverged} not converged)" if unconverged else ""))
    elif grid.rounds is not None and len(grid.rounds) and grid.rounds.max() > 0:
        items.append(f"rounds: {int(grid.rounds.max())}")
    if "iterations" in meta:
        text = f"relaxation iterations: {meta['iterations']}"
        if meta.get("final_iterations"):
            text += f" (final relaxation {meta['final_iterations']})"
        if "relax_seconds" in meta:
            text += f", {float(meta['relax_seconds']):.2f} s"
        if "launches" in meta:
            text += f", {meta['launches']} launches"
        items.append(text)
    if "stop" in meta:
        items.append(f"stop reason: {meta['stop']}")
    if "folds" in meta:
        folds = meta["folds"]
        items.append(f"folds: {len(folds) if isinstance(folds, list) else folds}")
    if isinstance(meta.get("stops"), list) and meta["stops"]:
        reasons = Counter(s.get("reason", "?") for s in meta["stops"] if isinstance(s, dict))
        items.append("stops: " + ", ".join(f"{n} {reason}" for reason, n in sorted(reasons.items())))
    if isinstance(meta.get("trim"), dict):
        t = meta["trim"]
        keys = ("boundary_nodes", "merged", "dropped_nodes", "corner_nodes", "boundary_faces", "short_rods")
        done = ", ".join(f"{k.replace('_', ' ')} {t[k]}" for k in keys if k in t)
        items.append(f"trimmed at the boundary: {done}")
    if "device" in meta:
        items.append(f"device: {meta['device']}")
    return items


def _short(value) -> bool:
    if isinstance(value, (bool, int, float, str)) or value is None:
        return True
    return (isinstance(value, (list, tuple)) and len(value) <= 4
            and all(isinstance(v, (int, float)) for v in value))


def _value(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(f"{v:.4g}" for v in value) + ")"
    return str(value)


def _rod_data(grid, R):
    """Nodes (N, 3), rods (E, 2), each rod's target length and its boundary flag."""
    nodes = np.asarray(grid.nodes, dtype=np.float64).reshape(-1, 3)
    rods = np.asarray(grid.rods, dtype=np.int64).reshape(-1, 2)
    return nodes, rods, _targets(grid, R), _flags(grid, len(rods))


def _targets(grid, R) -> np.ndarray:
    count = len(np.asarray(grid.rods).reshape(-1, 2))
    if R is not None:
        return np.full(count, float(R))
    rest = getattr(grid, "rod_rest", None)
    if rest is None:
        return np.full(count, float(grid.R))
    return np.asarray(rest, dtype=np.float64).reshape(count)


def _flags(grid, count: int) -> np.ndarray:
    flagged = getattr(grid, "boundary_rods", None)
    return np.zeros(count, dtype=bool) if flagged is None else np.asarray(flagged, dtype=bool).reshape(count)


def _relative_error(segments: np.ndarray, target: np.ndarray) -> np.ndarray:
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    return (lengths - target) / target


def _colour_limit(error: np.ndarray) -> float:
    """Symmetric colour scale: the 99th percentile of |error|, at least 1 %."""
    if not len(error):
        return 0.01
    return max(float(np.percentile(np.abs(error), 99.0)), 0.01)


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
    """About 70 histogram bins over [lo, hi], with centre +- the smallest positive mu on bin edges,
    so the tightest band's rods fill whole bins."""
    positive_mu = [mu for mu in tolerances if mu > 0.0]
    if not positive_mu:
        return np.linspace(lo, hi, 71)
    mu = min(positive_mu)
    width = 2.0 * mu / max(1, round(2.0 * mu / ((hi - lo) / 70.0)))
    first = centre - mu - math.ceil((centre - mu - lo) / width) * width
    count = math.ceil((hi - first) / width)
    if count > 400:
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
