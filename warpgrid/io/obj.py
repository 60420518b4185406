"""Wavefront OBJ of a grid, for any CAD or mesh tool: nodes as vertices, whole faces then boundary
faces and seam faces as polygons, rods as lines (``l``). Coordinates in metres, 9 significant digits."""

from __future__ import annotations

from pathlib import Path

__all__ = ["obj_text", "write_obj"]


def obj_text(grid) -> str:
    """The OBJ file of ``grid`` as text (1-based indices, as OBJ counts)."""
    lines = [f"# warpgrid {grid.method} grid, R = {grid.R:g} m"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in grid.nodes]
    lines += ["f " + " ".join(str(i + 1) for i in face) for face in grid.faces]
    if len(grid.boundary_faces):
        lines.append("# boundary faces (trimmed at the surface boundary)")
        lines += ["f " + " ".join(str(i + 1) for i in face) for face in grid.boundary_faces]
    if len(grid.seam_faces):
        lines.append("# seam faces (where the growth met itself)")
        lines += ["f " + " ".join(str(i + 1) for i in face) for face in grid.seam_faces]
    lines += [f"l {a + 1} {b + 1}" for a, b in grid.rods]
    return "\n".join(lines) + "\n"


def write_obj(grid, path) -> Path:
    """Write ``grid`` as OBJ to ``path``; returns the path. trimesh reads the faces back
    (``trimesh.load(path, process=False)``, quads split in two); the ``l`` lines hold the rods."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(obj_text(grid))
    return path
