"""PBPM end to end: exact on a plane, regular on a cap, deterministic, recorded, and loud on bad input."""

import math

import numpy as np
import pytest
import trimesh
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.usd import read_frame, read_rounds, read_time_codes


@pytest.fixture(scope="module")
def plane():
    return builders.plane(size=(24.0, 24.0))


@pytest.fixture(scope="module")
def cap():
    return builders.sphere_cap(radius=30.0, footprint_radius=12.0)


@pytest.mark.parametrize("mode", ["paper", "default"])
def test_plane_gives_an_exact_equilateral_lattice(plane, mode, device):
    grid = wg.pbpm(plane, 2.0, mode=mode, trim=False, device=device)
    report = wg.evaluate(grid, plane)
    assert report.full.alpha_prime < 1e-4
    assert abs(report.full.rod_mean - 2.0) < 1e-4
    assert report.full.qt_mean > 0.9999
    assert report.interior.regular_valence_share == 1.0
    assert len(grid.nodes) > 100


def test_alpha_turns_the_first_ring(plane):
    for alpha in (0.0, 90.0, 30.0):
        grid = wg.pbpm(plane, 2.0, alpha=alpha, max_rings=1)
        centre = grid.nodes[grid.rounds == 0][0]
        first = grid.nodes[(grid.lattice[:, 0] == 1) & (grid.lattice[:, 1] == 0)][0]
        angle = math.degrees(math.atan2(first[1] - centre[1], first[0] - centre[0]))
        assert abs((angle - alpha + 180) % 360 - 180) < 1e-3


def test_sphere_cap_has_a_valence_six_interior_on_the_surface(cap):
    grid = wg.pbpm(cap, 2.0)
    report = wg.evaluate(grid, cap)
    assert report.interior.regular_valence_share == 1.0
    assert report.interior.alpha_prime < 0.02
    assert report.interior.qt_mean > 0.99
    assert report.max_surface_distance < 0.005
    assert not grid.meta["folds"]


def test_same_inputs_and_seed_give_the_same_grid(cap, device):
    a = wg.pbpm(cap, 2.5, seed=3, max_rings=4, device=device)
    b = wg.pbpm(cap, 2.5, seed=3, max_rings=4, device=device)
    np.testing.assert_array_equal(a.nodes, b.nodes)
    np.testing.assert_array_equal(a.rods, b.rods)
    np.testing.assert_array_equal(a.faces, b.faces)


def test_paper_mode_fixes_each_ring_once_relaxed(cap):
    """In the paper's mode an older ring never moves again: growing one more ring leaves it as it was."""
    three = wg.pbpm(cap, 2.5, mode="paper", max_rings=3, trim=False)
    four = wg.pbpm(cap, 2.5, mode="paper", max_rings=4, trim=False)
    np.testing.assert_array_equal(four.nodes[: len(three.nodes)], three.nodes)
    default = wg.pbpm(cap, 2.5, max_rings=4, trim=False)
    assert not np.array_equal(default.nodes[: len(three.nodes)], three.nodes)


def test_arithmetic_sizing_lengthens_rods_ring_by_ring(plane):
    grid = wg.pbpm(plane, 2.0, mode="paper", sizing=wg.sizing.arithmetic(0.1), max_rings=4, trim=False)
    lengths = grid.rod_lengths
    outer = grid.rounds[grid.rods].max(axis=1)
    for k in range(1, 5):
        np.testing.assert_allclose(grid.rod_rest[outer == k], 2.0 * (1 + 0.1 * (k - 1)), rtol=1e-6)
    # the rods of ring 1 (spokes and hexagon) are all R; later rings get longer
    np.testing.assert_allclose(lengths[outer == 1], 2.0, rtol=1e-4)
    assert lengths[outer == 4].mean() > lengths[outer == 2].mean() * 1.1


def test_user_sizing_function_is_used(plane):
    grid = wg.pbpm(plane, 2.0, mode="paper", sizing=lambda k: 1.5 if k == 1 else 1.0, max_rings=1)
    np.testing.assert_allclose(grid.rod_lengths, 3.0, rtol=1e-4)


