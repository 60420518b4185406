"""The figures of the paper's quality tables (section 2.4, Tables 1-7) and how one selection of a
grid reduces to them: :class:`QualityFigures` for the full grid or its interior, :class:`QualityReport`
for both, as :func:`warpgrid.evaluate` returns them, and printed as the paper's Markdown table.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

__all__ = ["TOLERANCE_SLACK", "QualityFigures", "QualityReport", "selection_figures", "within_tolerance"]

# A rod counts as within mu when |l - rest| <= mu + this slack [m]: a nanometre, far below any
# fabrication tolerance, so a rod built exactly mu off is not lost to float rounding.
TOLERANCE_SLACK = 1.0e-9


def within_tolerance(deviation: np.ndarray, mu: float) -> np.ndarray:
    """Which rods are within the tolerance: ``deviation`` (E,) = |l - rest| [m], mu [m] -> (E,) bool.

    The paper's Tables 2 and 4 rule, with :data:`TOLERANCE_SLACK` against float rounding."""
    return deviation <= mu + TOLERANCE_SLACK


# The per-selection rows of :meth:`QualityReport.table`, in the paper's order: (label, field of
# QualityFigures, decimals or None for a count).
_TABLE_ROWS = (
    ("nodes", "nodes", None), ("rods", "rods", None), ("faces", "faces", None),
    ("total rod length (m)", "total_rod_length", 1),
    ("mean rod length (m)", "rod_mean", 3), ("min rod length (m)", "rod_min", 3), ("max rod length (m)", "rod_max", 3),
    ("rod length std alpha_l (m)", "alpha_l", 4), ("equivalent std alpha'", "alpha_prime", 4),
    ("Qt mean", "qt_mean", 4), ("Qt std", "qt_std", 4), ("Qq mean", "qq_mean", 4), ("Qq std", "qq_std", 4),
    ("planarity mean", "planarity_mean", 4), ("planarity max", "planarity_max", 4),
)


# ---- result types ------------------------------------------------------------------------------


@dataclass(frozen=True)
class QualityFigures:
    """The quality figures of one selection of a grid (the full grid, or its interior).

    Lengths are in metres. Figures that need something the selection lacks (rods, triangles,
    quads, regular nodes) are None. Standard deviations are population ones (divide by n), as
    eq. 11.

    Attributes
    ----------
    nodes, rods, faces : int
        Counts in the selection. For the interior, ``nodes`` counts the interior nodes (see
        ``evaluate``), ``rods`` the rods of interior faces.
    total_rod_length : float
        Sum of rod lengths [m].
    rod_mean, rod_min, rod_max : float or None
        Rod length statistics [m].
    alpha_l : float or None
        Standard deviation of rod length [m], eq. 11.
    alpha_prime : float or None
        Equivalent standard deviation alpha_l / mean rod length, eq. 12 (dimensionless).
    qt_mean, qt_std : float or None
        Triangle shape quality Qt (eq. 13); None without triangles.
    qq_mean, qq_std : float or None
        Quad shape quality Qq (eq. 14); None without quads.
    planarity_mean, planarity_max : float or None
        Quad planarity (diagonal distance / mean side length); None without quads.
    tolerance_shares : dict of float -> float or None
        For each tolerance mu [m], the fraction of rods with |l - rod_rest| <= mu.
    regular_valence : int or None
        6 for a triangle grid, 4 for a quad grid, None without faces.
    regular_valence_share : float or None
        Fraction of the selection's nodes off the grid boundary that have ``regular_valence``
        rods (counted in the whole grid).
    """

    nodes: int
    rods: int
    faces: int
    total_rod_length: float
    rod_mean: float | None
    rod_min: float | None
    rod_max: float | None
    alpha_l: float | None
    alpha_prime: float | None
    qt_mean: float | None
    qt_std: float | None
    qq_mean: float | None
    qq_std: float | None
    planarity_mean: float | None
    planarity_max: float | None
    tolerance_shares: dict = field(default_factory=dict)
    regular_valence: int | None = None
    regular_valence_share: float | None = None


