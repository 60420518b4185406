"""The recordings a user opens in a viewer: the roof demo (`warpgrid demo`: PBPM on the paper's
roof) and the Admirant shell (CBPM), grown with a recorder, validated with pxr.UsdValidation and
read back with pxr: the final grid at default time, stable node ids across renumbering, rod
colours by (l - l0) / l0, the growth surface, exact labels and counts, and the file's size."""

from importlib import resources

import numpy as np
import pytest
from pxr import Usd, UsdGeom
from stages import flat_color, validation_errors

from warpgrid.boundary import inside
from warpgrid.scene import Scene
from warpgrid.usd import UsdRecorder, read_frame, read_metadata, read_node_ids, read_time_codes
from warpgrid.usd.style import ROD_PALETTE, STATE_FIXED, rod_color_index, rod_deviation

DEFAULT = Usd.TimeCode.Default()
BEFORE_BYTES = 9_533_653
"""The roof demo's grid.usdc before the viewer work (commit 565413b, `warpgrid demo`): rods at
every time code, no colours."""


def record(scene_file, path):
    with resources.as_file(resources.files("warpgrid.scenes") / scene_file) as scene_path:
        scene = Scene.load(scene_path)
    with UsdRecorder(path, every=scene.record_every) as recorder:
        grid, surface = scene.run(recorder=recorder)
    return path, grid, surface


@pytest.fixture(scope="module")
def roof(tmp_path_factory):
    return record("roof.toml", tmp_path_factory.mktemp("roof") / "grid.usdc")


@pytest.fixture(scope="module")
def admirant(tmp_path_factory):
    return record("admirant.toml", tmp_path_factory.mktemp("admirant") / "grid.usdc")


@pytest.fixture(params=["roof", "admirant"])
def recording(request):
    return request.getfixturevalue(request.param)


def test_recordings_validate(recording):
    path, _, _ = recording
    assert validation_errors(path) == []


def test_default_time_holds_the_final_grid(recording):
    path, grid, _ = recording
    nodes, rods, faces = read_frame(path, DEFAULT)
    np.testing.assert_array_equal(nodes, grid.nodes.astype(np.float32))
    np.testing.assert_array_equal(rods, grid.rods)
    assert [f.tolist() for f in faces] == [*grid.faces.tolist(), *(f.tolist() for f in grid.boundary_faces)]
    np.testing.assert_array_equal(read_node_ids(path, DEFAULT), grid.node_ids)
    # ... and the last time code is the same grid
    last = read_time_codes(path)[-1]
    np.testing.assert_array_equal(read_frame(path, last)[0], nodes)
    np.testing.assert_array_equal(read_node_ids(path, last), grid.node_ids)


def test_labels_and_counts_are_exact(roof, admirant):
    for (path, grid, _), rounds, first, last in ((roof, "rings", [], ["final relaxation", "trim"]),
                                                  (admirant, "fronts", ["base curves"], ["trim"])):
        meta = read_metadata(path)
        per_round = grid.meta[rounds]
        word = "ring" if rounds == "rings" else "front"
        assert meta["round_labels"] == first + [f"{word} {r['ring']}" for r in per_round] + last
        # every relaxation iteration recorded, one time code each; the base curves and the trim
        # have their own time codes, which are no iterations
        assert meta["iterations"] == grid.meta["iterations"]
        assert meta["frames"] == grid.meta["iterations"] + len(first) + 1 == len(read_time_codes(path))
        assert meta["final_frame"] == meta["frames"] - 1
        starts = np.cumsum([0] + [r["iterations"] for r in per_round]) + len(first)
        assert meta["round_starts"][: len(first)] == list(range(len(first)))
        assert meta["round_starts"][len(first): len(first) + len(per_round)] == starts[:-1].tolist()
        assert meta["round_starts"][-1] == meta["final_frame"]
        stage = Usd.Stage.Open(str(path))
        assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, meta["frames"] - 1)
        assert meta["rod_tolerance"] == pytest.approx(0.02 * grid.R)


def positions_by_id(path, t):
    nodes, _, _ = read_frame(path, t)
    return dict(zip(read_node_ids(path, t).tolist(), nodes, strict=True))


