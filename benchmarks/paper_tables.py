"""All the paper's case studies beside its tables, as one generated report: benchmarks/PAPER.md.

    python benchmarks/paper_tables.py            # runs everything, writes PAPER.md and paper/*.png

- Tables 1-3 (case 3.3, the Daxing roof): PBPM, trimmed, default mode, R = 1.5 / 2 / 3 m and
  alpha = 0 / 90, the mapping baseline (paper model 1) and PBPM in "paper" mode at R = 2 m;
- Tables 4-5 (case 4.2.1, random surface), Table 6 (case 4.2.2, Admirant shell) and Table 7
  (case 4.2.3, parabolic shell): CBPM quads and triangulated quads, base curves at 90 and 60
  degrees, each beside the mapping baseline in the same directions;
- the reductions the paper's text quotes (CBPM or PBPM against mapping), ours against our mapping;
- pictures: per scene the main grid, the mapping grid and a rod length distribution.

PAPER.md is overwritten on every run: it is a generated report, not a log.
"""

from __future__ import annotations

import argparse
import datetime
import math
import sys
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import warp as wp

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from cbpm_tables import PAPER as CBPM_PAPER  # noqa: E402
from common import machine  # noqa: E402
from roof_table import PAPER as ROOF_PAPER  # noqa: E402
from table2 import squares_observation, table2_section  # noqa: E402
from warpgrid.scenes import builders  # noqa: E402

import warpgrid as wg  # noqa: E402
from warpgrid.boundary import trim as trim_grid  # noqa: E402
from warpgrid.methods.cbpm import _triangulate  # noqa: E402
from warpgrid.methods.mapping import FOOTPRINT_MARGIN, mapping  # noqa: E402
from warpgrid.methods.run import MERGE  # noqa: E402
from warpgrid.quality import plot_grid, plot_rod_lengths  # noqa: E402

OUT = HERE / "PAPER.md"
PICTURES = HERE / "paper"
DPI = 100
MUS = (0.01, 0.03, 0.05, 0.08)
COVERAGE_MIN = 0.99

# ---- the paper's numbers that roof_table.py / cbpm_tables.py do not hold -----------------------
# (mean rod, alpha', Q mean, Q std, shares mu = 1/3/5/8 cm), interior in parentheses where given.
ROOF_MAPPING_PAPER = ("2.051 (2.056)", "0.183 (0.077)", "0.971 (0.992)", "0.091 (0.037)",
                      "17.8 / 32.9 / 41.8 / 51.3")  # Table 1 and 2, model 1
ROOF_ENGINEERING_PAPER = ("1.959 (2.029)", "0.150 (0.102)", "0.961 (0.983)", "0.075 (0.015)",
                          "4.7 / 14.4 / 23.2 / 36.8")  # model 2: the built grid, no counterpart
# Table 3 (R = 2 m): joints, rods, triangles, total rod length (m)
ROOF_COUNTS_PAPER = {90: (270, 751, 483, 1538.1), 0: (267, 741, 476, 1526.1), "engineering": (294, 818, 526, 1604.5)}
# Table 6 rows 14 and 16 (map-guideline method) and the shares within 1 cm of section 4.2.2's text
ADMIRANT_MAPPING_PAPER = {
    "quad": ("1.92", "0.361", "0.826", "0.253", "13.4 (mu = 1 cm)"),
    "tri": ("2.17", "0.333", "0.75", "0.223", "9.3 (mu = 1 cm)"),
}
# Section 4.2.3's text (Table 7 itself is not in the text): CBPM against mapping, reduction in %
PARABOLIC_REDUCTIONS_PAPER = {90: (71.1, 72.4), 60: (64.2, 56.0)}  # (alpha', Q std)
PARABOLIC_CBPM_90_PAPER = (0.084, 0.021)  # alpha', Q std of CBPM at 90 degrees

COMMON_NOTE = ("The paper extended and trimmed its grids at the boundary by hand; ours are grown on "
               "the surface extended by 3 R and cut at the true boundary automatically "
               "(`trim=True`), which leaves short cut rods along the boundary in the full-grid "
               "figures. Our surfaces are reconstructions from the paper's descriptions and "
               "pictures, not its exact geometry, so compare trends and the interior figures, not "
               "digits.")


# ---- runs --------------------------------------------------------------------------------------


@dataclass
class Run:
    key: tuple
    label: str
    grid: object = None
    report: object = None
    seconds: float = float("nan")
    warnings: list = field(default_factory=list)
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.report is not None


RUNS: dict[tuple, Run] = {}


