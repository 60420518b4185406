"""warpgrid.usd.record: time-sampled USD recordings of a growing grid and static files, read back."""

import numpy as np
import pytest
from meshes import hex_patch
from pxr import Sdf, Usd, UsdGeom, UsdShade
from stages import flat_color, validation_errors

from warpgrid.grid import Grid
from warpgrid.usd import (
    UsdRecorder,
    read_frame,
    read_metadata,
    read_node_ids,
    read_rounds,
    read_time_codes,
    write_final_grid,
    write_grid,
)
from warpgrid.usd.style import (
    ROD_PALETTE,
    STATE_BOUNDARY,
    STATE_COLORS,
    STATE_FIXED,
    STATE_MOVING,
    rod_color_index,
    rod_deviation,
)

DEFAULT = Usd.TimeCode.Default()

# --------------------------------------------------------------------------- fixtures


def grow(path, *, every=1, iters=4, rounds=(0, 1, 2), **kwargs):
    """Record a growing patch; returns (recorder, list of the nodes passed per call)."""
    rng = np.random.default_rng(0)
    passed = []
    rec = UsdRecorder(path, every=every, **kwargs)
    surface = hex_patch(3)
    rec.set_surface(surface[0] * 1.2, surface[2])
    for k, radius in enumerate(rounds):
        nodes, rods, tris = hex_patch(radius)
        rec.begin_round(f"round{k}")
        for _ in range(iters):
            moved = nodes + 0.01 * rng.standard_normal(nodes.shape)
            moved[:, 2] = 0.1 * np.sin(moved[:, 0])
            rec.record(moved, rods, tris)
            passed.append(moved)
    rec.record(passed[-1], rods, tris, force=True)
    passed.append(passed[-1])
    rec.close()
    return rec, passed


def relaxing_patch(radius=2, iters=30, seed=0):
    """A patch settling smoothly (as a relaxation does): frames (T, N, 3), rods, triangles."""
    rng = np.random.default_rng(seed)
    nodes, rods, tris = hex_patch(radius)
    start = nodes + rng.normal(scale=0.3, size=nodes.shape)
    decay = np.exp(-np.arange(iters) / 5.0)[:, None, None]
    return nodes + decay * (start - nodes), rods, tris


def points_attr(stage, path="/World/Grid/Nodes"):
    return UsdGeom.PointBased(stage.GetPrimAtPath(path)).GetPointsAttr()


def rods_prim(stage):
    return UsdGeom.BasisCurves.Get(stage, "/World/Grid/Rods")


# --------------------------------------------------------------------------- recording


def test_hex_patch_fixture():
    assert [len(hex_patch(r)[0]) for r in (0, 1, 2)] == [1, 7, 19]
    assert [len(hex_patch(r)[2]) for r in (0, 1, 2)] == [0, 6, 24]


