"""Polyline references shared by the curve tests."""

import math

import numpy as np

from warpgrid.curve import Curve


def polyline_distance(points, polyline):
    """Distance of each point (N, 3) to a polyline (K, 3), by brute force."""
    a, b = polyline[None, :-1], polyline[None, 1:]
    p = points[:, None]
    t = np.clip(np.sum((p - a) * (b - a), -1) / np.sum((b - a) ** 2, -1), 0, 1)
    return np.linalg.norm(p - a - t[..., None] * (b - a), axis=-1).min(axis=1)


def circle(n=1000, radius=1.0):
    """A closed circle of n segments in the plane z = 0, as a Curve."""
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    return Curve(np.c_[radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)])


def line(angle_deg, half=30.0):
    """A straight Curve through the origin in the plane z = 0, at ``angle_deg`` from x, ``half`` m each way."""
    d = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg)), 0.0])
    return Curve(np.stack([-half * d, half * d]))
