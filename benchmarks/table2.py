"""The paper's Table 2 layout for benchmarks/paper_tables.py: per grid, the shares of rods within
mu = 1 / 3 / 5 / 8 cm for all rods (the paper's figure), the interior rods, the rods along the
trimmed boundary and the cut rods apart, and the rod types at each mu.

The paper's rows give only the share of all rods (Table 2 for the roof, Tables 4-6 for the CBPM
shells); ours split it by part, with `warpgrid.quality.tolerance_rows`, the same figures each run's
report.md shows.
"""

from __future__ import annotations

import numpy as np

from warpgrid.grid import rod_lengths
from warpgrid.quality import rod_schedule
from warpgrid.quality.report import TABLE2_TOLERANCES, tolerance_rows

# The paper's shares of all rods within 1 / 3 / 5 / 8 cm (Table 2, models 1-8; Tables 4-6 for CBPM).
ROOF_PAPER = {(1.5, 0): ("model 8", (63.1, 70.3, 77.4, 84.9)), (1.5, 90): ("model 7", (64.7, 71.3, 78.6, 86.5)),
              (2.0, 0): ("model 4", (60.1, 63.8, 67.5, 73.8)), (2.0, 90): ("model 3", (61.1, 64.2, 69.5, 75.1)),
              (3.0, 0): ("model 6", (52.4, 60.5, 60.9, 62.7)), (3.0, 90): ("model 5", (53.9, 59.4, 61.2, 65.3))}
CBPM_PAPER = {("random_surface", "quad", 90): ("Table 4 model 9", (72.0, 73.2, 74.4, 75.5)),
              ("random_surface", "tri", 90): ("Table 4 model 10", (48.9, 49.7, 50.8, 53.2)),
              ("random_surface", "quad", 60): ("Table 4 model 11", (52.4, 68.0, 70.5, 71.5)),
              ("random_surface", "tri", 60): ("Table 4 model 12", (43.6, 51.7, 54.6, 59.7)),
              ("admirant", "quad", 90): ("Table 6 model 13", (88.5, None, None, None)),
              ("admirant", "tri", 90): ("Table 6 model 15", ("> 60", None, None, None))}

HEADER = ("| grid | source | all rods (%) | interior rods (%) | rods along the boundary (%) | cut rods (%) "
          "| rod types |\n| :--- | :--- | :--- | :--- | :--- | :--- | :--- |")


def _shares(values) -> str:
    return " / ".join("-" if v is None else (v if isinstance(v, str) else f"{v:.1f}") for v in values)


def _ours(run, source: str) -> str:
    rows = tolerance_rows(run.grid, run.report)
    cells = [_shares([None if v is None else 100 * v for v in rows[part][1]])
             + (f" ({rows[part][0]})" if part != "all" else "") for part in ("all", "interior", "boundary", "cut")]
    return f"| {run.label} | {source} | " + " | ".join(cells) + " | " + " / ".join(map(str, rows["types"])) + " |"


def _beats(run, paper) -> str:
    """Where our share of all rods is below the paper's, the mu it falls short at."""
    ours = tolerance_rows(run.grid, run.report)["all"][1]
    low = [f"{100 * mu:g} cm" for mu, a, p in zip(TABLE2_TOLERANCES, ours, paper, strict=True)
           if isinstance(p, float) and a is not None and 100 * a < p]
    return "at or above the paper at every mu" if not low else "below the paper at " + ", ".join(low)