def test_recording_reads_back(tmp_path):
    path = tmp_path / "grow.usdc"
    rec, passed = grow(path)
    assert path.exists()
    assert rec.iterations == len(passed) == 13
    assert rec.frames == 13

    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/World")
    assert stage.GetStartTimeCode() == 0
    assert stage.GetEndTimeCode() == rec.frames - 1
    for p, schema in [
        ("/World/Surface", UsdGeom.Mesh),
        ("/World/GrowthSurface", UsdGeom.Mesh),
        ("/World/Grid", UsdGeom.Xform),
        ("/World/Grid/Nodes", UsdGeom.Points),
        ("/World/Grid/Rods", UsdGeom.BasisCurves),
        ("/World/Grid/Faces", UsdGeom.Mesh),
        ("/World/Looks/Grid", UsdShade.Material),
    ]:
        assert stage.GetPrimAtPath(p).IsA(schema), p
    curves = rods_prim(stage)
    assert curves.GetTypeAttr().Get() == UsdGeom.Tokens.linear
    assert curves.GetWrapAttr().Get() == UsdGeom.Tokens.nonperiodic
    # the grid is coloured through its displayColor; the surface is see-through
    bound = UsdShade.MaterialBindingAPI(curves.GetPrim()).ComputeBoundMaterial()[0]
    assert bound.GetPath() == Sdf.Path("/World/Looks/Grid")
    surface_look = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath("/World/Surface")).ComputeBoundMaterial()[0]
    assert surface_look.GetSurfaceOutput().GetConnectedSource()[0].GetInput("opacity").Get() < 1.0

    times = points_attr(stage).GetTimeSamples()
    assert times == [float(t) for t in range(rec.frames)]
    assert read_time_codes(path) == list(range(rec.frames))
    last = np.asarray(points_attr(stage).Get(times[-1]))
    np.testing.assert_array_equal(last, passed[-1].astype(np.float32))

    # the surface is static: no time samples anywhere on it
    surface = stage.GetPrimAtPath("/World/Surface")
    assert all(a.GetNumTimeSamples() == 0 for a in surface.GetAttributes())
    assert UsdGeom.Mesh(surface).GetDoubleSidedAttr().Get() is True
    assert len(UsdGeom.Mesh(surface).GetExtentAttr().Get()) == 2


def test_every_time_code_is_consistent(tmp_path):
    path = tmp_path / "grow.usdc"
    rec, passed = grow(path)
    stage = Usd.Stage.Open(str(path))
    nodes_prim, curves = UsdGeom.Points.Get(stage, "/World/Grid/Nodes"), rods_prim(stage)
    tolerance = read_metadata(path)["rod_tolerance"]
    # the scale: the first rods' median length (the patch's side, 1 m, jittered)
    assert tolerance == pytest.approx(0.02 * rec.scale) and rec.scale == pytest.approx(1.0, rel=0.02)
    keys = curves.GetPointsAttr().GetTimeSamples()
    counts = []
    for t in read_time_codes(path):
        nodes, rods, faces = read_frame(path, t)
        np.testing.assert_array_equal(nodes, passed[t].astype(np.float32))  # the nodes: exact, every time
        counts.append(len(nodes))
        assert rods.shape[1] == 2 and faces.shape[1] == 3
        assert rods.size == 0 or (0 <= rods.min() and rods.max() < len(nodes))
        assert faces.size == 0 or (0 <= faces.min() and faces.max() < len(nodes))
        # the rods: 2 points per rod, as a viewer interpolates them within the tolerance of the
        # nodes, on them at a key
        ends = np.asarray(curves.GetPointsAttr().Get(t)).reshape(-1, 3)
        assert len(ends) == 2 * len(rods)
        assert list(curves.GetCurveVertexCountsAttr().Get(t)) == [2] * len(rods)
        gap = np.linalg.norm(ends - nodes[rods.reshape(-1)], axis=1)
        assert gap.max(initial=0.0) <= (0.0 if t in keys else tolerance * (1 + 1e-5) + 1e-6)
        # faces: points are the nodes; counts add up to the index list
        mesh = UsdGeom.Mesh.Get(stage, "/World/Grid/Faces")
        assert len(mesh.GetPointsAttr().Get(t)) == len(nodes)
        assert sum(mesh.GetFaceVertexCountsAttr().Get(t)) == len(mesh.GetFaceVertexIndicesAttr().Get(t))
        # extents contain the nodes and the rods
        for prim, points in ((nodes_prim, nodes), (curves, ends)):
            lo, hi = np.asarray(prim.GetExtentAttr().Get(t))
            assert np.all(points >= lo - 1e-6) and np.all(points <= hi + 1e-6)
    assert counts == sorted(counts) and sorted(set(counts)) == [1, 7, 19]
    # widths are the scale's: constant, a value each
    assert len(nodes_prim.GetWidthsAttr().Get()) == 1 and nodes_prim.GetWidthsAttr().GetNumTimeSamples() == 0
    assert nodes_prim.GetWidthsAttr().Get()[0] > 3 * curves.GetWidthsAttr().Get()[0]