def test_ids_follow_the_nodes_through_renumbering(recording):
    path, grid, _ = recording
    stage = Usd.Stage.Open(str(path))
    state = stage.GetPrimAtPath("/World/Grid/Nodes").GetAttribute("primvars:warpgrid:state")
    meta = read_metadata(path)
    renumbered = 0
    # at each new round, a node fixed in it has not moved since the last frame, found by its id,
    # wherever its row went
    for start in meta["round_starts"][1:-1]:
        before, after = positions_by_id(path, start - 1), positions_by_id(path, start)
        ids = read_node_ids(path, start)
        fixed = ids[np.asarray(state.Get(start)) == STATE_FIXED]
        assert all(np.array_equal(after[i], before[i]) for i in fixed if i in before)
        rows_before = read_node_ids(path, start - 1)
        n = min(len(rows_before), len(ids))
        renumbered += int(np.any(rows_before[:n] != ids[:n]))
    # the trim renumbers the rows; the nodes it keeps keep their ids and places, but for boundary
    # nodes: an inside node snapped onto the boundary moves less than the merge distance, and the
    # boundary fit (methods.run.MERGE, boundary.spacing) slides boundary nodes along the boundary
    t = meta["final_frame"]
    before, after = positions_by_id(path, t - 1), positions_by_id(path, t)
    common = sorted(set(before) & set(after))
    moved = np.array([np.linalg.norm(after[i] - before[i]) for i in common])
    on_boundary = np.zeros(len(grid.nodes), dtype=bool)
    on_boundary[grid.rods[grid.boundary_rods].ravel()] = True
    index = {int(i): k for k, i in enumerate(grid.node_ids)}
    inner = np.array([not on_boundary[index[i]] for i in common])
    assert np.mean(moved == 0.0) > 0.8 and np.all(moved[inner] == 0.0)
    assert moved.max() <= grid.R
    rows = read_node_ids(path, t - 1)
    assert np.any(rows[: len(grid.node_ids)] != grid.node_ids[: len(rows)])  # rows moved: a renumbering
    if grid.method == "pbpm":
        assert renumbered > 0  # nodes dropped during the growth (the roof's outer rings) shift the rows


def test_rod_colours_match_the_deviation(recording):
    path, grid, _ = recording
    stage = Usd.Stage.Open(str(path))
    rods = stage.GetPrimAtPath("/World/Grid/Rods")
    rest = np.asarray(rods.GetAttribute("primvars:warpgrid:restLength").Get(DEFAULT))
    np.testing.assert_allclose(rest, grid.rod_rest, rtol=1e-6)
    want = np.array(ROD_PALETTE)[rod_color_index(rod_deviation(grid.nodes, grid.rods, grid.rod_rest))]
    np.testing.assert_allclose(flat_color(stage, "/World/Grid/Rods", DEFAULT), want, atol=1e-6)
    # at each key of the animation, the colours of that time code's rods
    keys = rods.GetAttribute("points").GetTimeSamples()
    for t in keys[:: max(1, len(keys) // 12)]:
        nodes, r, _ = read_frame(path, t)
        rest_t = np.asarray(rods.GetAttribute("primvars:warpgrid:restLength").Get(t))
        want = np.array(ROD_PALETTE)[rod_color_index(rod_deviation(nodes, r, rest_t))]
        np.testing.assert_allclose(flat_color(stage, "/World/Grid/Rods", t), want, atol=1e-6)


def test_growth_surface_is_shown_while_the_grid_grows(recording):
    path, _, surface = recording
    stage = Usd.Stage.Open(str(path))
    band = UsdGeom.Mesh.Get(stage, "/World/GrowthSurface")
    shown = np.asarray(band.GetPointsAttr().Get())
    assert len(shown) > 0 and len(band.GetFaceVertexCountsAttr().Get()) > 0
    final = read_metadata(path)["final_frame"]
    visibility = band.GetVisibilityAttr()
    assert [visibility.Get(t) for t in (0, final - 1)] == ["inherited", "inherited"]
    assert visibility.Get(final) == visibility.Get(DEFAULT) == "invisible"
    # the band lies beyond the true surface's edge: its faces' centres are not on the surface
    offset = band.GetPrim().GetAttribute("warpgrid:displayOffset").Get()
    true = shown + offset * np.asarray(band.GetNormalsAttr().Get())
    centres = true[np.asarray(band.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)].mean(axis=1)
    assert not inside(centres, surface, 1.0).any()


def test_roof_recording_is_at_most_a_third_of_the_old_size(roof):
    path, grid, _ = roof
    assert len(read_time_codes(path)) == grid.meta["iterations"] + 1  # every iteration still recorded
    size = path.stat().st_size
    assert size <= BEFORE_BYTES / 3, f"{size / 1e6:.2f} MB"
