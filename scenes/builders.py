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

__all__ = [
    "BUILDERS", "admirant", "blob", "build", "oculus", "overhang", "parabolic", "plane", "random_surface", "roof",
    "sphere_cap",
]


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


def random_surface(
    *, size: float = 40.0, relief: float = 4.0, seed: int = 7, chord_tol: float = 0.005
) -> Surface:
    """Smooth random free-form surface of case 4.2.1: a height field over a square.

    z is a sum of 6 to 10 Gaussian bumps and dips drawn from
    ``numpy.random.default_rng(seed)``: centres uniform over the square
    enlarged by 20 %, widths 2 sigma uniform in [8, 20] m (scaled with
    ``size`` / 40), amplitudes of either sign with magnitude uniform in
    [0.5, 1]. The sum is scaled so that its range (max - min) over the
    footprint, sampled on a 201 x 201 grid, is ``relief``, and shifted so
    that its minimum there is 0. The same seed gives the same surface;
    ``f`` is defined everywhere, so :meth:`Surface.extended` grows the square.

    Parameters
    ----------
    size : float, optional
        Side of the square footprint, centred at the origin [m].
    relief : float, optional
        Height range of the surface [m].
    seed : int, optional
        Random seed.
    chord_tol : float, optional
        Chord tolerance of the tessellation [m].
    """
    _check_positive("random_surface", size=size, relief=relief, chord_tol=chord_tol)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"random_surface: seed must be an integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    half, scale = 0.5 * size, size / 40.0
    count = int(rng.integers(6, 11))
    centres = rng.uniform(-1.2 * half, 1.2 * half, size=(count, 2))
    sigmas = 0.5 * rng.uniform(8.0, 20.0, size=count) * scale
    amplitudes = rng.choice([-1.0, 1.0], size=count) * rng.uniform(0.5, 1.0, size=count)

    def bumps(x, y):
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        z = np.zeros(np.broadcast(x, y).shape)
        for (cx, cy), sg, amp in zip(centres, sigmas, amplitudes, strict=True):
            z = z + amp * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * sg * sg))
        return z

    sample = np.linspace(-half, half, 201)
    zs = bumps(*np.meshgrid(sample, sample, indexing="ij"))
    lo, hi = float(zs.min()), float(zs.max())
    k = relief / (hi - lo)

    def f(x, y):
        return k * (bumps(x, y) - lo)

    return Surface.height_field(f, (-half, half), (-half, half), chord_tol=chord_tol, name="random_surface")


def _admirant_shape(length: float, width: float, height: float):
    """The Admirant shell's parametrisation fn(u, v) -> xyz, defined for all real u, v."""
    # Size along the length: an asymmetric bump G (peak at u = 0.45, the u = 1 end bigger) over
    # a floor, so the section shrinks to about 20 % (u = 0) and 25 % (u = 1) of the largest and,
    # beyond the ends, levels off (the extension continues as a slim tube, never a point).
    floor, peak, sigma0, skew = 0.12, 0.45, 0.3347, 0.314
    # z_c / b of the section ellipse: well below the equator mid-length (an overhang: the
    # section is widest at z_c above the ground), slightly above it at the ends.
    ratio_mid, ratio_end = 0.527, -0.2

    def bump(u):
        return np.exp(-(((u - peak) / (sigma0 * np.exp(skew * (u - peak)))) ** 2))

    def fn(u, v):
        u, v = np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)
        g = bump(u)
        size = floor + (1.0 - floor) * g
        ratio = ratio_end + (ratio_mid - ratio_end) * g
        b = height * size / (1.0 + ratio)  # section half-height: z_c + b = height * size
        a = 0.5 * width * size  # section half-width
        zc = ratio * b
        yc = 0.06 * length * (2.0 * u - 1.0) ** 2  # a gentle sweep in plan
        theta0 = np.arcsin(np.clip(-ratio, -1.0, 1.0))  # where the ellipse meets the ground
        span = np.pi - 2.0 * theta0
        # v in [0, 1] runs over the section from ground to ground; beyond, the section
        # continues along its tangent at the ground (curvature fading out): a skirt below
        # ground that neither closes the ellipse nor turns back on the other side
        vc = np.clip(v, 0.0, 1.0)
        theta = theta0 + span * vc
        dt = span * (v - vc)
        fade = 1.0 / (1.0 + (dt / 0.25) ** 2)
        cos, sin = np.cos(theta), np.sin(theta)
        y = yc + a * (cos - dt * sin - 0.5 * dt * dt * cos * fade)
        z = zc + b * (sin + dt * cos - 0.5 * dt * dt * sin * fade)
        x = length * (u - 0.5)
        return np.stack([x, y, z], axis=-1)

    return fn


