"""Scene files: a TOML file names the surface, the method and its parameters, and the recording.

    [scene]
    name = "roof"

    [surface]
    builder = "roof"            # a built-in builder (scenes/builders.py) ...
    # file = "shell.obj"        # ... or a mesh file, relative to the scene file,
    # units = "mm"              # in these units (m, cm, mm, km, in, ft; default m)
    # up = "y"                  # with this up axis (z or y; default z)
    [surface.params]
    rise = 4.0

    [pbpm]                      # exactly one method table
    R = 2.0
    alpha = 90.0
    sizing = { kind = "arithmetic", step = 0.02 }

    [relax]                     # optional: RelaxSettings fields
    eta = 0.5

    [record]                    # optional: the USD recording
    every = 1                   # every n-th relaxation iteration
    max_mb = 500                # its budget [MB]: past it the growth goes on unrecorded

    [variants.alpha90.pbpm]     # optional: named variants override any field
    alpha = 90.0

A CBPM scene names its base curves in ``[cbpm.curves]``: ``kind = "plane_sections"`` (with
optional ``point``, ``angle``, ``direction``), ``"polylines"`` (``b1``, ``b2`` point lists),
``"nurbs"`` (``b1``, ``b2`` tables of ``control_points``, ``degree``, optional ``knots``,
``weights``) or ``"usd"`` (``file``, optional prim paths ``b1``, ``b2``).

A bad scene gets a ``SceneError`` (a ``GridError``) that names the bad field. Variant names are
folder names (``warpgrid run --all`` writes ``OUT/<variant>/``): letters, digits, ``-``, ``_``
and ``.``, not starting with a dot, so no scene file writes outside OUT.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .errors import GridError
from .growth import RelaxSettings
from .methods import cbpm, pbpm
from .methods.cbpm import SETTINGS as CBPM_SETTINGS
from .methods.pbpm import SETTINGS as PBPM_SETTINGS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scene", "SceneError", "METHOD_FIELDS", "RECORD_MB"]


class SceneError(GridError):
    """A scene file that cannot be run; the message names the file and the field."""


# Arguments of a method that a scene file does not set: the surface is the [surface] table, the
# relaxation settings the [relax] table, the rest belongs to the run, not to the scene.
NOT_SCENE_FIELDS = {"surface", "device", "recorder", "settings", "progress"}


def _method_fields(method) -> dict:
    """The fields a method table accepts, derived from the method's signature (so scene files
    follow the API): those without a default are required."""
    params = [p for p in inspect.signature(method).parameters.values() if p.name not in NOT_SCENE_FIELDS]
    return {"required": {p.name for p in params if p.default is inspect.Parameter.empty},
            "optional": {p.name for p in params if p.default is not inspect.Parameter.empty}}


METHOD_FIELDS = {"pbpm": _method_fields(pbpm), "cbpm": _method_fields(cbpm)}
CURVE_FIELDS = {
    "plane_sections": {"point", "angle", "direction"},
    "polylines": {"b1", "b2"},
    "nurbs": {"b1", "b2"},
    "usd": {"file", "b1", "b2"},
}
TABLES = {"scene", "surface", "relax", "record", "variants", *METHOD_FIELDS}
RELAX_FIELDS = {f.name for f in dataclasses.fields(RelaxSettings)}
RECORD_FIELDS = {"every", "max_mb"}
RECORD_MB = 500.0
"""Default recording budget [MB]: a fine grid recorded every iteration runs to gigabytes."""
SURFACE_FIELDS = {"builder", "file", "params", "prim", "units", "up"}
VARIANT_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


@dataclass
class Scene:
    """A parsed scene file."""

    path: Path
    name: str
    surface_spec: dict
    method: str
    params: dict
    relax: dict
    """The [relax] table: RelaxSettings fields that replace the method's defaults (``SETTINGS``)."""
    record_every: int = 1
    record_mb: float = RECORD_MB
    description: str = ""
    raw: dict = field(default_factory=dict)

    @classmethod
    def load(cls, path, *, variant: str | None = None) -> Scene:
        """Read and check a scene file (or one of its named variants); raises SceneError naming
        any bad field."""
        path = Path(path)
        data = _read(path)
        variants = data.get("variants", {})
        _variant_names(path, variants)
        if variant is not None:
            if variant not in variants:
                raise SceneError(f"{path}: no variant {variant!r} (variants: {', '.join(sorted(variants)) or 'none'})")
            data = _merged(data, variants[variant])
            data.setdefault("scene", {})["name"] = f"{data.get('scene', {}).get('name', path.stem)}-{variant}"
        else:  # check every variant now, so a typo in one is found before a long run
            for name, override in variants.items() if isinstance(variants, dict) else ():
                try:
                    cls.from_dict(_merged(data, override), path=path)
                except SceneError as err:
                    raise SceneError(f"{err} (in variant {name!r})") from None
        return cls.from_dict(data, path=path)

    @staticmethod
    def variants(path) -> list[str]:
        """Names of the variants a scene file defines (each a plain folder name, else SceneError)."""
        return _variant_names(path, _read(Path(path)).get("variants", {}))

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
        if method == "cbpm" and "curves" in params:
            _check_curves(where, params["curves"])
        surface = _table(where, data, "surface")
        _unknown(where, "surface", surface, SURFACE_FIELDS)
        if ("builder" in surface) == ("file" in surface):
            raise SceneError(f"{where}: [surface] needs exactly one of surface.builder or surface.file")
        for key in ("units", "up", "prim"):
            if key in surface and "file" not in surface:
                raise SceneError(f"{where}: surface.{key} applies to a surface.file, not a builder")
        if "params" in surface and not isinstance(surface["params"], dict):
            raise SceneError(f"{where}: surface.params must be a table")
        relax = _table(where, data, "relax", required=False)
        _unknown(where, "relax", relax, RELAX_FIELDS)
        try:
            RelaxSettings(**relax)  # checked here, applied over the method's defaults at run time
        except (TypeError, ValueError) as err:
            raise SceneError(f"{where}: [relax]: {err}") from None
        record = _table(where, data, "record", required=False)
        _unknown(where, "record", record, RECORD_FIELDS)
        every = record.get("every", 1)
        if not isinstance(every, int) or isinstance(every, bool) or every < 1:
            raise SceneError(f"{where}: record.every must be a whole number >= 1, got {every!r}")
        budget = record.get("max_mb", RECORD_MB)
        if isinstance(budget, bool) or not isinstance(budget, (int, float)) or not budget > 0:
            raise SceneError(f"{where}: record.max_mb must be a number of megabytes > 0, got {budget!r}")
        if not isinstance(data.get("variants", {}), dict):
            raise SceneError(f"{where}: variants must be a table of named tables")
        meta = _table(where, data, "scene", required=False)
        _unknown(where, "scene", meta, {"name", "description"})
        return cls(path=Path(path), name=str(meta.get("name", Path(path).stem)), surface_spec=surface,
                   method=method, params=params, relax=dict(relax), record_every=every, record_mb=float(budget),
                   description=str(meta.get("description", "")), raw=data)

    def overridden(self, *, R=None, alpha=None, method=None, max_nodes=None, record_every=None) -> Scene:
        """This scene with the command line's overrides (``warpgrid run -R 2 --alpha 30 --method
        cbpm``), checked as a scene file is. A switch of method keeps the fields both methods take
        (R, seed, trim, ...); CBPM then grows from plane sections at 90 degrees unless the scene
        names curves, and ``alpha`` turns their direction."""
        if all(v is None for v in (R, alpha, method, max_nodes, record_every)):
            return self
        data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in self.raw.items()}
        method = method or self.method
        params = dict(data.pop(self.method))
        if method != self.method:
            spec = METHOD_FIELDS[method]
            params = {k: v for k, v in params.items() if k in spec["required"] | spec["optional"]}
        if method == "cbpm":
            params["curves"] = dict(params.get("curves", {"kind": "plane_sections"}))
        for key, value in (("R", R), ("max_nodes", max_nodes)):
            if value is not None:
                params[key] = value
        if alpha is not None and method == "pbpm":
            params["alpha"] = alpha
        elif alpha is not None:
            if params["curves"].get("kind") != "plane_sections":
                raise SceneError(f"{self.path}: --alpha turns CBPM's plane sections; this scene's base curves are "
                                 f"{params['curves'].get('kind')!r}")
            params["curves"]["direction"] = alpha
        data[method] = params
        if record_every is not None:
            data["record"] = dict(data.get("record", {}), every=record_every)
        return Scene.from_dict(data, path=self.path)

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
                return Surface.load(file, prim=spec.get("prim"), units=spec.get("units", "m"), up=spec.get("up", "z"))
            except (FileNotFoundError, ValueError) as err:
                raise SceneError(f"{where}.file: {err}") from None
        from .scenes import builders

        params = spec.get("params", {})
        builder = builders.BUILDERS.get(spec["builder"])
        for key, value in params.items() if builder is not None else ():
            default = inspect.signature(builder).parameters.get(key, inspect.Parameter("x", 3)).default
            if _is_number(default) and not _is_number(value):
                raise SceneError(f"{where}.params.{key} must be a number, got {value!r}")
        try:
            return builders.build(spec["builder"], **params)
        except (TypeError, ValueError) as err:
            raise SceneError(f"{where}.builder: {err}") from None

    def run(self, *, device=None, recorder=None, progress=None, surface=None):
        """Grow the grid of this scene; returns (grid, surface)."""
        surface = surface or self.build_surface()
        params = dict(self.params)
        if self.method == "cbpm" and "curves" in params:  # else cbpm's default base curves
            params["curves"] = self.build_curves(surface)
        method, defaults = {"pbpm": (pbpm, PBPM_SETTINGS), "cbpm": (cbpm, CBPM_SETTINGS)}[self.method]
        settings = dataclasses.replace(defaults, **self.relax) if self.relax else None  # None: the method's own
        try:
            grid = method(surface, settings=settings, device=device, recorder=recorder, progress=progress, **params)
        except (TypeError, ValueError) as err:
            raise SceneError(f"{self.path}: [{self.method}]: {err}") from None
        return grid, surface


    def build_curves(self, surface):
        """The two base curves of a CBPM scene."""
        from .curve import Curve

        spec = dict(self.params["curves"])
        kind = spec.pop("kind")
        where = f"{self.path}: cbpm.curves"
        try:
            if kind == "plane_sections":
                point = spec.get("point")
                point = surface.centroid_point() if point is None else surface.closest_point(point)[0]
                return Curve.plane_sections(surface, point, angle=spec.get("angle", 90.0),
                                            direction=spec.get("direction", 0.0))
            if kind == "polylines":
                return Curve.from_polyline(spec["b1"]), Curve.from_polyline(spec["b2"])
            if kind == "nurbs":
                return tuple(Curve.from_nurbs(**spec[b]) for b in ("b1", "b2"))
            file = Path(spec["file"])
            file = file if file.is_absolute() else self.path.parent / file
            return Curve.from_usd(file, spec.get("b1")), Curve.from_usd(file, spec.get("b2"))
        except (TypeError, ValueError, FileNotFoundError) as err:
            raise SceneError(f"{where}: {err}") from None