@dataclass(frozen=True)
class QualityReport:
    """Quality of a grid: the full grid and its interior, as the paper's tables report them.

    Attributes
    ----------
    R : float
        The specified rod length [m]; also the interior's distance from the boundary.
    face_kind : str or None
        "triangle", "quad", or None for a grid without faces.
    tolerances : tuple of float
        The tolerances mu [m] of ``tolerance_shares``.
    interior_reference : str
        "surface" when the interior was measured from the surface boundary, "grid" when from the
        grid's own open boundary (no surface given).
    full, interior : QualityFigures
        The figures of the whole grid and of its interior.
    max_surface_distance : float or None
        Largest node-to-surface distance [m]; None without a surface.
    boundary_rods : int
        Number of rods flagged in ``grid.boundary_rods`` (rods along the trimmed boundary).
    boundary_rod_min, boundary_rod_max : float or None
        Their length range [m]; None when there are none.
    coverage : float or None
        Share of the surface's area covered by the grid's faces and boundary faces (see
        :func:`coverage`); None without a surface mesh (a Surface-like without ``vertices`` and
        ``faces``) or without faces.
    """

    R: float
    face_kind: str | None
    tolerances: tuple
    interior_reference: str
    full: QualityFigures
    interior: QualityFigures
    max_surface_distance: float | None = None
    boundary_rods: int = 0
    boundary_rod_min: float | None = None
    boundary_rod_max: float | None = None
    coverage: float | None = None

    def table(self) -> str:
        """The figures as a Markdown table in the paper's style: one row a figure, columns full
        and interior. Rows with no value in either column (e.g. Qq of a triangle grid) are left
        out."""
        rows = []
        for label, key, decimals in _TABLE_ROWS:
            fmt = _fmt_int if decimals is None else _fmt(decimals)
            full, interior = getattr(self.full, key), getattr(self.interior, key)
            if full is not None or interior is not None:
                rows.append((label, fmt(full), fmt(interior)))
        for mu in self.tolerances:
            rows.append(
                (
                    f"rods within mu = {mu:g} m",
                    _fmt_pct(self.full.tolerance_shares.get(mu)),
                    _fmt_pct(self.interior.tolerance_shares.get(mu)),
                )
            )
        if self.full.regular_valence is not None:
            rows.append(
                (
                    f"nodes of valence {self.full.regular_valence}",
                    _fmt_pct(self.full.regular_valence_share),
                    _fmt_pct(self.interior.regular_valence_share),
                )
            )
        # grid-wide figures: one value, in the full column
        if self.max_surface_distance is not None:
            rows.append(("max node-surface distance (m)", _fmt(4)(self.max_surface_distance), ""))
        if self.coverage is not None:
            rows.append(("surface area covered", _fmt_pct(self.coverage), ""))
        if self.boundary_rods:
            rows.append(("boundary rods", _fmt_int(self.boundary_rods), ""))
            rows.append(
                (
                    "boundary rod length (m)",
                    f"{_fmt(3)(self.boundary_rod_min)} - {_fmt(3)(self.boundary_rod_max)}",
                    "",
                )
            )

        head = f"R = {self.R:g} m"
        interior = f"interior (>= R from {self.interior_reference} boundary)"
        lines = [f"| {head} | full | {interior} |", "| :--- | ---: | ---: |"]
        lines += [f"| {label} | {full} | {inner} |" for label, full, inner in rows]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()

    def as_dict(self) -> dict:
        """The report as plain Python ints, floats, None, str, lists and dicts (JSON-serialisable;
        ``tolerance_shares`` keys are the float tolerances, which ``json.dumps`` writes as
        strings)."""
        out = dataclasses.asdict(self)
        out["tolerances"] = list(self.tolerances)
        return out


def _fmt(decimals):
    return lambda v: "-" if v is None else f"{v:.{decimals}f}"


def _fmt_int(v):
    return "-" if v is None else str(int(v))


def _fmt_pct(v):
    return "-" if v is None else f"{100.0 * v:.1f}%"


# ---- reduction -------------------------------------------------------------------------------------


def selection_figures(lengths, rest, node_count, face_q, face_extra, width, valence, regular,
                      tolerances) -> QualityFigures:
    """Reduce one selection's per-rod and per-face values to its QualityFigures.

    Parameters
    ----------
    lengths, rest : (E,) float64
        Length and target length [m] of the selection's rods.
    node_count : int
        Nodes in the selection.
    face_q, face_extra : (F,) float64
        Shape quality (Qt or Qq) of the selection's faces, and their area [m^2] (triangles) or
        planarity (quads).
    width : int
        3 (triangles) or 4 (quads).
    valence : (K,) int
        Valence of the nodes whose regular-valence share is counted.
    regular : int or None
        The regular valence (6 or 4); None without faces.
    tolerances : tuple of float
        The tolerances mu [m].
    """

    def stat(fn, values):
        return float(fn(values)) if len(values) else None

    mean = stat(np.mean, lengths)
    alpha_l = stat(np.std, lengths)  # population std: eq. 11 divides by n
    alpha_prime = alpha_l / mean if mean else None
    deviation = np.abs(lengths - rest)
    shares = {mu: stat(np.mean, within_tolerance(deviation, mu)) for mu in tolerances}
    tri = width == 3
    return QualityFigures(
        nodes=node_count,
        rods=len(lengths),
        faces=len(face_q),
        total_rod_length=float(lengths.sum()),
        rod_mean=mean,
        rod_min=stat(np.min, lengths),
        rod_max=stat(np.max, lengths),
        alpha_l=alpha_l,
        alpha_prime=alpha_prime,
        qt_mean=stat(np.mean, face_q) if tri else None,
        qt_std=stat(np.std, face_q) if tri else None,
        qq_mean=None if tri else stat(np.mean, face_q),
        qq_std=None if tri else stat(np.std, face_q),
        planarity_mean=None if tri else stat(np.mean, face_extra),
        planarity_max=None if tri else stat(np.max, face_extra),
        tolerance_shares=shares,
        regular_valence=regular,
        regular_valence_share=None if regular is None else stat(np.mean, valence == regular),
    )