def test_topology_written_only_when_changed_and_rods_at_keys(tmp_path):
    frames, rods, tris = relaxing_patch()
    for tolerance, path in ((0.02, tmp_path / "keyed.usdc"), (0.0, tmp_path / "every.usdc")):
        with UsdRecorder(path, rod_tolerance=tolerance) as rec:
            rec.begin_round("settle")
            for x in frames:
                rec.record(x, rods, tris)
            rec.begin_round("more")
            for x in frames[-3:]:
                rec.record(x, rods[:-2], tris)
        stage = Usd.Stage.Open(str(path))
        curves, faces = stage.GetPrimAtPath("/World/Grid/Rods"), UsdGeom.Mesh.Get(stage, "/World/Grid/Faces")
        # two topologies; points on every frame, the rods at keys only
        assert curves.GetAttribute("curveVertexCounts").GetNumTimeSamples() == 2
        assert curves.GetAttribute("warpgrid:rodIndices").GetNumTimeSamples() == 2
        assert faces.GetFaceVertexIndicesAttr().GetNumTimeSamples() == 2
        assert faces.GetPointsAttr().GetNumTimeSamples() == rec.frames == len(frames) + 3
        keys = curves.GetAttribute("points").GetTimeSamples()
        if tolerance:
            # first and last frame of each topology, and a few between where the settling bends
            assert {0, len(frames) - 1, len(frames), rec.frames - 1} <= set(keys)
            assert len(keys) < rec.frames / 3
        else:
            assert len(keys) == rec.frames


def test_rounds_metadata_and_shown_frames(tmp_path):
    path = tmp_path / "grow.usdc"
    nodes, rods, tris = hex_patch(1)
    with UsdRecorder(path) as rec:
        assert rec.show(nodes[:1], None, None, label="seed") == 0
        rec.begin_round("round0")
        for _ in range(3):
            rec.record(nodes, rods, tris)
        rec.begin_round("round1")
        rec.record(nodes, rods, tris)
    assert rec.rounds == read_rounds(path) == [("seed", 0), ("round0", 1), ("round1", 4)]
    meta = read_metadata(path)
    # a shown frame is a time code, not a relaxation iteration
    assert (meta["iterations"], meta["frames"], meta["every"], meta["final_frame"]) == (4, 5, 1, -1)
    assert meta["states"] == ["fixed", "moving", "boundary"]
    assert [len(read_frame(path, s)[0]) for _, s in rec.rounds] == [1, 7, 7]


def test_every_skips_frames_but_keeps_round_starts_and_final(tmp_path):
    full, _ = grow(tmp_path / "full.usdc", every=1, iters=7)
    path = tmp_path / "sparse.usdc"
    rec, passed = grow(path, every=3, iters=7)
    assert rec.iterations == full.iterations == 22
    assert rec.frames < full.frames
    times = read_time_codes(path)
    assert len(times) == rec.frames
    rounds = read_rounds(path)
    assert [label for label, _ in rounds] == ["round0", "round1", "round2"]
    assert [len(read_frame(path, s)[0]) for _, s in rounds] == [1, 7, 19]
    # the forced last frame is the last time code and holds the last nodes passed
    nodes, _, _ = read_frame(path, times[-1])
    np.testing.assert_array_equal(nodes, passed[-1].astype(np.float32))
    np.testing.assert_array_equal(read_frame(path)[0], nodes)  # time=None -> last