def _read(path: Path) -> dict:
    """The TOML table of a scene file, else SceneError (missing, a folder, not UTF-8, not TOML)."""
    if not path.is_file():
        raise SceneError(f"{path}: no such scene file" + (" (it is a folder)" if path.is_dir() else ""))
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as err:
        raise SceneError(f"{path}: not a UTF-8 text file (byte {err.start}); save the scene file as UTF-8") from None
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML ({err})") from None
    except OSError as err:
        raise SceneError(f"{path}: cannot read the scene file ({err.strerror})") from None


def _variant_names(path, variants) -> list[str]:
    """The sorted variant names, each a plain folder name (``--all`` writes OUT/<name>/), else SceneError."""
    if not isinstance(variants, dict):
        raise SceneError(f"{path}: variants must be a table of named tables")
    for name in variants:
        if not VARIANT_NAME.fullmatch(name) or name in (".", ".."):
            raise SceneError(f"{path}: variant name {name!r} is not a plain folder name (letters, digits, '-', '_', "
                             "'.'; no '/', no leading dot): `warpgrid run --all` writes each variant to OUT/<name>/")
    return sorted(variants)


def _check_curves(where: str, curves):
    if not isinstance(curves, dict):
        raise SceneError(f"{where}: cbpm.curves must be a table")
    kind = curves.get("kind")
    if kind not in CURVE_FIELDS:
        raise SceneError(f"{where}: cbpm.curves.kind must be one of {sorted(CURVE_FIELDS)}, got {kind!r}")
    _unknown(where, "cbpm.curves", {k: v for k, v in curves.items() if k != "kind"}, CURVE_FIELDS[kind])
    needed = {"polylines": {"b1", "b2"}, "nurbs": {"b1", "b2"}, "usd": {"file"}}.get(kind, set())
    for name in sorted(needed - set(curves)):
        raise SceneError(f"{where}: missing field cbpm.curves.{name}")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _merged(base: dict, override: dict) -> dict:
    """base with override's fields laid over it, tables merged recursively."""
    out = dict(base)
    for key, value in override.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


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
