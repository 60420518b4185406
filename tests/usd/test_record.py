"""warpgrid.usd.record: time-sampled USD recordings of a growing grid and single-frame files, read back."""

import numpy as np
import pytest
from meshes import hex_patch
from pxr import Sdf, Usd, UsdGeom

from warpgrid.usd import UsdRecorder, read_frame, read_rounds, read_time_codes, write_grid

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


def points_attr(stage, path="/World/Grid/Nodes"):
    return UsdGeom.PointBased(stage.GetPrimAtPath(path)).GetPointsAttr()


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
        ("/World/Grid", UsdGeom.Xform),
        ("/World/Grid/Nodes", UsdGeom.Points),
        ("/World/Grid/Rods", UsdGeom.BasisCurves),
        ("/World/Grid/Faces", UsdGeom.Mesh),
    ]:
        assert stage.GetPrimAtPath(p).IsA(schema), p
    curves = UsdGeom.BasisCurves.Get(stage, "/World/Grid/Rods")
    assert curves.GetTypeAttr().Get() == UsdGeom.Tokens.linear
    assert curves.GetWrapAttr().Get() == UsdGeom.Tokens.nonperiodic

    times = points_attr(stage).GetTimeSamples()
    assert len(times) == rec.frames >= rec.iterations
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
    grow(path)
    stage = Usd.Stage.Open(str(path))
    nodes_prim = UsdGeom.Points.Get(stage, "/World/Grid/Nodes")
    rods_prim = UsdGeom.BasisCurves.Get(stage, "/World/Grid/Rods")
    counts = []
    for t in read_time_codes(path):
        nodes, rods, faces = read_frame(path, t)
        n = len(nodes)
        counts.append(n)
        assert rods.shape[1] == 2 and faces.shape[1] == 3
        if len(rods):
            assert 0 <= rods.min() and rods.max() < n
        if len(faces):
            assert 0 <= faces.min() and faces.max() < n
        # Rods prim: 2 points per rod, matching curve counts and the node positions
        ends = np.asarray(rods_prim.GetPointsAttr().Get(t)).reshape(-1, 3)
        assert len(ends) == 2 * len(rods)
        assert list(rods_prim.GetCurveVertexCountsAttr().Get(t)) == [2] * len(rods)
        np.testing.assert_array_equal(ends, nodes[rods.reshape(-1)])
        # Faces mesh points are the nodes; counts add up to the index list
        mesh = UsdGeom.Mesh.Get(stage, "/World/Grid/Faces")
        assert len(mesh.GetPointsAttr().Get(t)) == n
        assert sum(mesh.GetFaceVertexCountsAttr().Get(t)) == len(mesh.GetFaceVertexIndicesAttr().Get(t))
        # extent authored at each frame and containing all the nodes
        lo, hi = np.asarray(nodes_prim.GetExtentAttr().Get(t))
        assert np.all(nodes >= lo) and np.all(nodes <= hi)
        assert len(nodes_prim.GetWidthsAttr().Get(t)) == 1
    assert counts == sorted(counts)
    assert counts[0] == 1 and counts[-1] == 19
    assert sorted(set(counts)) == [1, 7, 19]


def test_topology_written_only_when_changed(tmp_path):
    path = tmp_path / "grow.usdc"
    rec, _ = grow(path)
    stage = Usd.Stage.Open(str(path))
    rods = stage.GetPrimAtPath("/World/Grid/Rods")
    faces = UsdGeom.Mesh.Get(stage, "/World/Grid/Faces")
    # three rounds -> three topologies; points are written on every frame
    assert rods.GetAttribute("curveVertexCounts").GetNumTimeSamples() == 3
    assert rods.GetAttribute("warpgrid:rodIndices").GetNumTimeSamples() == 3
    assert faces.GetFaceVertexIndicesAttr().GetNumTimeSamples() == 3
    assert faces.GetPointsAttr().GetNumTimeSamples() == rec.frames
    assert rods.GetAttribute("points").GetNumTimeSamples() == rec.frames


def test_rounds_metadata(tmp_path):
    path = tmp_path / "grow.usdc"
    rec, _ = grow(path)
    rounds = read_rounds(path)
    assert [label for label, _ in rounds] == ["round0", "round1", "round2"]
    starts = [s for _, s in rounds]
    assert starts == sorted(starts) and len(set(starts)) == 3
    assert starts == [0, 4, 8]
    assert rec.rounds == rounds
    # each round's start shows that round's node count
    assert [len(read_frame(path, s)[0]) for s in starts] == [1, 7, 19]
    meta = Sdf.Layer.OpenAsAnonymous(str(path)).customLayerData["warpgrid"]
    assert meta["iterations"] == rec.iterations and meta["every"] == 1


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
    # the forced final frame is the last time code and holds the last nodes passed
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


def test_quads_and_mixed_reads(tmp_path):
    nodes = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0]], float)
    rods = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [1, 4], [4, 5], [5, 2]])
    quads = np.array([[0, 1, 2, 3], [1, 4, 5, 2]])
    path = tmp_path / "quads.usda"
    with UsdRecorder(path) as rec:
        rec.record(nodes, rods, quads)
    _, rods_back, faces = read_frame(path, 0)
    np.testing.assert_array_equal(rods_back, rods)
    np.testing.assert_array_equal(faces, quads)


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
        (np.full((2, 3), np.nan), None, None, "non-finite"),
    ],
)
def test_bad_inputs_raise(tmp_path, nodes, rods, faces, match):
    with UsdRecorder(tmp_path / "bad.usdc") as rec:
        with pytest.raises(ValueError, match=match):
            rec.record(nodes, rods, faces)
        assert rec.iterations == 0 and rec.frames == 0


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="every"):
        UsdRecorder(tmp_path / "a.usdc", every=0)
    with pytest.raises(ValueError, match="save_every"):
        UsdRecorder(tmp_path / "a.usdc", save_every=0)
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


# --------------------------------------------------------------------------- single frame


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


# --------------------------------------------------------------------------- validation


def test_stage_passes_usd_validation(tmp_path):
    try:
        from pxr import UsdValidation
    except ImportError:
        pytest.skip("this usd-core has no pxr.UsdValidation")
    if not hasattr(UsdValidation, "ValidationContext"):
        pytest.skip("pxr.UsdValidation lacks ValidationContext in this usd-core")

    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    assert validators, "no validators registered"
    context = UsdValidation.ValidationContext(validators)

    # the validators do flag a bare stage, so an empty error list below means something
    bare = Usd.Stage.CreateInMemory()
    UsdGeom.Mesh.Define(bare, "/M")
    assert any(e.GetType() == UsdValidation.ValidationErrorType.Error for e in context.Validate(bare))

    rec_path = tmp_path / "grow.usdc"
    grow(rec_path, iters=2)
    grid_path = tmp_path / "final.usda"
    nodes, rods, tris = hex_patch(2)
    write_grid(grid_path, nodes, rods, tris, surface=(nodes, tris))
    for path in (rec_path, grid_path):
        stage = Usd.Stage.Open(str(path))
        errors = [
            f"{e.GetName()}: {e.GetMessage()}"
            for e in context.Validate(stage)
            if e.GetType() == UsdValidation.ValidationErrorType.Error
        ]
        assert errors == [], errors