def execute(key, label, make, surface):
    """Run make() (a grid), evaluate it on surface, keep warnings and errors; print progress."""
    run = Run(key, label)
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            run.grid = make()
            run.seconds = time.perf_counter() - start
            run.report = wg.evaluate(run.grid, surface)
        except Exception as err:  # a failed case is reported, not fatal
            run.error = f"{type(err).__name__}: {err}"
            traceback.print_exc()
    run.warnings = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    if not math.isfinite(run.seconds):
        run.seconds = time.perf_counter() - start
    RUNS[key] = run
    if run.ok:
        f, i = run.report.full, run.report.interior
        print(f"  {label:<46} {run.seconds:5.1f} s  {f.nodes:5d} nodes  mean {f.rod_mean:.3f} "
              f"alpha' {f.alpha_prime:.4f} ({i.alpha_prime:.4f})  coverage {_num(run.report.coverage, 4)}",
              flush=True)
    else:
        print(f"  {label:<46} FAILED: {run.error}", flush=True)
    return run


def mapping_grid(surface, R, *, kind: str, angle: int):
    """The mapping baseline in the direction of CBPM's base curves at `angle` degrees.

    90 quad: ``mapping(lattice="quad")`` (squares along x and y);
    60 tri: ``mapping(lattice="tri")`` (equilateral triangles, rows at 0, 60, 120 deg);
    90 tri: the square lattice triangulated along one consistent diagonal, as CBPM triangulates;
    60 quad: the 60-degree rhombi (lattice axes at 0 and 60 degrees), the triangle lattice
    without its third rod direction. The last two are built here from the untrimmed mapping on
    the surface extended by 3 R, then cut with ``warpgrid.boundary.trim`` as the API does.
    """
    if (kind, angle) == ("quad", 90):
        return mapping(surface, R, lattice="quad")
    if (kind, angle) == ("tri", 60):
        return mapping(surface, R, lattice="tri")
    extended = surface.extended(FOOTPRINT_MARGIN * R)
    if angle == 90:  # triangulated squares
        raw = mapping(extended, R, lattice="quad", trim=False)
        grid = _triangulate(raw, "consistent", R)
    else:  # 60-degree rhombi from the triangle lattice's (q, r) coordinates
        raw = mapping(extended, R, lattice="tri", trim=False)
        grid = _rhombi(raw, R)
    grid.method = "mapping"
    grid.meta = dict(raw.meta, lattice=f"{kind} {angle}")
    return trim_grid(grid, surface)


def _rhombi(tri, R):
    """Quads (q, r), (q+1, r), (q+1, r+1), (q, r+1) of a mapped triangle lattice (axial
    coordinates, axes at 0 and 60 degrees), rods along the two axes only."""
    coords = np.asarray(tri.lattice, dtype=np.int64)
    index = {tuple(c): n for n, c in enumerate(coords)}

    def look(cs):
        return np.array([index.get(tuple(c), -1) for c in cs], dtype=np.int64)

    rods = []
    for step in ((1, 0), (0, 1)):
        b = look(coords + np.array(step))
        a = np.arange(len(coords))
        rods.append(np.stack([a[b >= 0], b[b >= 0]], axis=1))
    rods = np.concatenate(rods)
    corners = np.stack([look(coords + np.array(d)) for d in ((0, 0), (1, 0), (1, 1), (0, 1))], axis=1)
    quads = corners[(corners >= 0).all(axis=1)]
    # wind the quads as the mapping wound its triangles (counter-clockwise seen from the normal)
    def mean_normal(faces):
        p = tri.nodes[faces]
        return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]).sum(axis=0)

    if len(tri.faces) and mean_normal(quads[:, :3]) @ mean_normal(tri.faces) < 0:
        quads = quads[:, ::-1]
    return wg.Grid(nodes=tri.nodes, rods=rods, faces=quads, R=R, lattice=coords, rounds=tri.rounds,
                   method="mapping", meta=dict(tri.meta))


# ---- formatting --------------------------------------------------------------------------------


def _num(v, d):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{d}f}"


def pair(full, interior, d):
    return f"{_num(full, d)} ({_num(interior, d)})"


def q_figures(figures, grid):
    quads = grid.faces.shape[1] == 4
    return (figures.qq_mean, figures.qq_std) if quads else (figures.qt_mean, figures.qt_std)


HEADER = ("| case | source | nodes | rods | faces (+ boundary) | mean rod (m) | alpha' | Q mean | Q std "
          "| within 1 / 3 / 5 / 8 cm (%) | coverage | time (s) |\n"
          "| :--- | :--- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | :--- | ---: | ---: |")


def paper_row(case, source, p, counts=("", "", "")):
    return (f"| {case} | {source} | {counts[0]} | {counts[1]} | {counts[2]} | {p[0]} | {p[1]} | {p[2]} "
            f"| {p[3]} | {p[4]} | | |")