def test_usd_recording_replays_the_growth(cap, tmp_path):
    path = tmp_path / "cap.usdc"
    with wg.UsdRecorder(path) as recorder:
        grid = wg.pbpm(cap, 2.5, recorder=recorder, max_rings=4)
    times = read_time_codes(path)
    assert len(times) >= grid.meta["iterations"]
    nodes, rods, faces = read_frame(path, times[-1])
    np.testing.assert_allclose(nodes, grid.nodes, atol=1e-4)
    np.testing.assert_array_equal(rods, grid.rods)
    for t in times[:: max(1, len(times) // 25)] + [times[-1]]:
        nodes, rods, faces = read_frame(path, t)
        assert rods.size == 0 or rods.max() < len(nodes)
        assert len(faces) == 0 or np.max(faces) < len(nodes)
    labels = [label for label, _ in read_rounds(path)]
    assert labels[:4] == ["ring 1", "ring 2", "ring 3", "ring 4"]
    assert labels[-2:] == ["final relaxation", "trim"]


def test_bad_input_gets_a_clear_error(plane):
    with pytest.raises(ValueError, match="R must be > 0"):
        wg.pbpm(plane, 0.0)
    with pytest.raises(ValueError, match="R must be > 0"):
        wg.pbpm(plane, -1.0)
    with pytest.raises(ValueError, match="more than R"):
        wg.pbpm(plane, 2.0, center=(0.0, 0.0, 5.0))
    with pytest.raises(ValueError, match="mode"):
        wg.pbpm(plane, 2.0, mode="fast")
    with pytest.raises(wg.GridError, match="Surface"):
        wg.pbpm(trimesh.creation.box(), 2.0)
    with pytest.raises(ValueError, match="eta"):
        wg.RelaxSettings(eta=0.9)


def test_empty_mesh_is_refused():
    with pytest.raises(ValueError, match="(?i)empty|no faces|no vertices"):
        wg.Surface.from_trimesh(trimesh.Trimesh())


def test_roof_scene_meets_the_quality_bar():
    """The paper's case 3.3 at R = 2 m: interior alpha' <= 0.012, Qt >= 0.995, valence 6, on the surface."""
    roof = builders.roof()
    grid = wg.pbpm(roof, 2.0)
    report = wg.evaluate(grid, roof)
    assert report.interior.alpha_prime <= 0.012
    assert report.interior.qt_mean >= 0.995
    assert report.interior.regular_valence_share == 1.0
    assert report.max_surface_distance <= 0.005
    assert 200 <= len(grid.nodes) <= 320  # the paper's model: about 270 nodes


# The paper's Table 2 (models 3-8: the roof at R = 1.5, 2, 3 m, alpha = 90 and 0): shares of all
# rods within 1 / 3 / 5 / 8 cm.
PAPER_TABLE_2 = {(1.5, 0): (0.631, 0.703, 0.774, 0.849), (1.5, 90): (0.647, 0.713, 0.786, 0.865),
                 (2.0, 0): (0.601, 0.638, 0.675, 0.738), (2.0, 90): (0.611, 0.642, 0.695, 0.751),
                 (3.0, 0): (0.524, 0.605, 0.609, 0.627), (3.0, 90): (0.539, 0.594, 0.612, 0.653)}
TOLERANCES = (0.01, 0.03, 0.05, 0.08)


@pytest.fixture(scope="module")
def roof():
    return builders.roof()


@pytest.fixture(scope="module")
def roof_runs(roof):
    """(R, alpha, objective) -> (grid, report) on the roof, grown once per module."""
    cache = {}

    def run(R, alpha, objective="tolerance", **kw):
        key = (R, alpha, objective, tuple(sorted(kw.items())))
        if key not in cache:
            grid = wg.pbpm(roof, R, alpha=alpha, objective=objective, **kw)
            cache[key] = grid, wg.evaluate(grid, roof)
        return cache[key]

    return run


@pytest.mark.parametrize(("R", "alpha"), sorted(PAPER_TABLE_2))
def test_the_tolerance_objective_beats_the_papers_table_2_on_the_roof(roof_runs, R, alpha):
    """Issue 12 (objective="tolerance"): all rods at every mu at or above the paper's Table 2 row,
    the interior within 1 cm >= 80 % at interior alpha' <= 0.008, coverage kept."""
    grid, report = roof_runs(R, alpha)
    for mu, share in zip(TOLERANCES, PAPER_TABLE_2[(R, alpha)], strict=True):
        assert report.full.tolerance_shares[mu] >= share, mu
    assert report.interior.tolerance_shares[0.01] >= 0.80
    assert report.interior.alpha_prime <= 0.008
    assert report.coverage >= 0.99
    assert grid.meta["objective"] == "tolerance" and grid.meta["boundary_fit"]["slid"] > 0


def test_the_squares_keep_the_lowest_spread(roof_runs):
    """objective="squared" (eq. 7, no boundary fit) is the paper's relaxation: every rod close to
    R, few exact (interior alpha' <= 0.0070, below the tolerance objective's, and far fewer rods
    within 1 cm)."""
    grid, report = roof_runs(2.0, 0, "squared", rod_tolerance=None)
    _, tolerance = roof_runs(2.0, 0)
    assert report.interior.alpha_prime <= min(0.0070, tolerance.interior.alpha_prime)
    assert report.interior.tolerance_shares[0.01] < tolerance.interior.tolerance_shares[0.01] - 0.2
    assert "boundary_fit" not in grid.meta and grid.meta["objective"] == "squared"


def test_the_cut_rods_weigh_little_in_the_final_relaxation(roof_runs):
    """At R = 3 m, alpha = 90 the rods beyond the boundary (cut by trimming) hold much of the
    interior's strain when they count in full (cut_weight=1): interior alpha' over 0.008; at the
    default weight the interior relaxes as if they were gone."""
    _, weighed = roof_runs(3.0, 90)
    _, full = roof_runs(3.0, 90, settings=wg.RelaxSettings(cut_weight=1.0))
    assert full.interior.alpha_prime > 0.008 >= weighed.interior.alpha_prime


def test_the_squares_are_the_default_and_the_papers(plane):
    """The squares by default (the tolerance objective's finer final relaxation costs 5.6x the
    time at 10k nodes) and in the paper's mode; the tolerance objective when asked."""
    assert wg.pbpm(plane, 2.0, trim=False, max_rings=2).meta["objective"] == "squared"
    assert wg.pbpm(plane, 2.0, mode="paper", trim=False, max_rings=2).meta["objective"] == "squared"
    assert wg.pbpm(plane, 2.0, trim=False, max_rings=2, objective="tolerance").meta["objective"] == "tolerance"


def test_the_tolerance_objective_needs_a_tolerance(plane):
    with pytest.raises(ValueError, match="rod_tolerance"):
        wg.pbpm(plane, 2.0, objective="tolerance", rod_tolerance=None)
    with pytest.raises(ValueError, match="objective"):
        wg.pbpm(plane, 2.0, objective="l1")


def test_on_a_plane_the_tolerance_objective_is_exact_too(plane):
    grid = wg.pbpm(plane, 2.0, trim=False, objective="tolerance")
    assert wg.evaluate(grid, plane).full.tolerance_shares[0.01] == 1.0


def test_the_objective_settles_the_rods_where_they_are_settled(cap):
    """Before a final relaxation the rings grow by the squares whatever the objective (the same
    rings), and the final relaxation uses the objective; without one each ring uses it."""
    runs = {(objective, final): wg.pbpm(cap, 2.5, objective=objective, final_relax=final, max_rings=4, trim=False)
            for objective in ("squared", "tolerance") for final in (True, False)}
    assert runs["squared", True].meta["rings"] == runs["tolerance", True].meta["rings"]
    assert not np.array_equal(runs["squared", True].nodes, runs["tolerance", True].nodes)
    assert runs["squared", False].meta["rings"] != runs["tolerance", False].meta["rings"]
