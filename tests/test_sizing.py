"""Size control (eqs. 16 and 17): the schedules' factors, their scene-file form, and the
curvature-driven schedule on surfaces whose curvature is known."""

import numpy as np
import pytest
from warpgrid.scenes import builders

import warpgrid as wg
from warpgrid.sizing import as_schedule


def test_series_factors():
    assert [wg.sizing.constant().factor(k) for k in (1, 5)] == [1.0, 1.0]
    assert [wg.sizing.arithmetic(0.1).factor(k) for k in (1, 2, 4)] == pytest.approx([1.0, 1.1, 1.3])
    assert [wg.sizing.geometric(1.2).factor(k) for k in (1, 2, 3)] == pytest.approx([1.0, 1.2, 1.44])
    assert wg.sizing.user(lambda k: 0.5 * k).factor(3) == 1.5


def test_scene_file_form_and_errors():
    assert as_schedule({"kind": "arithmetic", "step": 0.05}).factor(3) == pytest.approx(1.1)
    assert as_schedule(None).kind == "constant"
    with pytest.raises(ValueError, match="kind must be one of"):
        as_schedule({"kind": "spiral"})
    with pytest.raises(ValueError, match="bad parameters"):
        as_schedule({"kind": "geometric", "step": 2})
    with pytest.raises(ValueError, match="must be > 0"):
        wg.sizing.arithmetic(-1.0).factor(3)
    with pytest.raises(ValueError, match="ratio must be > 0"):
        wg.sizing.geometric(0.0)


def test_mean_abs_curvature_of_a_sphere_cap():
    cap = builders.sphere_cap(radius=30.0, footprint_radius=15.0)
    assert cap.mean_abs_curvature == pytest.approx(1 / 30.0, rel=0.02)


def test_curvature_schedule_shortens_rods_where_the_surface_bends_more():
    shell = builders.parabolic()
    schedule = wg.sizing.curvature(strength=1.0, k_min=0.05, k_max=20.0)  # no clipping here
    crown = shell.closest_point(np.array([[0.0, 0.0, 10.0]]))[0]
    flank = shell.closest_point(np.array([[13.0, 0.0, 2.0]]))[0]
    assert schedule.factor(3, points=crown, surface=shell) != schedule.factor(3, points=flank, surface=shell)
    ratio = shell.mean_curvature(crown)[0] / shell.mean_curvature(flank)[0]
    expected = schedule.factor(3, points=flank, surface=shell) / schedule.factor(3, points=crown, surface=shell)
    assert expected == pytest.approx(ratio, rel=1e-6)  # factor ~ 1 / local curvature
    # on a sphere the curvature is the same everywhere: no size change
    cap = builders.sphere_cap(radius=30.0, footprint_radius=15.0)
    assert schedule.factor(2, points=cap.centroid_point()[None], surface=cap) == pytest.approx(1.0, abs=0.03)


def test_pbpm_with_curvature_sizing_varies_its_rods():
    shell = builders.parabolic()
    grid = wg.pbpm(shell, 2.5, sizing=wg.sizing.curvature(k_min=0.2), trim=False, max_rings=4)
    rests = np.unique(np.round(grid.rod_rest, 6))
    assert len(rests) >= 3 and grid.meta["sizing"] == "curvature"