def our_row(case, key, source="**ours**"):
    run = RUNS.get(key)
    if run is None or not run.ok:
        why = "not run" if run is None else run.error
        return f"| {case} | {source} | FAILED: {why} | | | | | | | | | |"
    g, r = run.grid, run.report
    f, i = r.full, r.interior
    (qm, qs), (qmi, qsi) = q_figures(f, g), q_figures(i, g)
    shares = " / ".join(_num(100 * f.tolerance_shares[mu], 1) for mu in MUS)
    cover = _num(r.coverage, 4)
    if r.coverage is not None and r.coverage < COVERAGE_MIN:
        cover = f"**{cover}**"
    return (f"| {case} | {source} | {f.nodes} | {f.rods} | {f.faces} + {len(g.boundary_faces)} "
            f"| {pair(f.rod_mean, i.rod_mean, 3)} | {pair(f.alpha_prime, i.alpha_prime, 4)} "
            f"| {pair(qm, qmi, 4)} | {pair(qs, qsi, 4)} | {shares} | {cover} | {run.seconds:.1f} |")


def reduction(ours, base):
    return None if ours is None or base is None or not base else 100.0 * (1.0 - ours / base)


def pct(v):
    return "-" if v is None else f"{v:.1f}%"


NEGLIGIBLE = 1e-3  # both figures below this: a percentage of nothing, not shown


def reduction_cell(ours, base):
    """'ours / base: reduction %' or why there is none."""
    if ours is None or base is None:
        return "-"
    text = f"{ours:.4f} / {base:.4f}"
    if max(ours, base) < NEGLIGIBLE:
        return f"{text}: both ~0"
    return f"{text}: {pct(reduction(ours, base))}"


def reductions(key, base_key, part):
    """(alpha' cell, Q std cell) of RUNS[key] against RUNS[base_key] for part "full" or
    "interior": both values and the reduction in %."""
    a, b = RUNS.get(key), RUNS.get(base_key)
    if not (a and b and a.ok and b.ok):
        return "failed", "failed"
    fa, fb = getattr(a.report, part), getattr(b.report, part)
    return (reduction_cell(fa.alpha_prime, fb.alpha_prime),
            reduction_cell(q_figures(fa, a.grid)[1], q_figures(fb, b.grid)[1]))


def picture(kind, key, name, title):
    """Write one PNG into paper/ and return its Markdown embedding (or a note why not)."""
    run = RUNS.get(key)
    if run is None or not run.ok:
        return f"*(picture {name} skipped: {key} failed)*"
    path = PICTURES / name
    start = time.perf_counter()
    try:
        if kind == "grid":
            plot_grid(run.grid, SURFACES[key[0]], path, title=title, dpi=DPI)
        else:
            plot_rod_lengths(run.grid, path, title=title, dpi=DPI)
    except Exception as err:
        print(f"  picture {name} FAILED: {err}", flush=True)
        return f"*(picture {name} failed: {type(err).__name__}: {err})*"
    _shrink(path)
    size = path.stat().st_size / 1024
    print(f"  picture {name:<36} {time.perf_counter() - start:4.1f} s  {size:5.0f} kB", flush=True)
    PICTURE_SIZES[name] = size
    return f"![{title}](paper/{name})"


def _shrink(path):
    """Re-save a PNG with a 256-colour palette (plots have few colours: 4-5 times smaller, same
    look); left as it is without Pillow."""
    try:
        from PIL import Image
    except ImportError:
        return
    with Image.open(path) as image:
        small = image.convert("RGB").quantize(colors=256, method=Image.Quantize.FASTOCTREE,
                                              dither=Image.Dither.NONE)
    small.save(path, optimize=True)


SURFACES: dict[str, object] = {}
PICTURE_SIZES: dict[str, float] = {}


# ---- the case studies --------------------------------------------------------------------------


def run_roof():
    print("roof (case 3.3): PBPM, Tables 1-3", flush=True)
    surface = SURFACES["roof"] = builders.roof()
    for R in (1.5, 2.0, 3.0):
        for alpha in (0, 90):
            execute(("roof", "pbpm", R, alpha), f"roof PBPM R={R} alpha={alpha}",
                    lambda R=R, a=alpha: wg.pbpm(surface, R, alpha=a), surface)
            execute(("roof", "pbpm-tolerance", R, alpha), f"roof PBPM tolerance R={R} alpha={alpha}",
                    lambda R=R, a=alpha: wg.pbpm(surface, R, alpha=a, objective="tolerance"), surface)
    for alpha in (0, 90):
        execute(("roof", "pbpm-paper", 2.0, alpha), f"roof PBPM paper mode R=2 alpha={alpha}",
                lambda a=alpha: wg.pbpm(surface, 2.0, alpha=a, mode="paper"), surface)
        execute(("roof", "mapping", 2.0, alpha), f"roof mapping tri R=2 alpha={alpha}",
                lambda a=alpha: mapping(surface, 2.0, lattice="tri", alpha=a), surface)