def admirant(
    *, length: float = 40.0, width: float = 16.0, height: float = 12.0, chord_tol: float = 0.005
) -> Surface:
    """Entrance building of the Admirant, Eindhoven (M. Fuksas), case 4.2.2: a free-form shell.

    A parametric surface, u in [0, 1] along the length (x from -length / 2
    to length / 2), v in [0, 1] around the section from the ground on one
    side over the top to the ground on the other. Each section is an
    ellipse cut by the ground z = 0, scaled along the length by an
    asymmetric bump: the largest section (``width`` wide, ``height`` tall)
    sits at 45 % of the length and the sections shrink to about 20 % (at
    x = -length / 2) and 25 % (at x = +length / 2) of its size. Mid-length
    the ellipse is cut below its equator, so the shell bulges out over its
    base (wider at mid-height than on the ground: not a height field); at
    the ends it is cut slightly above. The plan sweeps gently sideways.
    The ends are open: the boundary is one loop, two ground lines on z = 0
    and two end arches in the planes x = +-length / 2.

    Beyond its domain the parametrisation continues smoothly (a slim tube
    past the ends, a skirt along the ground tangent below the ground), so
    :meth:`Surface.extended` grows it through the generator.

    Parameters
    ----------
    length : float, optional
        Length along x [m].
    width : float, optional
        Largest width of the shell [m].
    height : float, optional
        Largest height of the shell [m].
    chord_tol : float, optional
        Chord tolerance of the tessellation [m].
    """
    _check_positive("admirant", length=length, width=width, height=height, chord_tol=chord_tol)
    fn = _admirant_shape(length, width, height)
    return Surface.parametric(fn, (0.0, 1.0), (0.0, 1.0), chord_tol=chord_tol, name="admirant")


def parabolic(*, size: float = 30.0, rise: float = 10.0, chord_tol: float = 0.005) -> Surface:
    """Parabolic shell of case 4.2.3, with a large local curvature: a height field over a square.

    z = rise (1 - (x/a)^2) (1 - (y/a)^2), a = size / 2: z = rise at the
    centre and 0 on the whole boundary. The crown's curvature radius is
    a^2 / (2 rise) (11.25 m by default) and the corners twist with
    principal radii a^2 / (4 rise) (5.6 m), against the roof's 30 m and more.

    Parameters
    ----------
    size : float, optional
        Side of the square footprint, centred at the origin [m].
    rise : float, optional
        Height at the centre [m].
    chord_tol : float, optional
        Chord tolerance of the tessellation [m].
    """
    _check_positive("parabolic", size=size, rise=rise, chord_tol=chord_tol)
    a = 0.5 * size

    def f(x, y):
        return rise * (1.0 - (x / a) ** 2) * (1.0 - (y / a) ** 2)

    return Surface.height_field(f, (-a, a), (-a, a), chord_tol=chord_tol, name="parabolic")


def _profile_bump(t: np.ndarray) -> np.ndarray:
    """t e^(1 - t): 0 at t = 0 with slope e, a crest of 1 at t = 1, decaying beyond."""
    return t * np.exp(1.0 - t)


