"""PBPM on the paper's roof (case 3.3) beside the paper's Table 1 rows 3-8 and Table 2.

    python benchmarks/roof_table.py            # prints the tables and appends them to RESULTS.md
"""

from __future__ import annotations

import time

from common import append, arguments
from warpgrid.scenes import builders

import warpgrid as wg

# The paper's Table 1 rows 3-8 (full grid, interior in parentheses) and Table 2 shares (full grid).
PAPER = {
    (2.0, 90): ("2.020 (2.015)", "0.109 (0.015)", "0.983 (0.999)", "0.073 (0.003)", "61.1 / 64.2 / 69.5 / 75.1"),
    (2.0, 0): ("2.056 (2.009)", "0.092 (0.032)", "0.981 (0.998)", "0.056 (0.006)", "60.1 / 63.8 / 67.5 / 73.8"),
    (3.0, 90): ("2.830 (2.964)", "0.143 (0.050)", "0.979 (0.998)", "0.086 (0.012)", "53.9 / 59.4 / 61.2 / 65.3"),
    (3.0, 0): ("2.878 (2.963)", "0.100 (0.051)", "0.974 (0.997)", "0.074 (0.015)", "52.4 / 60.5 / 60.9 / 62.7"),
    (1.5, 90): ("1.470 (1.49)", "0.096 (0.020)", "0.983 (0.999)", "0.079 (0.003)", "64.7 / 71.3 / 78.6 / 86.5"),
    (1.5, 0): ("1.494 (1.498)", "0.093 (0.020)", "0.984 (0.999)", "0.064 (0.001)", "63.1 / 70.3 / 77.4 / 84.9"),
}


def pair(full, interior, fmt):
    return f"{fmt.format(full)} ({fmt.format(interior)})"


def main():
    args = arguments(__doc__)
    surface = builders.roof()
    header = ("| R (m) | alpha | source | nodes | triangles | mean rod (m) | alpha' | Qt mean | Qt std | "
              "within 1 / 3 / 5 / 8 cm (%) | valence-6 interior | iterations | time (s) |\n"
              "| ---: | ---: | :--- | ---: | ---: | ---: | ---: | ---: | ---: | :--- | ---: | ---: | ---: |")
    rows, tables = [], []
    for R in (1.5, 2.0, 3.0):
        for alpha in (0, 90):
            p = PAPER[(R, alpha)]
            rows.append(f"| {R} | {alpha} | paper Table 1/2 | | | {p[0]} | {p[1]} | {p[2]} | {p[3]} | {p[4]} | | | |")
            for mode in ("paper", "default"):
                start = time.perf_counter()
                grid = wg.pbpm(surface, R, alpha=alpha, mode=mode, device=args.device)
                seconds = time.perf_counter() - start
                r = wg.evaluate(grid, surface)
                f, i = r.full, r.interior
                shares = " / ".join(f"{100 * f.tolerance_shares[mu]:.1f}" for mu in (0.01, 0.03, 0.05, 0.08))
                rows.append(
                    f"| {R} | {alpha} | warpgrid {mode} | {f.nodes} | {f.faces} | {pair(f.rod_mean, i.rod_mean, '{:.3f}')} "
                    f"| {pair(f.alpha_prime, i.alpha_prime, '{:.4f}')} | {pair(f.qt_mean, i.qt_mean, '{:.4f}')} "
                    f"| {pair(f.qt_std, i.qt_std, '{:.4f}')} | {shares} | {100 * i.regular_valence_share:.0f}% "
                    f"| {grid.meta['iterations']} | {seconds:.1f} |")
                if R == 2.0 and alpha == 0:
                    tables.append(f"### R = 2.0 m, alpha = 0, mode = {mode}\n\n{r.table()}\n")
    body = ("PBPM on `builders.roof()` (ellipsoid cap 40 m x 26 m, rise 4 m), grown on the surface "
            "extended 3 R and trimmed at the true boundary (both automatic): full grid, boundary rods "
            "included (interior in parentheses: faces whose nodes are all >= R from the boundary). "
            "The paper extended and trimmed by hand.\n\n"
            + header + "\n" + "\n".join(rows) + "\n\n" + "\n".join(tables))
    print(body)
    if not args.no_append:
        append("PBPM roof vs paper Table 1 and Table 2 (benchmarks/roof_table.py)", body, device=args.device)


if __name__ == "__main__":
    main()