def table2_section(runs: dict) -> list[str]:
    """The Markdown lines of the Table 2 section, from the runs of paper_tables.py (keys as there)."""
    ok = {k: r for k, r in runs.items() if r.ok}
    lines = ["## Table 2 layout: rods within tolerance, by part, and rod types", "",
             "The paper's Table 2 (and the 1 cm column of Tables 4-6) counts the rods within mu = 1 / 3 / 5 / 8 cm "
             "of R over the whole grid. Ours split that figure into the interior rods (as in the tables above), "
             "the rods along the trimmed boundary and the cut rods that end on it (rod counts in parentheses), and "
             "give the rod types at each mu over the whole grid (`warpgrid.rod_schedule`: the fewest lengths with "
             "every rod within mu of its type's). Default runs relax by the paper's squares (eq. 7); the "
             "`objective=\"tolerance\"` rows by the tolerance objective; both fit the boundary nodes "
             "(`warpgrid.boundary.spacing`, `warpgrid.quality.fit_rod_types`).", "",
             HEADER]
    verdicts = []
    for (R, alpha), (model, paper) in ROOF_PAPER.items():
        lines.append(f"| roof R = {R:g}, alpha = {alpha} | paper {model} | {_shares(paper)} | | | | |")
        for kind, source in (("pbpm", "**ours**"), ("pbpm-tolerance", "**ours**, objective=\"tolerance\""),
                             ("pbpm-paper", "ours, mode=\"paper\"")):
            run = ok.get(("roof", kind, R, alpha))
            if run:
                lines.append(_ours(run, source))
                if kind == "pbpm-tolerance":
                    verdicts.append(f"{run.label}: {_beats(run, paper)}")
    for (name, kind, angle), (model, paper) in CBPM_PAPER.items():
        run = ok.get((name, "cbpm", kind, angle))
        lines.append(f"| {name} CBPM {kind} {angle} | paper {model} | {_shares(paper)} | | | | |")
        if run:
            lines.append(_ours(run, "**ours**"))
            verdicts.append(f"{run.label}: {_beats(run, paper)}"
                            if isinstance(paper[0], float) else f"{run.label}: paper > 60 % within 1 cm, ours "
                            f"{100 * run.report.full.tolerance_shares[0.01]:.1f} %")
    lines += ["", "Against the paper's shares of all rods: " + "; ".join(verdicts) + ".", ""]
    return lines


def squares_observation(ok: dict) -> str | None:
    """The roof at R = 2 m, alpha = 0 under the tolerance objective against the squares."""
    run, squared = ok.get(("roof", "pbpm-tolerance", 2.0, 0)), ok.get(("roof", "pbpm", 2.0, 0))
    if not run or not squared:
        return None
    f, s = run.report, squared.report
    return ("Roof at R = 2 m, alpha = 0, the tolerance objective against the squares of eq. 7 (default): "
            f"within 1 cm {100 * f.full.tolerance_shares[0.01]:.1f} % vs {100 * s.full.tolerance_shares[0.01]:.1f} % "
            f"of all rods, {100 * f.interior.tolerance_shares[0.01]:.1f} % vs "
            f"{100 * s.interior.tolerance_shares[0.01]:.1f} % of the interior ones; interior alpha' "
            f"{f.interior.alpha_prime:.4f} vs {s.interior.alpha_prime:.4f}; rod types at 1 cm "
            f"{rod_schedule(run.grid, 0.01).types} vs {rod_schedule(squared.grid, 0.01).types}. The squares spread "
            "the strain of the surface's curvature over every rod (each about 1 cm off); the tolerance objective "
            f"leaves most rods exact and gathers the strain in a few: {_off_rods(run.grid)}, which costs alpha'.")


def _off_rods(grid) -> str:
    """How many rods not touching the boundary are more than 1 cm short or long, and how far."""
    nodes, rods = np.asarray(grid.nodes, dtype=np.float64), np.asarray(grid.rods).reshape(-1, 2)
    error = rod_lengths(nodes, rods) - np.asarray(grid.rod_rest, dtype=np.float64)
    ends = np.zeros(len(nodes), dtype=bool)
    ends[rods[np.asarray(grid.boundary_rods, dtype=bool)].ravel()] = True
    error = error[~ends[rods].any(axis=1)]
    short, long = -error[error < -0.01], error[error > 0.01]
    return (f"of the {len(error)} rods not touching the boundary {len(short)} are over 1 cm short (at most "
            f"{100 * short.max(initial=0.0):.0f} cm) and {len(long)} over 1 cm long (at most "
            f"{100 * long.max(initial=0.0):.0f} cm)")