def test_skipping_what_is_not_due_writes_the_same_frames(tmp_path):
    nodes, rods, tris = hex_patch(1)
    with UsdRecorder(tmp_path / "a.usdc", every=3) as a, UsdRecorder(tmp_path / "b.usdc", every=3) as b:
        for k in range(11):
            if k == 5:
                a.begin_round("second")
                b.begin_round("second")
            moved = nodes + 0.01 * k
            written = a.record(moved, rods, tris)
            assert b.due == (written is not None)
            if b.due:
                b.record(moved, rods, tris)
            else:
                b.skip()
    assert (a.iterations, a.frames, a.rounds) == (b.iterations, b.frames, b.rounds)
    for t in read_time_codes(tmp_path / "a.usdc"):
        np.testing.assert_array_equal(read_frame(tmp_path / "a.usdc", t)[0], read_frame(tmp_path / "b.usdc", t)[0])


def test_record_return_values(tmp_path):
    nodes, rods, tris = hex_patch(1)
    with UsdRecorder(tmp_path / "r.usdc", every=2) as rec:
        got = [rec.record(nodes, rods, tris) for _ in range(5)]
        assert got == [0, None, 1, None, 2]
        rec.begin_round("b")
        assert rec.record(nodes, rods, tris) == 3
        assert rec.record(nodes, rods, tris) is None
        assert rec.record(nodes, rods, tris, force=True) == 4
        assert (rec.iterations, rec.frames) == (8, 5)
    assert read_rounds(tmp_path / "r.usdc") == [("b", 3)]


def test_empty_rods_and_faces(tmp_path):
    path = tmp_path / "empty.usdc"
    with UsdRecorder(path) as rec:
        rec.begin_round("seed")
        assert rec.record(np.zeros((1, 3)), [], []) == 0
        assert rec.record(np.zeros((2, 3)), None, None) == 1
        assert rec.record(np.ones((2, 3)), np.zeros((0, 2), int), np.zeros((0, 4), int)) == 2
        nodes, rods, tris = hex_patch(1)
        assert rec.record(nodes, rods, tris) == 3
        assert rec.record(nodes, [], []) == 4  # topology can also go back to empty
    for t, n in zip(range(5), [1, 2, 2, 7, 7], strict=True):
        nodes_t, rods_t, faces_t = read_frame(path, t)
        assert len(nodes_t) == n
        assert len(rods_t) == (12 if t == 3 else 0)
        assert len(faces_t) == (6 if t == 3 else 0)


def test_quads_and_polygons_read(tmp_path):
    nodes = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0], [2.5, 1.5, 0], [1, 2, 0]],
                     float)
    rods = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [1, 4], [4, 5], [5, 2], [5, 6], [6, 7], [7, 2]])
    quads = np.array([[0, 1, 2, 3], [1, 4, 5, 2]])
    path = tmp_path / "quads.usda"
    with UsdRecorder(path) as rec:
        rec.record(nodes, rods, quads)
        rec.record(nodes, rods, (quads, [2, 5, 6, 7]))  # a boundary panel of any size after them
    _, rods_back, faces = read_frame(path, 0)
    np.testing.assert_array_equal(rods_back, rods)
    np.testing.assert_array_equal(faces, quads)
    _, _, faces = read_frame(path, 1)
    assert [f.tolist() for f in faces] == [[0, 1, 2, 3], [1, 4, 5, 2], [2, 5, 6, 7]]


@pytest.mark.parametrize(
    "nodes, rods, faces, match",
    [
        (np.zeros((5, 2)), None, None, r"nodes must have shape \(N, 3\), got \(5, 2\)"),
        (np.zeros(5), None, None, r"nodes must have shape \(N, 3\), got \(5,\)"),
        (np.zeros((3, 3)), np.array([[0, 1, 2]]), None, r"rods must have shape \(M, 2\), got \(1, 3\)"),
        (np.zeros((3, 3)), np.array([[0, 3]]), None, "rods index nodes outside"),
        (np.zeros((3, 3)), np.array([[-1, 0]]), None, "rods index nodes outside"),
        (np.zeros((3, 3)), np.array([[0.0, 1.0]]), None, "rods must be an integer array"),
        (np.zeros((3, 3)), None, np.array([[0, 1]]), r"faces must have shape \(M, k\) with k >= 3, got \(1, 2\)"),
        (np.zeros((3, 3)), None, np.array([[0, 1, 5]]), "faces index nodes outside"),
        (np.zeros((3, 3)), None, ([[0, 1, 2]], [0, 1]), r"faces\[0\] must be 3 or more"),
        (np.full((2, 3), np.nan), None, None, "non-finite"),
    ],
)
def test_bad_inputs_raise(tmp_path, nodes, rods, faces, match):
    with UsdRecorder(tmp_path / "bad.usdc") as rec:
        with pytest.raises(ValueError, match=match):
            rec.record(nodes, rods, faces)
        assert rec.iterations == 0 and rec.frames == 0