def oculus(
    *,
    a: float = 30.0,
    b: float = 24.0,
    hole: float = 6.0,
    offset: float = 3.0,
    crest: float = 6.0,
    wall: float = 60.0,
    chord_tol: float = 0.01,
) -> Surface:
    """A toroidal roof with a central oculus (think of Jewel Changi): two boundary loops, the roof
    rising steeply from the oculus rim to a crest and falling gently to the outer rim.

    Parametric, u in [0, 1] from the oculus rim to the outer rim, v in [0, 2 pi] around. In plan,
    the oculus is the circle of radius ``hole`` about (``offset``, 0) and the outer rim the ellipse
    of semi-axes ``a``, ``b`` about the origin; the point at (u, v) lies on the straight line
    between the two rims' points at angle v, at the distance s = u L(v) from the oculus rim (L the
    line's length). The height is::

        z = H (g(s / crest) - g(L / crest) s / L),  g(t) = t e^(1 - t),  H = tan(wall) crest / e

    so both rims lie at z = 0, the wall leaves the oculus at ``wall`` degrees (the walls of a
    funnel: negative Gaussian curvature), the crest runs ``crest`` metres out from the oculus
    and the outer part is a gentle dome (positive curvature).

    Parameters
    ----------
    a, b : float, optional
        Semi-axes of the outer rim along x and y [m].
    hole : float, optional
        Radius of the oculus [m].
    offset : float, optional
        x of the oculus's centre [m] (off-centre, as built roofs often are).
    crest : float, optional
        Distance from the oculus rim to the crest [m].
    wall : float, optional
        Slope of the wall at the oculus rim [degrees], in (0, 80].
    chord_tol : float, optional
        Chord tolerance of the tessellation [m].
    """
    _check_positive("oculus", a=a, b=b, hole=hole, crest=crest, wall=wall, chord_tol=chord_tol)
    if not wall <= 80.0:
        raise ValueError(f"oculus: wall must be at most 80 degrees, got {wall}")
    if not (abs(offset) + hole < 0.8 * min(a, b)):
        raise ValueError(f"oculus: the oculus (offset {offset}, radius {hole}) must lie well inside the outer rim")
    height = math.tan(math.radians(wall)) * crest / math.e

    def fn(u, v):
        u, v = np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)
        inner = np.stack([offset + hole * np.cos(v), hole * np.sin(v)], axis=-1)
        outer = np.stack([a * np.cos(v), b * np.sin(v)], axis=-1)
        length = np.linalg.norm(outer - inner, axis=-1)
        xy = inner + u[..., None] * (outer - inner)
        s = u * length
        z = height * (_profile_bump(s / crest) - _profile_bump(length / crest) * u)
        return np.concatenate([xy, z[..., None]], axis=-1)

    return Surface.parametric(fn, (0.0, 1.0), (0.0, 2.0 * math.pi), chord_tol=chord_tol, name="oculus")


