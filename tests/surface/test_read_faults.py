"""Surface.load on what a new user feeds it: units and up axis, files cut short, random bytes,
unknown formats, folders; each a GridError (or a warning) saying what is wrong."""

import os

import numpy as np
import pytest
import trimesh

import warpgrid as wg


@pytest.fixture(scope="module")
def patch_mesh():
    """A 4 m x 3 m curved patch of 2,400 triangles, Z up, metres."""
    x, y = np.meshgrid(np.linspace(0, 4, 31), np.linspace(0, 3, 21))
    z = 0.1 * x * y
    vertices = np.c_[x.ravel(), y.ravel(), z.ravel()]
    faces = []
    for i in range(20):
        for j in range(30):
            a = i * 31 + j
            faces += [(a, a + 1, a + 32), (a, a + 32, a + 31)]
    return trimesh.Trimesh(vertices, np.array(faces), process=False)


@pytest.mark.parametrize("units, scale", [("mm", 0.001), ("cm", 0.01), ("ft", 0.3048), (0.5, 0.5)])
def test_units_scale_the_file_to_metres(tmp_path, patch_mesh, units, scale):
    path = tmp_path / "patch.obj"
    trimesh.Trimesh(patch_mesh.vertices / scale, patch_mesh.faces).export(path)
    surface = wg.Surface.load(path, units=units)
    np.testing.assert_allclose(surface.bounds, [[0, 0, 0], [4, 3, 1.2]], atol=1e-6)


def test_a_y_up_file_is_turned_z_up(tmp_path, patch_mesh):
    path = tmp_path / "yup.obj"
    yup = patch_mesh.vertices[:, [0, 2, 1]] * [1, 1, -1]  # Z up -> Y up: (x, y, z) -> (x, z, -y)
    trimesh.Trimesh(yup, patch_mesh.faces).export(path)
    surface = wg.Surface.load(path, up="y")
    np.testing.assert_allclose(np.sort(surface.vertices, axis=0), np.sort(patch_mesh.vertices, axis=0), atol=1e-6)


@pytest.mark.parametrize("kwargs, message", [({"units": "furlong"}, "units must be one of m, cm, mm"),
                                             ({"units": -1.0}, "units must be one of"),
                                             ({"up": "x"}, "up must be 'z' or 'y'")])
def test_bad_units_or_up(tmp_path, patch_mesh, kwargs, message):
    path = tmp_path / "patch.obj"
    patch_mesh.export(path)
    with pytest.raises(wg.GridError, match=message):
        wg.Surface.load(path, **kwargs)


def test_usd_files_carry_their_own_units(tmp_path, patch_mesh):
    path = tmp_path / "patch.usda"
    wg.io.write_usd(wg.Grid(nodes=patch_mesh.vertices, rods=np.zeros((0, 2), int), faces=patch_mesh.faces, R=1.0),
                    path)
    with pytest.raises(wg.GridError, match="carries its units and up axis"):
        wg.Surface.load(path, units="mm")


def test_a_binary_stl_cut_short_is_told_apart(tmp_path, patch_mesh):
    path = tmp_path / "cut.stl"
    patch_mesh.export(path)
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * 0.9)])
    with pytest.raises(wg.GridError, match=r"cut short: its header promises 1200 triangles"):
        wg.Surface.load(path)


def test_an_ascii_stl_without_endsolid_is_told_apart(tmp_path, patch_mesh):
    path = tmp_path / "cut.stl"
    text = trimesh.exchange.stl.export_stl_ascii(patch_mesh)
    path.write_text(text[: text.rfind("endsolid")] + "\n")
    with pytest.raises(wg.GridError, match="no 'endsolid'"):
        wg.Surface.load(path)


def test_an_obj_cut_mid_number_is_an_error(tmp_path, patch_mesh):
    path = tmp_path / "cut.obj"
    patch_mesh.export(path)
    text = path.read_text()
    path.write_text(text[: text.rfind("\nf ") + 5])  # "f 12" : a face cut after its first corner
    with pytest.raises(wg.GridError, match="ends mid-line.*cut short"):
        wg.Surface.load(path)


def test_an_obj_cut_at_90_percent_is_warned_of(tmp_path, patch_mesh):
    path = tmp_path / "cut.obj"
    patch_mesh.export(path)
    data = path.read_bytes()
    cut = data.rfind(b"\n", 0, int(len(data) * 0.9))  # ends on a whole face line, without its newline
    path.write_bytes(data[:cut])
    with pytest.warns(wg.GrowthWarning, match="ends mid-line.*cut short.*covers only part"):
        surface = wg.Surface.load(path)
    assert len(surface.faces) < len(patch_mesh.faces)


@pytest.mark.parametrize("name", ["noise.obj", "noise.stl", "noise.ply"])
def test_random_bytes_are_a_GridError(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(np.random.default_rng(1).bytes(4000) + b"\n")
    with pytest.raises(wg.GridError, match="(cannot read .* as a mesh|holds no triangle mesh|cut short)"):
        wg.Surface.load(path)


@pytest.mark.parametrize("name", ["mesh.txt", "mesh"])
def test_an_unknown_suffix_names_the_formats(tmp_path, patch_mesh, name):
    path = tmp_path / name
    path.write_text(trimesh.exchange.obj.export_obj(patch_mesh))
    with pytest.raises(wg.GridError, match=r"cannot tell the mesh format of .* use one of .*\.obj"):
        wg.Surface.load(path)


def test_a_folder_is_not_a_mesh(tmp_path):
    with pytest.raises(FileNotFoundError, match="it is a folder"):
        wg.Surface.load(tmp_path)
    assert os.path.isdir(tmp_path)