def test_bad_values_raise(tmp_path):
    nodes, rods, tris = hex_patch(1)
    with UsdRecorder(tmp_path / "bad.usdc") as rec:
        with pytest.raises(ValueError, match=r"ids must have shape \(7,\)"):
            rec.record(nodes, rods, tris, ids=[1, 2])
        with pytest.raises(ValueError, match="state must be 0"):
            rec.record(nodes, rods, tris, state=np.full(7, 5))
        with pytest.raises(ValueError, match=r"rest must have shape \(12,\)"):
            rec.record(nodes, rods, tris, rest=[2.0])


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="every"):
        UsdRecorder(tmp_path / "a.usdc", every=0)
    with pytest.raises(ValueError, match="save_every"):
        UsdRecorder(tmp_path / "a.usdc", save_every=0)
    with pytest.raises(ValueError, match="rod_tolerance"):
        UsdRecorder(tmp_path / "a.usdc", rod_tolerance=-0.1)
    with pytest.raises(ValueError, match="scale must be > 0"):
        UsdRecorder(tmp_path / "a.usdc", scale=0.0)
    with pytest.raises(ValueError, match="must end in"):
        UsdRecorder(tmp_path / "a.obj")
    with UsdRecorder(tmp_path / "a.usdc") as rec:
        with pytest.raises(TypeError):
            rec.begin_round(3)
    with pytest.raises(RuntimeError, match="closed"):
        rec.record(np.zeros((1, 3)), None, None)


def test_context_manager_and_idempotent_close(tmp_path):
    path = tmp_path / "cm.usdc"
    with UsdRecorder(path) as rec:
        assert isinstance(rec, UsdRecorder)
        rec.record(np.zeros((1, 3)), None, None)
    assert rec.closed and path.exists()
    rec.close()  # second close is a no-op
    assert read_time_codes(path) == [0]

    # an exception inside the block still leaves a saved, readable file
    path2 = tmp_path / "err.usdc"
    with pytest.raises(KeyError):
        with UsdRecorder(path2) as rec2:
            rec2.record(np.zeros((2, 3)), None, None)
            raise KeyError("boom")
    assert rec2.closed and read_time_codes(path2) == [0]


def test_usda_and_usd_extensions(tmp_path):
    for name in ("grow.usda", "grow.usd"):
        path = tmp_path / name
        rec, passed = grow(path, iters=2)
        assert Sdf.Layer.OpenAsAnonymous(str(path)) is not None
        assert len(read_time_codes(path)) == rec.frames
        np.testing.assert_array_equal(read_frame(path)[0], passed[-1].astype(np.float32))
    assert (tmp_path / "grow.usda").read_text().startswith("#usda")
    assert (tmp_path / "grow.usd").read_bytes()[:8] == b"PXR-USDC"


def test_overwrite_existing_file(tmp_path):
    path = tmp_path / "again.usdc"
    grow(path)
    reader = Usd.Stage.Open(str(path))  # keeps the layer alive in this process
    assert len(points_attr(reader).GetTimeSamples()) == 13
    with UsdRecorder(path) as rec:
        rec.record(np.zeros((3, 3)), None, None)
    assert read_time_codes(path) == [0]
    assert read_rounds(path) == []
    fresh = Sdf.Layer.OpenAsAnonymous(str(path))
    assert fresh.GetAttributeAtPath("/World/Grid/Nodes.points").GetNumTimeSamples() == 1