CBPM_SCENES = (("random_surface", 2.5), ("admirant", 2.1), ("parabolic", 2.5))


def run_cbpm_scene(name, R):
    print(f"{name}: CBPM R={R} and mapping", flush=True)
    surface = SURFACES[name] = builders.build(name)
    for angle in (90, 60):
        curves = wg.Curve.plane_sections(surface, surface.centroid_point(), angle=float(angle))
        for kind in ("quad", "tri"):
            execute((name, "cbpm", kind, angle), f"{name} CBPM {kind} {angle}",
                    lambda c=curves, k=kind: wg.cbpm(surface, R, curves=c, triangulate=k == "tri"), surface)
            execute((name, "mapping", kind, angle), f"{name} mapping {kind} {angle}",
                    lambda k=kind, a=angle: mapping_grid(surface, R, kind=k, angle=a), surface)


# ---- the report --------------------------------------------------------------------------------


def roof_section():
    lines = ["## Tables 1, 2 and 3: the Daxing airport skylight roof, PBPM (case 3.3)", "",
             "`builders.roof()` (ellipsoid cap 40 m x 26 m, rise 4 m), `wg.pbpm(surface, R, alpha=alpha)` "
             "(default mode, trimmed), Qt for Q. Paper rows are Table 1 (mean rod, alpha', Qt) and "
             "Table 2 (shares, full grid only); its counts (Table 3, R = 2 m only) are joints, rods "
             "and triangles. Our `faces` are whole triangles + the clipped boundary triangles.", "",
             HEADER]
    model = {(2.0, 90): 3, (2.0, 0): 4, (3.0, 90): 5, (3.0, 0): 6, (1.5, 90): 7, (1.5, 0): 8}
    for R in (1.5, 2.0, 3.0):
        for alpha in (0, 90):
            case = f"R = {R:g}, alpha = {alpha}"
            counts = ROOF_COUNTS_PAPER[alpha][:3] if R == 2.0 else ("", "", "")
            lines.append(paper_row(case, f"paper model {model[(R, alpha)]}", ROOF_PAPER[(R, alpha)], counts))
            lines.append(our_row(case, ("roof", "pbpm", R, alpha)))
            lines.append(our_row(case, ("roof", "pbpm-tolerance", R, alpha), "ours, objective=\"tolerance\""))
            if R == 2.0:
                lines.append(our_row(case, ("roof", "pbpm-paper", R, alpha), "ours, mode=\"paper\""))
    for alpha in (0, 90):
        case = f"mapping, R = 2, alpha = {alpha}"
        lines.append(paper_row(case, "paper model 1 (direction not given)", ROOF_MAPPING_PAPER))
        lines.append(our_row(case, ("roof", "mapping", 2.0, alpha), "**ours** `baselines.mapping` tri"))
    lines.append(paper_row("engineering grid (as built)", "paper model 2", ROOF_ENGINEERING_PAPER,
                           ROOF_COUNTS_PAPER["engineering"][:3]))
    lines += ["", "Total rod length at R = 2 m (paper Table 3): "
              + "; ".join(_total_length(alpha) for alpha in (90, 0)) + ".", ""]

    # the text's reductions: PBPM interior vs mapping interior at R = 2
    lines += ["**PBPM against mapping at R = 2 m** (the text of 3.3: interior alpha' reduced by more "
              "than 58 %, Q std by more than 83 %; from Table 1 the paper's figures are 80.5 % / 58.4 % "
              "and 91.9 % / 83.8 % for alpha = 90 / 0, against its one mapping grid):", "",
              "| alpha | part | paper alpha' reduction | ours: PBPM / mapping: reduction "
              "| paper Qt std reduction | ours: PBPM / mapping: reduction |",
              "| ---: | :--- | ---: | ---: | ---: | ---: |"]
    paper_red = {90: {"interior": (80.5, 91.9), "full": (40.4, 19.8)},
                 0: {"interior": (58.4, 83.8), "full": (49.7, 38.5)}}
    for alpha in (90, 0):
        for part in ("interior", "full"):
            a, q = reductions(("roof", "pbpm", 2.0, alpha), ("roof", "mapping", 2.0, alpha), part)
            pa, pq = paper_red[alpha][part]
            lines.append(f"| {alpha} | {part} | {pa:.1f}% | {a} | {pq:.1f}% | {q} |")
    lines += ["", "*Differs:* paper boundary trimmed by hand, ours cut automatically (short cut rods in "
              "the full grid); our roof is a reconstruction (ellipsoid cap 40 x 26 m, rise 4 m); the "
              "paper's mapping grid has no stated direction, so we map at both alphas; model 2 (the "
              "built grid) has no counterpart. `mode=\"paper\"` fixes each ring once relaxed (the "
              "paper's procedure); the default also lets the previous ring move and relaxes all nodes "
              "at the end.", ""]
    lines += [picture("grid", ("roof", "pbpm", 2.0, 0), "roof_pbpm_R2_a0.png", "roof: PBPM R = 2 m, alpha = 0 (ours)"),
              "",
              picture("grid", ("roof", "mapping", 2.0, 0), "roof_mapping_R2_a0.png",
                      "roof: mapping baseline (tri lattice) R = 2 m, alpha = 0"),
              "",
              picture("rods", ("roof", "pbpm", 2.0, 0), "roof_pbpm_R2_a0_rods.png",
                      "roof: PBPM R = 2 m, alpha = 0, rod lengths"),
              ""]
    return lines


