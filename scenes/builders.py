"""Surfaces of the paper's case studies, by name.

Each builder takes keyword-only parameters (lengths in metres) and returns a
:class:`~warpgrid.surface.Surface`. :data:`BUILDERS` maps names to builders;
:func:`build` calls one by name with checked parameters. To add a surface,
write a builder and register it in :data:`BUILDERS`.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable

import numpy as np

from warpgrid.surface import Surface

__all__ = ["BUILDERS", "build", "plane", "roof", "sphere_cap"]


def _check_positive(who: str, **values: float) -> None:
    for label, value in values.items():
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{who}: {label} must be > 0, got {value}")


def roof(
    *, a: float = 20.0, b: float = 13.0, rise: float = 4.0, cap: float = 0.6, chord_tol: float = 0.005
) -> Surface:
    """Skylight roof of case 3.3 (Beijing Daxing airport): a scaled sphere cap.

    Polar parametrisation over the elliptical footprint, u in [0, 1],
    v in [0, 2 pi]::

        x = a u cos v,  y = b u sin v,
        z = rise (sqrt(1 - s^2 u^2) - sqrt(1 - s^2)) / (1 - sqrt(1 - s^2)),  s = cap

    so z = rise at the centre and z = 0 on the boundary ellipse.

    Parameters
    ----------
    a, b : float, optional
        Semi-axes of the footprint along x and y [m] (40 m x 26 m by default).
    rise : float, optional
        Height at the centre [m].
    cap : float, optional
        Sphere-cap parameter s in (0, 1): the footprint edge sits at polar
        angle asin(s) of the underlying sphere; larger is steeper at the edge.
    chord_tol : float, optional
        Chord tolerance of the tessellation [m].
    """
    _check_positive("roof", a=a, b=b, rise=rise, chord_tol=chord_tol)
    if not 0.0 < cap < 1.0:
        raise ValueError(f"roof: cap must lie in (0, 1), got {cap}")
    c = math.sqrt(1.0 - cap * cap)

    def fn(u, v):
        z = rise * (np.sqrt(1.0 - (cap * u) ** 2) - c) / (1.0 - c)
        return np.stack([a * u * np.cos(v), b * u * np.sin(v), z], axis=-1)

    return Surface.parametric(fn, (0.0, 1.0), (0.0, 2.0 * math.pi), chord_tol=chord_tol, name="roof")


def plane(*, size: tuple[float, float] = (40.0, 40.0)) -> Surface:
    """Flat rectangle z = 0 centred at the origin.

    Parameters
    ----------
    size : (float, float), optional
        Extent along x and y [m].
    """
    try:
        sx, sy = (float(s) for s in size)
    except (TypeError, ValueError):
        raise ValueError(f"plane: size must be a pair (x, y), got {size!r}") from None
    _check_positive("plane", size_x=sx, size_y=sy)
    return Surface.height_field(
        lambda x, y: np.zeros_like(x), (-0.5 * sx, 0.5 * sx), (-0.5 * sy, 0.5 * sy), name="plane"
    )


def sphere_cap(*, radius: float = 30.0, footprint_radius: float = 15.0, chord_tol: float = 0.005) -> Surface:
    """Spherical cap over a circular footprint, boundary at z = 0.

    Polar parametrisation like :func:`roof`: x = r u cos v, y = r u sin v,
    z = sqrt(R^2 - r^2 u^2) - sqrt(R^2 - r^2), with R = ``radius`` and
    r = ``footprint_radius``.

    Parameters
    ----------
    radius : float, optional
        Sphere radius R [m].
    footprint_radius : float, optional
        Footprint radius r [m], at most R (r = R gives a hemisphere).
    chord_tol : float, optional
        Chord tolerance of the tessellation [m].
    """
    _check_positive("sphere_cap", radius=radius, footprint_radius=footprint_radius, chord_tol=chord_tol)
    if footprint_radius > radius:
        raise ValueError(f"sphere_cap: footprint_radius must be <= radius, got {footprint_radius} > {radius}")
    base = math.sqrt(radius**2 - footprint_radius**2)

    def fn(u, v):
        rho = footprint_radius * u
        z = np.sqrt(np.maximum(radius**2 - rho**2, 0.0)) - base
        return np.stack([rho * np.cos(v), rho * np.sin(v), z], axis=-1)

    return Surface.parametric(fn, (0.0, 1.0), (0.0, 2.0 * math.pi), chord_tol=chord_tol, name="sphere_cap")


BUILDERS: dict[str, Callable[..., Surface]] = {"roof": roof, "plane": plane, "sphere_cap": sphere_cap}
"""Surface builders by name."""


def build(name: str, **params) -> Surface:
    """Build the surface registered as ``name`` with keyword ``params``.

    Raises
    ------
    ValueError
        If ``name`` is not in :data:`BUILDERS`, or a parameter is not one the
        builder accepts.
    """
    builder = BUILDERS.get(name)
    if builder is None:
        raise ValueError(
            f"build: unknown surface builder {name!r}; known builders: {', '.join(sorted(BUILDERS))}"
        )
    accepted = list(inspect.signature(builder).parameters)
    unknown = [p for p in params if p not in accepted]
    if unknown:
        raise ValueError(
            f"build: unknown parameter(s) {', '.join(map(repr, unknown))} for builder {name!r}; "
            f"accepted: {', '.join(accepted)}"
        )
    return builder(**params)