def test_save_every_flushes_partial_recording(tmp_path):
    path = tmp_path / "partial.usdc"
    nodes, rods, tris = hex_patch(1)
    rec = UsdRecorder(path, save_every=2)
    rec.begin_round("r")
    for _ in range(5):
        rec.record(nodes, rods, tris)
    # read the file from disk, not the in-memory layer: frames 0..3 are already saved
    on_disk = Sdf.Layer.OpenAsAnonymous(str(path))
    assert on_disk.GetAttributeAtPath("/World/Grid/Nodes.points").GetNumTimeSamples() == 4
    assert list(on_disk.customLayerData["warpgrid"]["round_labels"]) == ["r"]
    rec.close()
    on_disk = Sdf.Layer.OpenAsAnonymous(str(path))
    assert on_disk.GetAttributeAtPath("/World/Grid/Nodes.points").GetNumTimeSamples() == 5


def test_warp_array_input(tmp_path):
    wp = pytest.importorskip("warp")
    nodes, rods, tris = hex_patch(1)
    path = tmp_path / "wp.usdc"
    with UsdRecorder(path) as rec:
        rec.record(
            wp.array(nodes.astype(np.float32), dtype=wp.vec3),
            wp.array(rods.astype(np.int32), dtype=wp.vec2i),
            wp.array(tris.astype(np.int32), dtype=wp.vec3i),
        )
    got_nodes, got_rods, got_faces = read_frame(path, 0)
    np.testing.assert_array_equal(got_nodes, nodes.astype(np.float32))
    np.testing.assert_array_equal(got_rods, rods)
    np.testing.assert_array_equal(got_faces, tris)


# --------------------------------------------------------------------------- values and colours


def test_ids_states_rounds_and_colours(tmp_path):
    frames, rods, tris = relaxing_patch(iters=12)
    n = len(frames[0])
    ids = 100 + 3 * np.arange(n)[::-1]
    state = np.where(np.arange(n) < 7, STATE_FIXED, STATE_MOVING)
    born = np.where(np.arange(n) < 7, 1, 2)
    rest = np.full(len(rods), 1.0)
    path = tmp_path / "values.usdc"
    with UsdRecorder(path, scale=1.0) as rec:
        rec.begin_round("ring 2")
        for x in frames:
            rec.record(x, rods, tris, ids=ids, state=state, rounds=born, rest=rest)
    stage = Usd.Stage.Open(str(path))
    nodes = stage.GetPrimAtPath("/World/Grid/Nodes")
    for t in (0, 5, len(frames) - 1):
        np.testing.assert_array_equal(read_node_ids(path, t), ids)
        np.testing.assert_allclose(flat_color(stage, "/World/Grid/Nodes", t), np.array(STATE_COLORS)[state], atol=1e-6)
        np.testing.assert_array_equal(nodes.GetAttribute("primvars:warpgrid:state").Get(t), state)
        np.testing.assert_array_equal(nodes.GetAttribute("primvars:warpgrid:round").Get(t), born)
    curves = stage.GetPrimAtPath("/World/Grid/Rods")
    np.testing.assert_array_equal(curves.GetAttribute("primvars:warpgrid:restLength").Get(0), rest)
    # each rod key coloured by its rods' deviation from the rest length at that key
    for key in curves.GetAttribute("points").GetTimeSamples():
        want = np.array(ROD_PALETTE)[rod_color_index(rod_deviation(frames[int(key)], rods, rest))]
        np.testing.assert_allclose(flat_color(stage, "/World/Grid/Rods", key), want, atol=1e-6)