def _total_length(alpha):
    run = RUNS.get(("roof", "pbpm", 2.0, alpha))
    ours = _num(run.report.full.total_rod_length, 1) if run and run.ok else "-"
    return f"alpha = {alpha}: paper {ROOF_COUNTS_PAPER[alpha][3]} m, ours {ours} m"


def cbpm_section(name, R):
    titles = {"random_surface": "Tables 4 and 5: the random surface, CBPM (case 4.2.1)",
              "admirant": "Table 6: the Admirant entrance building, CBPM (case 4.2.2)",
              "parabolic": "Table 7: the parabolic shell, CBPM (case 4.2.3)"}
    table = {"random_surface": "Table 4/5", "admirant": "Table 6", "parabolic": "Table 7"}[name]
    model = {"random_surface": {("quad", 90): "model 9", ("tri", 90): "model 10", ("quad", 60): "model 11",
                                ("tri", 60): "model 12"},
             "admirant": {("quad", 90): "model 13", ("tri", 90): "model 15", ("quad", 60): "model 17",
                          ("tri", 60): "model 18"}}.get(name, {})
    lines = [f"## {titles[name]}", "",
             f"`builders.{'random_surface' if name == 'random_surface' else name}()`, R = {R:g} m, "
             "`wg.cbpm(surface, R, curves=Curve.plane_sections(surface, surface.centroid_point(), "
             "angle=90 or 60), triangulate=...)` (trimmed). Q is Qq for quads, Qt for triangles; "
             "triangulated grids count their diagonals against R, as the paper does. Mapping rows: "
             "squares (90) / equilateral triangles (60) from `baselines.mapping`, and, built in this "
             "script from the same projection, the squares triangulated (tri 90) and 60-degree "
             "rhombi (quad 60), so each CBPM grid meets a mapping grid of the same lattice.", "",
             HEADER]
    for angle in (90, 60):
        for kind in ("quad", "tri"):
            case = f"{kind} {angle}"
            p = CBPM_PAPER[(name, angle, kind)]
            if any(p):
                lines.append(paper_row(case, f"paper {table} {model.get((kind, angle), '')}".rstrip(), p))
            lines.append(our_row(case, (name, "cbpm", kind, angle)))
            if name == "admirant" and angle == 90:
                mp = ADMIRANT_MAPPING_PAPER[kind]
                lines.append(paper_row(f"mapping {case}", f"paper Table 6 model {14 if kind == 'quad' else 16}", mp))
            lines.append(our_row(f"mapping {case}", (name, "mapping", kind, angle), "ours, mapping"))
    lines.append("")
    lines += reduction_table(name)
    lines += ["", "*Differs:* paper boundary trimmed by hand, ours cut automatically; " + SCENE_NOTES[name], ""]
    main = (name, "cbpm", "quad", 90)
    lines += [picture("grid", main, f"{name}_cbpm_quad90.png", f"{name}: CBPM quads, 90 deg, R = {R:g} m (ours)"),
              "",
              picture("grid", (name, "mapping", "quad", 90), f"{name}_mapping_quad90.png",
                      f"{name}: mapping baseline, squares, R = {R:g} m"),
              ""]
    if name in EXTRA_PICTURES:
        kind, angle = EXTRA_PICTURES[name]
        lines += [picture("grid", (name, "cbpm", kind, angle), f"{name}_cbpm_{kind}{angle}.png",
                          f"{name}: CBPM {'triangulated' if kind == 'tri' else 'quads'}, {angle} deg, "
                          f"R = {R:g} m (ours)"), ""]
    lines += [picture("rods", main, f"{name}_cbpm_quad90_rods.png",
                      f"{name}: CBPM quads, 90 deg, rod lengths"), ""]
    return lines


EXTRA_PICTURES = {"random_surface": ("tri", 60), "parabolic": ("quad", 60)}

