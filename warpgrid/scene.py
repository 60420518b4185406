"""Scene files: a TOML file names the surface, the method and its parameters, and the recording.

    [scene]
    name = "roof"

    [surface]
    builder = "roof"            # a built-in builder (scenes/builders.py) ...
    # file = "shell.obj"        # ... or a mesh file, relative to the scene file
    [surface.params]
    rise = 4.0

    [pbpm]                      # exactly one method table
    R = 2.0
    alpha = 90.0
    sizing = { kind = "arithmetic", step = 0.02 }

    [relax]                     # optional: RelaxSettings fields
    eta = 0.5

    [record]                    # optional: the USD recording
    every = 1

A bad scene gets a ``SceneError`` that names the bad field.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .relax import RelaxSettings

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scene", "SceneError", "METHOD_FIELDS"]


class SceneError(ValueError):
    """A scene file that cannot be run; the message names the file and the field."""


# Fields each method table accepts, and which of them are required.
METHOD_FIELDS = {
    "pbpm": {
        "required": {"R"},
        "optional": {"alpha", "center", "seed", "mode", "sizing", "keep_moving", "final_relax", "max_rings",
                     "on_fold"},
    },
}
TABLES = {"scene", "surface", "relax", "record", *METHOD_FIELDS}
RELAX_FIELDS = {f.name for f in dataclasses.fields(RelaxSettings)}
RECORD_FIELDS = {"every"}


@dataclass
class Scene:
    """A parsed scene file."""

    path: Path
    name: str
    surface_spec: dict
    method: str
    params: dict
    relax: RelaxSettings
    record_every: int = 1
    description: str = ""
    raw: dict = field(default_factory=dict)

    @classmethod
    def load(cls, path) -> Scene:
        """Read and check a scene file; raises SceneError naming any bad field."""
        path = Path(path)
        if not path.is_file():
            raise SceneError(f"{path}: no such scene file")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as err:
            raise SceneError(f"{path}: not valid TOML ({err})") from None
        return cls.from_dict(data, path=path)

    @classmethod
    def from_dict(cls, data: dict, *, path=Path("<scene>")) -> Scene:
        where = str(path)
        _unknown(where, "", data, TABLES)
        methods = [m for m in METHOD_FIELDS if m in data]
        if len(methods) != 1:
            raise SceneError(f"{where}: needs exactly one method table, one of [{'], ['.join(METHOD_FIELDS)}]; "
                             f"found {len(methods)}")
        method = methods[0]
        params = _table(where, data, method)
        spec = METHOD_FIELDS[method]
        _unknown(where, method, params, spec["required"] | spec["optional"])
        for name in sorted(spec["required"] - set(params)):
            raise SceneError(f"{where}: missing field {method}.{name}")
        surface = _table(where, data, "surface")
        _unknown(where, "surface", surface, {"builder", "file", "params", "prim"})
        if ("builder" in surface) == ("file" in surface):
            raise SceneError(f"{where}: [surface] needs exactly one of surface.builder or surface.file")
        if "params" in surface and not isinstance(surface["params"], dict):
            raise SceneError(f"{where}: surface.params must be a table")
        relax = _table(where, data, "relax", required=False)
        _unknown(where, "relax", relax, RELAX_FIELDS)
        try:
            settings = RelaxSettings(**relax)
        except (TypeError, ValueError) as err:
            raise SceneError(f"{where}: [relax]: {err}") from None
        record = _table(where, data, "record", required=False)
        _unknown(where, "record", record, RECORD_FIELDS)
        every = record.get("every", 1)
        if not isinstance(every, int) or every < 1:
            raise SceneError(f"{where}: record.every must be a whole number >= 1, got {every!r}")
        meta = _table(where, data, "scene", required=False)
        _unknown(where, "scene", meta, {"name", "description"})
        return cls(path=Path(path), name=str(meta.get("name", Path(path).stem)), surface_spec=surface,
                   method=method, params=params, relax=settings, record_every=every,
                   description=str(meta.get("description", "")), raw=data)

    def build_surface(self):
        """The Surface this scene names."""
        from .surface import Surface

        spec = self.surface_spec
        where = f"{self.path}: surface"
        if "file" in spec:
            file = Path(spec["file"])
            if not file.is_absolute():
                file = self.path.parent / file
            try:
                return Surface.load(file, prim=spec.get("prim"))
            except (FileNotFoundError, ValueError) as err:
                raise SceneError(f"{where}.file: {err}") from None
        from .scenes import builders

        try:
            return builders.build(spec["builder"], **spec.get("params", {}))
        except (TypeError, ValueError) as err:
            raise SceneError(f"{where}.builder: {err}") from None

    def run(self, *, device=None, recorder=None, progress=None, surface=None):
        """Grow the grid of this scene; returns (grid, surface)."""
        from .pbpm import pbpm

        surface = surface or self.build_surface()
        methods = {"pbpm": pbpm}
        try:
            grid = methods[self.method](surface, settings=self.relax, device=device, recorder=recorder,
                                        progress=progress, **self.params)
        except (TypeError, ValueError) as err:
            raise SceneError(f"{self.path}: [{self.method}]: {err}") from None
        return grid, surface


def _table(where: str, data: dict, name: str, *, required: bool = True) -> dict:
    if name not in data:
        if required:
            raise SceneError(f"{where}: missing table [{name}]")
        return {}
    if not isinstance(data[name], dict):
        raise SceneError(f"{where}: {name} must be a table ([{name}])")
    return data[name]


def _unknown(where: str, prefix: str, table: dict, known: set):
    for key in table:
        if key not in known:
            hint = _closest(key, known)
            name = f"{prefix}.{key}" if prefix else key
            extra = f"; did you mean {hint!r}?" if hint else ""
            raise SceneError(f"{where}: unknown field {name!r}{extra} (known: {', '.join(sorted(known))})")


def _closest(word: str, options: set) -> str | None:
    import difflib

    match = difflib.get_close_matches(word, sorted(options), n=1, cutoff=0.6)
    return match[0] if match else None
