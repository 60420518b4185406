"""Scene files shared by the command's tests: a small sphere cap and a writer."""

import textwrap

SMALL_CAP = """
[scene]
name = "cap"

[surface]
builder = "sphere_cap"
[surface.params]
radius = 30.0
footprint_radius = 8.0

[pbpm]
R = 2.5
alpha = 90.0
"""


def write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path