SCENE_NOTES = {
    "random_surface": ("our random surface is a guess at the paper's Fig. 11 (Gaussian bumps, 4 m relief "
                       "over 40 x 40 m, seed 7), mild enough that our mapping grid is already "
                       "near-uniform on it; the paper has no mapping grid for this case."),
    "admirant": ("our shell is a reconstruction (40 m long, sections shrinking to 20-25 % at the ends, "
                 "bulging over its base); the paper's mapping rows are its map-guideline method, ours a "
                 "projection from above that misses the walls under the bulge (coverage ~0.5); paper "
                 "row 15 says alpha = 60, the text reads it as the 90-degree grid triangulated, and we "
                 "list it there."),
    "parabolic": ("our shell is z = 10 (1 - (x/15)^2)(1 - (y/15)^2) over 30 x 30 m, a guess; Table 7 "
                  "itself is missing from the paper's text, which quotes only CBPM's alpha' / Q std at "
                  "90 degrees and the reductions against mapping, without saying quad or triangulated, "
                  "so we set them beside both."),
}


def reduction_table(name):
    lines = [f"**CBPM against mapping on {name}**: alpha' and Q std of CBPM / of the mapping grid "
             "of the same lattice, and the reduction (positive: CBPM is more uniform; the paper's "
             "figures are full-grid ones):", "",
             "| grid | paper alpha' reduction | ours full | ours interior "
             "| paper Q std reduction | ours full | ours interior |",
             "| :--- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for angle in (90, 60):
        for kind in ("quad", "tri"):
            key, base = (name, "cbpm", kind, angle), (name, "mapping", kind, angle)
            af, qf = reductions(key, base, "full")
            ai, qi = reductions(key, base, "interior")
            pa = pq = ""
            if name == "parabolic":
                pa, pq = (f"{v:.1f}%" for v in PARABOLIC_REDUCTIONS_PAPER[angle])
            elif name == "admirant" and angle == 90:
                # quad 13 vs 14: the text's 78.67 % and 86.9 %; tri 15 vs 16: from Table 6 (not in the text)
                pa, pq = ("78.67%", "86.9%") if kind == "quad" else ("49.8%", "32.3%")
            lines.append(f"| {kind} {angle} | {pa} | {af} | {ai} | {pq} | {qf} | {qi} |")
    if name == "parabolic":
        a90, q90 = PARABOLIC_CBPM_90_PAPER
        ra, rq = PARABOLIC_REDUCTIONS_PAPER[90]
        lines += ["", f"The paper's CBPM at 90 degrees: alpha' = {a90}, Q std = {q90}; with its "
                  f"reductions its mapping grid had alpha' = {a90 / (1 - ra / 100):.3f} and Q std = "
                  f"{q90 / (1 - rq / 100):.3f} (derived)."]
    if name == "admirant":
        lines += ["", "Admirant, the text's other figures: CBPM tri 60 has a Q std 57.6 % below tri 90 "
                  f"(ours: {pct(_own_reduction('admirant'))}); shares within 1 cm: paper CBPM quad 88.5 %, "
                  "tri > 60 %, mapping quad 13.4 %, tri 9.3 % (ours in the table's first share)."]
    return lines


def _own_reduction(name):
    a, b = RUNS.get((name, "cbpm", "tri", 60)), RUNS.get((name, "cbpm", "tri", 90))
    if not (a and b and a.ok and b.ok):
        return None
    return reduction(a.report.full.qt_std, b.report.full.qt_std)


def untouched_alpha(run):
    """alpha' and count of the rods the trimming left alone: neither end on the surface boundary
    (within 1e-4 R: cut ends, boundary nodes, inside nodes snapped onto it by a merge), not a
    boundary rod. Between the full grid and the interior; (None, 0) without such rods."""
    g = run.grid
    on_edge = np.asarray(SURFACES[run.key[0]].distance_to_boundary(g.nodes)).reshape(-1) < 1e-4 * g.R
    keep = ~on_edge[g.rods].any(axis=1) & ~np.asarray(g.boundary_rods, dtype=bool)
    lengths = g.rod_lengths[keep]
    if not len(lengths):
        return None, 0
    return float(lengths.std() / lengths.mean()), int(keep.sum())


def observations():
    """Remarks computed from this run's numbers (what the tables alone do not say)."""
    out = []
    ok = {k: r for k, r in RUNS.items() if r.ok}

    # 1. the full-grid figures are the trimming's
    parts = []
    for key in (("roof", "pbpm", 2.0, 0), ("random_surface", "cbpm", "quad", 90), ("admirant", "cbpm", "quad", 90),
                ("parabolic", "cbpm", "quad", 90), ("parabolic", "mapping", "quad", 90)):
        if key in ok:
            run = ok[key]
            a, n = untouched_alpha(run)
            parts.append(f"{run.label}: full {run.report.full.alpha_prime:.4f}, the {n} of {run.report.full.rods} "
                         f"rods not touching the boundary {_num(a, 4)}, interior {run.report.interior.alpha_prime:.4f}")
    if parts:
        out.append("**Full-grid alpha' is set by the automatic trim.** Rods cut at the boundary and rods "
                   f"of inside nodes that the trim snaps onto the boundary (merge = {MERGE} R: up to about "
                   "+45 % long, the red rods along the edges in the pictures) dominate it; without "
                   "them the figure drops to near the interior's: " + "; ".join(parts) + ". The paper's "
                   "full-grid figures come from a hand-cleaned boundary, so our full-grid columns (and "
                   "the full-grid reductions) are not like-for-like; the interior ones are.")

    # 2. where the mapping lattice fits the boundary exactly
    fits = [r.label for k, r in ok.items() if k[1] == "mapping" and len(r.grid.boundary_faces) == 0]
    if fits:
        text = "The mapping grid fits the boundary exactly (no clipped face) in: " + ", ".join(fits) + "."
        if any(label.startswith("parabolic") for label in fits):
            text += (" On the parabolic shell the 30 m square footprint is 12 x 2.5 m and z = 0 along the "
                     "whole boundary, so the projected squares have no cut rods at all, while CBPM's "
                     "spacing along the surface is cut at the edges: this alone makes CBPM's full-grid "
                     "alpha' look worse than mapping's there.")
        out.append(text)

    # 3. coverage of the mapping baseline
    low = [f"{r.label} {r.report.coverage:.2f}" for r in ok.values()
           if r.report.coverage is not None and r.report.coverage < COVERAGE_MIN]
    if low:
        out.append("Coverage below 0.99: " + ", ".join(low) + ". The Admirant shell bulges over its base, "
                   "and a projection from above (`baselines.mapping`'s default direction) ends at the "
                   "silhouette: about half of the surface (the walls under the bulge) gets no grid, and "
                   "the figures of these mapping rows describe only the upper half. The paper's "
                   "map-guideline grids (rows 14, 16) cover the whole shell; our Admirant mapping rows "
                   "are therefore not a fair stand-in for them.")

    # 4. CBPM rods are exactly R; shape quality is where the claims differ
    worse, compared = [], 0
    for k, r in ok.items():
        if k[1] == "cbpm":
            base = ok.get((k[0], "mapping", k[2], k[3]))
            if base is None:
                continue
            a, b = q_figures(r.report.interior, r.grid)[1], q_figures(base.report.interior, base.grid)[1]
            if a is None or b is None or max(a, b) < NEGLIGIBLE:
                continue
            compared += 1
            if a > 1.05 * b:  # more than 5 % worse
                worse.append(f"{r.label} {a:.4f} vs {b:.4f}")
    out.append("CBPM's interior quad rods are R to float precision (interior alpha' 0.0000: each node "
               "sits at R from both its predecessors), which is where its interior alpha' reductions "
               "of ~100 % come from. Its interior shape quality is more than 5 % worse than the "
               f"mapping grid's in {len(worse)} of the {compared} cases where Q std is not ~0"
               + (": " + ", ".join(worse) if worse else "") + " (interior Q std, CBPM vs "
               "mapping): a net of equal rods must shear on a doubly curved surface, and our "
               "mapping grids are milder than the paper's (on the parabolic shell the paper's mapping "
               "had alpha' ~0.29 and Q std ~0.076, derived from its text; ours 0.14 and 0.026). So "
               "the paper's Q std reductions (72.4 %, 56.0 %, 86.9 %) are not reproduced on our "
               "surfaces. Its alpha' reductions are (exceeded) in the interior of the quad grids; "
               "the triangulated grids' alpha' is set by their diagonals (sqrt(2) R at 90 degrees, "
               "free at 60) and lands near the mapping's.")

    # 5. the roof's 1 cm share: the tolerance objective against the squares
    run = ok.get(("roof", "pbpm", 2.0, 0))
    out += [text for text in [squares_observation(ok)] if text]
    if run:
        counts, f, g = ROOF_COUNTS_PAPER[0], run.report.full, run.grid
        out.append(f"Roof counts at R = 2 m, alpha = 0: ours {f.nodes} nodes / {f.rods} rods / "
                   f"{f.faces} + {len(g.boundary_faces)} faces / {f.total_rod_length:.0f} m against the "
                   f"paper's {counts[0]} / {counts[1]} / {counts[2]} / {counts[3]:.0f} m: our trim puts a "
                   "node wherever a rod crosses the boundary and runs boundary rods along it, which the "
                   "paper's hand-made boundary (and its Table 3 counts) may not; our roof is also only a "
                   "reconstruction of its size.")

    # 6. rod_rest precision quirk
    mixed = [r.label for r in ok.values()
             if 0 < np.ptp(r.grid.rod_rest) < 1e-6 * r.grid.R]
    if mixed:
        out.append("Library quirk: in " + ", ".join(mixed) + " `grid.rod_rest` mixes R in float32 (grown "
                   "rods) and float64 (the trim's boundary rods), 1e-7 m apart (R = 2.1 m is not exact in float32), so `plot_rod_lengths` "
                   "takes the targets for size control and draws l - target instead of l. Harmless for "
                   "the figures; worth a fix in warpgrid (not in this script).")
    out.append("Each picture scales its colours to its own rods (99th percentile of |l - R| / R), so "
               "compare colours within a picture, not across pictures.")
    return out


def anomalies():
    """Everything that looks wrong, found in the numbers, not written by hand."""
    out = []
    for run in RUNS.values():
        if not run.ok:
            out.append(f"**{run.label}: failed** ({run.error}).")
            continue
        r = run.report
        if r.coverage is None or r.coverage < COVERAGE_MIN:
            out.append(f"{run.label}: coverage {_num(r.coverage, 4)} (< {COVERAGE_MIN}).")
        figures = [r.full.rod_mean, r.full.alpha_prime, *q_figures(r.full, run.grid),
                   r.interior.rod_mean, r.interior.alpha_prime, *q_figures(r.interior, run.grid)]
        if any(v is None or not math.isfinite(v) for v in figures):
            out.append(f"{run.label}: a figure is missing or NaN ({figures}).")
        if r.max_surface_distance is not None and r.max_surface_distance > 1e-3 * r.R:
            out.append(f"{run.label}: a node lies {r.max_surface_distance:.4f} m off the surface.")
        if r.interior.faces == 0:
            out.append(f"{run.label}: no interior face.")
        meta = run.grid.meta
        folds = meta.get("folds") or []
        if folds:
            out.append(f"{run.label}: {len(folds)} fold(s) reported by the growth.")
        stops = [s for s in meta.get("stops", []) if isinstance(s, dict) and s.get("reason") != "off_surface"]
        if stops:
            out.append(f"{run.label}: {len(stops)} branch stop(s) other than leaving the surface.")
        for w in run.warnings:
            out.append(f"{run.label}: warning: {w}")
    for name, size in PICTURE_SIZES.items():
        if size > 300:
            out.append(f"picture {name} is {size:.0f} kB (> 300 kB).")
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=OUT, help="the report to write (default benchmarks/PAPER.md)")
    args = parser.parse_args()
    wp.config.log_level = 30
    wp.config.quiet = True
    wp.init()
    started = time.perf_counter()
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    PICTURES.mkdir(parents=True, exist_ok=True)
    for old in PICTURES.glob("*.png"):
        old.unlink()

    run_roof()
    for name, R in CBPM_SCENES:
        run_cbpm_scene(name, R)
    runs_seconds = time.perf_counter() - started

    print("report and pictures", flush=True)
    body = roof_section()
    for name, R in CBPM_SCENES:
        body += cbpm_section(name, R)
    body += table2_section(RUNS)
    found = anomalies()
    total = time.perf_counter() - started

    command = "cd " + str(HERE.parent) + " && python benchmarks/paper_tables.py" + (
        f" --out {args.out}" if args.out != OUT else "")
    head = ["# warpgrid against the paper's case studies", "",
            "Generated by `benchmarks/paper_tables.py`; overwritten on every run.", "",
            f"- date: {stamp}",
            f"- machine: {machine()}",
            f"- command: `{command}`",
            f"- total run time: {total:.0f} s ({len(RUNS)} grids in {runs_seconds:.0f} s, the rest "
            f"evaluation and {len(PICTURE_SIZES)} pictures)",
            "- paper: *A novel progressive grid generation method for free-form grid structure design "
            "and case studies* (PBPM and CBPM), Tables 1-7 and the text of 3.3 and 4.2.",
            "",
            "Every table sets the paper's numbers (plain rows) beside ours (**ours** rows): full grid, "
            "and in parentheses the interior (the paper's parentheses: its grid after culling the "
            "boundary; ours: faces whose nodes all lie >= R from the surface boundary). " + COMMON_NOTE
            + " Shares within "
            "mu are over all rods of the full grid, as the paper's Tables 2 and 4. Coverage is the "
            "share of the surface's area under the grid's faces (1 = the whole surface; bold when "
            f"< {COVERAGE_MIN}). Times are the grid generation alone, on this CPU.", "",
            "Pictures: rods coloured by (l - R) / R (blue short, red long, dark grey on target), "
            "boundary rods near-black; rod length histograms with the rods within mu in green.", ""]
    tail = ["## Observations", ""] + [f"- {o}" for o in observations()] + ["", "## Anomalies found in the numbers", ""]
    tail += [f"- {a}" for a in found] if found else ["- none: every run finished, coverage >= 0.99, no NaN."]
    tail += [""]
    text = "\n".join(head + body + tail) + "\n"
    args.out.write_text(text)
    print(f"wrote {args.out} ({len(text)} characters), {len(PICTURE_SIZES)} pictures in {PICTURES}; "
          f"total {total:.0f} s", flush=True)


if __name__ == "__main__":
    main()
