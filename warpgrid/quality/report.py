"""A Markdown report of a grid: :func:`write_report` writes ``report.md`` with the run summary, the
quality table of :func:`warpgrid.evaluate` and the pictures of :mod:`warpgrid.quality.plots`.

Without matplotlib (``pip install warpgrid[plot]``) the report still has its text and says how to
get the pictures.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from ..grid import rod_lengths
from .figures import within_tolerance
from .metrics import evaluate
from .plots import PLOT_EXTRA, plot_grid, plot_rod_lengths
from .schedule import rod_schedule

# The tolerances mu [m] of the report's rod schedule table: 1, 3 and 5 cm, the fabrication
# tolerances of the paper's Tables 2 and 4.
SCHEDULE_TOLERANCES = (0.01, 0.03, 0.05)

# The tolerances mu [m] of the paper's Table 2 (rods within 1, 3, 5 and 8 cm of R).
TABLE2_TOLERANCES = (0.01, 0.03, 0.05, 0.08)

__all__ = ["TABLE2_TOLERANCES", "tolerance_rows", "tolerance_table", "write_report"]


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
    quality = evaluate(grid, surface, tolerances=TABLE2_TOLERANCES)

    lines = [f"# {title}", "", "## Run", ""]
    lines += [f"- {item}" for item in _summary(grid)]
    lines += ["", "## Quality", "", quality.table(), ""]
    lines += ["## Rods within tolerance (the paper's Table 2)", "",
              "Shares of rods within mu of their target length, for all rods, the interior ones, the rods along "
              "the trimmed boundary and the cut rods that end on it; and the rod types (the fewest lengths that "
              "keep every rod within mu of its type's, `warpgrid.rod_schedule`).", "",
              tolerance_table(grid, quality), ""]
    lines += _schedule_section(grid)
    try:
        plot_grid(grid, surface, out_dir / "grid.png", title=title)
        plot_rod_lengths(grid, out_dir / "rods.png", tolerances=quality.tolerances,
                         title=f"{title}: rod lengths")
    except ImportError:
        lines += ["## Pictures", "",
                  f"The pictures (grid.png, rods.png) need matplotlib: `{PLOT_EXTRA}`.", ""]
    else:
        lines += ["## Grid", "",
                  "Rods coloured by their length error (l - R) / R on a scale set by the interior rods; boundary "
                  "rods dark, rods cut at the boundary (their length is the boundary's) purple, each counted in "
                  "the legend.", "",
                  "![grid over the surface](grid.png)", "",
                  "## Rod lengths", "",
                  "Rods within each tolerance mu in green (the paper's Figs. 8-10); the marks along the top are "
                  "the nominal lengths of the rod types at that mu.", "",
                  "![rod length distribution](rods.png)", ""]
    if extra:
        lines += [str(extra).rstrip(), ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path


def tolerance_rows(grid, quality, tolerances=TABLE2_TOLERANCES) -> dict:
    """The paper's Table 2 figures of a grid, by part.

    Parameters
    ----------
    grid : Grid
    quality : QualityReport
        ``evaluate(grid, surface, tolerances=...)`` with at least `tolerances` (its interior is
        the paper's parenthesised one).
    tolerances : sequence of float
        mu [m].

    Returns
    -------
    dict
        ``"all"``, ``"interior"``, ``"boundary"`` (rods along the trimmed boundary), ``"cut"``
        (the other rods with a node on it): (rod count, [share within each mu]) with shares in
        [0, 1] (None for a part without rods); ``"types"``: the rod types at each mu over the
        whole grid.
    """
    lengths = rod_lengths(np.asarray(grid.nodes, dtype=np.float64), np.asarray(grid.rods).reshape(-1, 2))
    deviation = np.abs(lengths - np.asarray(grid.rod_rest, dtype=np.float64))
    along = np.asarray(grid.boundary_rods, dtype=bool)
    ends = np.zeros(len(grid.nodes), dtype=bool)
    ends[np.asarray(grid.rods).reshape(-1, 2)[along].ravel()] = True
    cut = ~along & ends[np.asarray(grid.rods).reshape(-1, 2)].any(axis=1)

    def part(mask):
        n = int(mask.sum())
        return n, [float(within_tolerance(deviation[mask], mu).mean()) if n else None for mu in tolerances]

    return {"all": (len(lengths), [quality.full.tolerance_shares.get(mu) for mu in tolerances]),
            "interior": (quality.interior.rods, [quality.interior.tolerance_shares.get(mu) for mu in tolerances]),
            "boundary": part(along), "cut": part(cut),
            "types": [rod_schedule(grid, mu).types for mu in tolerances]}


def tolerance_table(grid, quality, tolerances=TABLE2_TOLERANCES) -> str:
    """:func:`tolerance_rows` as a Markdown table: a row per part (rods, share within each mu),
    then the rod types at each mu."""
    rows = tolerance_rows(grid, quality, tolerances)
    heads = " | ".join(f"mu = {100 * mu:g} cm" for mu in tolerances)
    lines = [f"| rods | count | {heads} |", "| :--- | ---: |" + " ---: |" * len(tolerances)]
    names = {"all": "all rods", "interior": "interior rods", "boundary": "rods along the boundary",
             "cut": "cut rods (ending on the boundary)"}
    for key, name in names.items():
        n, shares = rows[key]
        cells = " | ".join("-" if v is None else f"{100 * v:.1f} %" for v in shares)
        lines.append(f"| {name} | {n} | {cells} |")
    lines.append("| rod types, whole grid | | " + " | ".join(str(t) for t in rows["types"]) + " |")
    return "\n".join(lines)


# ---- helpers -----------------------------------------------------------------------------------


def _schedule_section(grid) -> list[str]:
    """The rod schedule in brief: rod types at each of SCHEDULE_TOLERANCES, and the node types."""
    schedules = [rod_schedule(grid, mu) for mu in SCHEDULE_TOLERANCES]
    lines = ["## Rod schedule", "",
             "The fewest rod length types that keep every rod within mu of its type's nominal length "
             "(boundary rods in types of their own); `warpgrid.rod_schedule` writes them as rods.csv and "
             "types.csv.", "",
             "| mu (m) | rod types | interior | boundary |", "| ---: | ---: | ---: | ---: |"]
    lines += [f"| {s.tolerance:g} | {s.types} | {s.interior_types} | {s.boundary_types} |" for s in schedules]
    s = schedules[0]
    lines += ["", f"Node types (valence and member angles within {s.angle_tolerance:g} degrees): "
              f"{s.node_types}, of which {int(s.node_boundary.sum())} at the boundary.", ""]
    return lines

_SHOWN = ("method", "R", "rings", "fronts", "iterations", "final_iterations", "stop", "folds", "stops",
          "trim", "device", "relax_seconds", "launches", "seams", "seam_gaps", "patches", "boundary_fit")
_HIDDEN = ("rings", "fronts", "base_points")


def _summary(grid) -> list[str]:
    """Bullet items of the run from ``grid.meta``."""
    meta = dict(grid.meta)
    faces = {3: "triangles", 4: "quads"}.get(grid.faces.shape[1] if grid.faces.ndim == 2 else 3, "faces")
    items = [f"method: **{meta.get('method', grid.method) or '?'}**, R = {float(grid.R):g} m",
             f"grid: {len(grid.nodes)} nodes, {len(grid.rods)} rods, {len(grid.faces)} {faces}"
             + (f" + {len(grid.boundary_faces)} boundary faces" if len(grid.boundary_faces) else "")
             + (f" + {len(grid.seam_faces)} seam triangles" if len(grid.seam_faces) else "")]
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
    if isinstance(meta.get("patches"), list) and len(meta["patches"]) > 1:
        crossings = "; ".join("(" + ", ".join(f"{v:.1f}" for v in p.get("origin", [])) + ")"
                              for p in meta["patches"] if isinstance(p, dict))
        items.append(f"patches (quad nets from crossings of their own): {len(meta['patches'])}, at {crossings} m")
    items += _seam_items(meta.get("seams"), meta.get("seam_gaps"))
    if isinstance(meta.get("trim"), dict):
        t = meta["trim"]
        keys = ("boundary_nodes", "merged", "dropped_nodes", "corner_nodes", "boundary_faces", "short_rods")
        done = ", ".join(f"{k.replace('_', ' ')} {t[k]}" for k in keys if k in t)
        items.append(f"trimmed at the boundary: {done}")
    if isinstance(meta.get("boundary_fit"), dict):
        items.append(_boundary_fit_item(meta["boundary_fit"]))
    if "device" in meta:
        items.append(f"device: {meta['device']}")
    return items


def _seam_items(seams, gaps=None) -> list[str]:
    """Bullet items of the seams (``meta["seams"]``): how many, and per seam where it is, its
    irregular nodes and its rod-length range; then the gaps too wide for a seam
    (``meta["seam_gaps"]``), left uncovered."""
    items = []
    if isinstance(seams, list) and seams:
        items.append(f"seams (where the growth met itself, closed by triangles; amber in the picture): {len(seams)}")
        for k, seam in enumerate(s for s in seams if isinstance(s, dict)):
            lo, hi = seam.get("rod_range_R", [0.0, 0.0])
            centre = ", ".join(f"{v:.1f}" for v in seam.get("centre", []))
            items.append(f"seam {k + 1}: at ({centre}) m, {seam.get('faces', 0)} triangles, "
                         f"{seam.get('new_nodes', 0)} new nodes, {seam.get('irregular_nodes', 0)} irregular nodes, "
                         f"rods {lo:.2f}-{hi:.2f} R")
    if isinstance(gaps, list) and gaps:
        items.append(f"gaps left open (too wide for a seam band; uncovered): {len(gaps)}")
        for k, gap in enumerate(g for g in gaps if isinstance(g, dict)):
            centre = ", ".join(f"{v:.1f}" for v in gap.get("centre", []))
            extent = " x ".join(f"{v:.1f}" for v in gap.get("extent", []))
            items.append(f"gap {k + 1}: at ({centre}) m, extent {extent} m")
    return items


def _boundary_fit_item(fit: dict) -> str:
    """The summary line of the boundary fit (``meta["boundary_fit"]``)."""
    before, after = fit.get("on_target", [0, 0])
    text = (f"boundary fit (mu = {float(fit.get('tolerance', 0.0)):g} m): {fit.get('slid', 0)} boundary nodes "
            f"slid, rods at the boundary within mu {before} -> {after}")
    rounds = fit.get("type_rounds") or []
    if rounds:
        text += (f"; rod types {rounds[0]['types_before']} -> {rounds[-1]['types_after']} "
                 f"({sum(r['moved'] for r in rounds)} rods moved type in {len(rounds)} rounds)")
    return text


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