def test_surfaces_are_drawn_behind_and_read_back_true(tmp_path):
    from warpgrid.surface import Surface

    v, _, f = hex_patch(3)
    v = v + np.array([0.0, 0.0, 1.0]) + 0.05 * (v**2).sum(axis=1, keepdims=True) * np.array([0, 0, 1])
    path = tmp_path / "surface.usdc"
    with UsdRecorder(path, scale=2.0) as rec:
        rec.set_surface(v, f)
        rec.record(v[:3], [[0, 1]], None)
    stage = Usd.Stage.Open(str(path))
    mesh = UsdGeom.Mesh.Get(stage, "/World/Surface")
    shown, normals = np.asarray(mesh.GetPointsAttr().Get()), np.asarray(mesh.GetNormalsAttr().Get())
    offset = mesh.GetPrim().GetAttribute("warpgrid:displayOffset").Get()
    assert offset == pytest.approx(0.04 * 2.0)  # a rod width behind
    assert normals[:, 2].min() > 0.9  # the cap faces up: drawn below
    np.testing.assert_allclose(shown, v - offset * normals, atol=1e-6)
    np.testing.assert_allclose(Surface.load(path).vertices, v, atol=1e-5)


def test_final_grid_is_the_default_and_hides_the_growth_surface(tmp_path):
    frames, rods, tris = relaxing_patch(iters=8)
    _, small_rods, small_tris = hex_patch(1)  # the trimmed grid: the middle of the patch
    grid = Grid(nodes=frames[-1][:7], rods=small_rods, faces=small_tris[:5], R=1.0, node_ids=np.arange(7) + 50,
                boundary_rods=np.arange(12) >= 6, rounds=[0, 1, 1, 1, 1, 1, -1], boundary_faces=[[1, 2, 3, 4, 5]])
    band_v, _, band_f = hex_patch(4)
    path = tmp_path / "final.usdc"
    with UsdRecorder(path, scale=1.0) as rec:
        rec.set_growth_surface(band_v, band_f)
        rec.begin_round("ring 1")
        for x in frames:
            rec.record(x, rods, tris)
        assert rec.record_final(grid, label="trim") == len(frames)
        with pytest.raises(RuntimeError, match="final grid is recorded"):
            rec.record(frames[0], rods, tris)
        with pytest.raises(RuntimeError, match="final grid is recorded already"):
            rec.record_final(grid)
    meta = read_metadata(path)
    assert (meta["iterations"], meta["frames"], meta["final_frame"]) == (len(frames), len(frames) + 1, len(frames))
    assert meta["round_labels"] == ["ring 1", "trim"] and meta["round_starts"] == [0, len(frames)]
    # a reader that ignores time sees the final grid; so does the last time code
    for time in (DEFAULT, len(frames)):
        nodes, got_rods, faces = read_frame(path, time)
        np.testing.assert_array_equal(nodes, grid.nodes.astype(np.float32))
        np.testing.assert_array_equal(got_rods, grid.rods)
        assert [f.tolist() for f in faces] == [*grid.faces.tolist(), [1, 2, 3, 4, 5]]
        np.testing.assert_array_equal(read_node_ids(path, time), grid.node_ids)
    stage = Usd.Stage.Open(str(path))
    state = stage.GetPrimAtPath("/World/Grid/Nodes").GetAttribute("primvars:warpgrid:state").Get(DEFAULT)
    # nodes on a boundary rod or added by trimming are boundary nodes
    boundary = np.zeros(7, bool)
    boundary[grid.rods[grid.boundary_rods].ravel()] = True
    boundary[6] = True
    np.testing.assert_array_equal(state, np.where(boundary, STATE_BOUNDARY, STATE_FIXED))
    ends = np.asarray(rods_prim(stage).GetPointsAttr().Get(DEFAULT)).reshape(-1, 3)
    np.testing.assert_array_equal(ends, grid.nodes[grid.rods.reshape(-1)].astype(np.float32))
    visibility = UsdGeom.Imageable(stage.GetPrimAtPath("/World/GrowthSurface")).GetVisibilityAttr()
    assert [visibility.Get(t) for t in (0, len(frames) - 1, len(frames))] == ["inherited", "inherited", "invisible"]
    assert visibility.Get(DEFAULT) == "invisible"