def overhang(
    *, length: float = 36.0, radius: float = 9.0, sweep: float = 225.0, taper: float = 0.35,
    chord_tol: float = 0.01,
) -> Surface:
    """An overhanging shell (a breaking wave): not a height field.

    Each section x = const is a circular arc of radius r(x) = ``radius`` (1 - ``taper`` (2x /
    ``length``)^2) in the (y, z) plane, starting on the ground z = 0 where the circle meets it at
    30 degrees, rising, passing over its top and curling back down the other side to the polar
    angle ``sweep`` (measured about the circle's centre from its lowest point): past 180 degrees
    the shell hangs over its own base (a vertical line meets it twice). The sections shrink
    towards both ends, so the shell is doubly curved. Open on all four sides: one boundary loop.

    Parameters
    ----------
    length : float, optional
        Length along x [m].
    radius : float, optional
        Section radius mid-length [m].
    sweep : float, optional
        Where the curl ends [degrees], in (180, 300).
    taper : float, optional
        How much the sections shrink towards the ends, in [0, 0.8].
    chord_tol : float, optional
        Chord tolerance of the tessellation [m].
    """
    _check_positive("overhang", length=length, radius=radius, sweep=sweep, chord_tol=chord_tol)
    if not 180.0 < sweep < 300.0:
        raise ValueError(f"overhang: sweep must lie in (180, 300) degrees, got {sweep}")
    if not 0.0 <= taper <= 0.8:
        raise ValueError(f"overhang: taper must lie in [0, 0.8], got {taper}")
    start, stop = math.radians(30.0), math.radians(sweep)

    def fn(u, v):
        u, v = np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)
        x = length * (u - 0.5)
        r = radius * (1.0 - taper * (2.0 * x / length) ** 2)
        theta = start + (stop - start) * v
        y = r * np.sin(theta)
        z = r * (np.cos(start) - np.cos(theta))
        return np.stack([x, y, z], axis=-1)

    return Surface.parametric(fn, (0.0, 1.0), (0.0, 1.0), chord_tol=chord_tol, name="overhang")


def blob(
    *, a: float = 16.0, b: float = 11.0, height: float = 12.0, cut: float = 125.0, lumps: float = 0.12,
    chord_tol: float = 0.01,
) -> Surface:
    """A blob-like shell whose section shrinks strongly towards its base: an ellipsoid with lumps,
    cut by the ground below its widest section.

    Polar angle phi in [0, ``cut``] from the top, azimuth theta around::

        rho = 1 + lumps cos(2 theta) sin(phi)^2 (1 + cos phi)
        x = a rho sin(phi) cos(theta),  y = b rho sin(phi) sin(theta),
        z = h (cos(phi) - cos(cut)),  h = height / (1 - cos(cut))

    The widest section (phi = 90 degrees) is ``2 a`` by ``2 b``; past it the shell curves back in,
    and its footprint on the ground (phi = ``cut``) is only sin(cut) as large: the section shrinks
    towards the base, the shape where the paper's PBPM folds (its Fig. 13). One boundary loop.

    Parameters
    ----------
    a, b : float, optional
        Semi-axes of the widest section [m].
    height : float, optional
        Height of the top above the ground [m].
    cut : float, optional
        Polar angle of the ground line [degrees], in (90, 160).
    lumps : float, optional
        Size of the two lumps on the long sides, in [0, 0.3].
    chord_tol : float, optional
        Chord tolerance of the tessellation [m].
    """
    _check_positive("blob", a=a, b=b, height=height, cut=cut, chord_tol=chord_tol)
    if not 90.0 < cut < 160.0:
        raise ValueError(f"blob: cut must lie in (90, 160) degrees, got {cut}")
    if not 0.0 <= lumps <= 0.3:
        raise ValueError(f"blob: lumps must lie in [0, 0.3], got {lumps}")
    end = math.radians(cut)
    h = height / (1.0 - math.cos(end))

    def fn(u, v):
        phi, theta = end * np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)
        rho = 1.0 + lumps * np.cos(2.0 * theta) * np.sin(phi) ** 2 * (1.0 + np.cos(phi))
        x = a * rho * np.sin(phi) * np.cos(theta)
        y = b * rho * np.sin(phi) * np.sin(theta)
        z = h * (np.cos(phi) - math.cos(end))
        return np.stack([x, y, z], axis=-1)

    return Surface.parametric(fn, (0.0, 1.0), (0.0, 2.0 * math.pi), chord_tol=chord_tol, name="blob")


BUILDERS: dict[str, Callable[..., Surface]] = {
    "roof": roof,
    "plane": plane,
    "sphere_cap": sphere_cap,
    "random_surface": random_surface,
    "admirant": admirant,
    "parabolic": parabolic,
    "oculus": oculus,
    "overhang": overhang,
    "blob": blob,
}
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