# --------------------------------------------------------------------------- static files


def test_write_grid_single_frame(tmp_path):
    nodes, rods, tris = hex_patch(2)
    surf = hex_patch(3)
    path = tmp_path / "final.usdc"
    assert write_grid(path, nodes, rods, tris, surface=(surf[0], surf[2])) == str(path)
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    for prim in stage.Traverse():
        for attr in prim.GetAttributes():
            assert attr.GetNumTimeSamples() == 0, attr.GetPath()
    assert read_time_codes(path) == []
    got_nodes, got_rods, got_faces = read_frame(path)
    np.testing.assert_array_equal(got_nodes, nodes.astype(np.float32))
    np.testing.assert_array_equal(got_rods, rods)
    np.testing.assert_array_equal(got_faces, tris)
    assert len(UsdGeom.Mesh.Get(stage, "/World/Surface").GetPointsAttr().Get()) == 37
    assert read_rounds(path) == []

    # no surface, no rods, no faces
    path2 = tmp_path / "bare.usda"
    write_grid(path2, nodes, None, None)
    got_nodes, got_rods, got_faces = read_frame(path2, 5)
    assert len(got_nodes) == 19 and len(got_rods) == 0 and len(got_faces) == 0


def test_write_final_grid_of_a_trimmed_grid(tmp_path, pbpm_grid, cap):
    path = write_final_grid(tmp_path / "grid_final.usdc", pbpm_grid, surface=cap)
    stage = Usd.Stage.Open(path)
    assert all(a.GetNumTimeSamples() == 0 for p in stage.Traverse() for a in p.GetAttributes())
    nodes, rods, faces = read_frame(path)
    np.testing.assert_array_equal(nodes, pbpm_grid.nodes.astype(np.float32))
    np.testing.assert_array_equal(rods, pbpm_grid.rods)
    assert [f.tolist() for f in faces] == [*pbpm_grid.faces.tolist(), *(f.tolist() for f in pbpm_grid.boundary_faces)]
    np.testing.assert_array_equal(read_node_ids(path), pbpm_grid.node_ids)
    want = np.array(ROD_PALETTE)[rod_color_index(rod_deviation(pbpm_grid.nodes, pbpm_grid.rods, pbpm_grid.rod_rest))]
    np.testing.assert_allclose(flat_color(stage, "/World/Grid/Rods", DEFAULT), want, atol=1e-6)
    widths = UsdGeom.Points.Get(stage, "/World/Grid/Nodes").GetWidthsAttr().Get()
    assert list(widths) == pytest.approx([0.15 * pbpm_grid.R])


# --------------------------------------------------------------------------- validation


def test_stages_pass_usd_validation(tmp_path, pbpm_grid, cap):
    UsdValidation = pytest.importorskip("pxr.UsdValidation")
    if not hasattr(UsdValidation, "ValidationContext"):
        pytest.skip("pxr.UsdValidation lacks ValidationContext in this usd-core")
    # the validators do flag a bare stage, so an empty error list below means something
    bare = tmp_path / "bare.usda"
    stage = Usd.Stage.CreateNew(str(bare))
    UsdGeom.Mesh.Define(stage, "/M")
    stage.Save()
    assert validation_errors(bare)

    rec_path = tmp_path / "grow.usdc"
    grow(rec_path, iters=2)
    grid_path = tmp_path / "final.usda"
    nodes, rods, tris = hex_patch(2)
    write_grid(grid_path, nodes, rods, tris, surface=(nodes, tris))
    final_path = write_final_grid(tmp_path / "grid_final.usda", pbpm_grid, surface=cap)
    for path in (rec_path, grid_path, final_path):
        assert validation_errors(path) == [], path
