"""Solid primitives that know their surface area, sample their surface uniformly and test
whether points lie strictly inside them.  A shape is a union of primitives; its surface is the
part of each primitive's surface not inside any other primitive (see ``union_surface``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull

Array = np.ndarray


def _unit(v: Array) -> Array:
    return v / np.linalg.norm(v)


def _frame(axis: Array) -> tuple[Array, Array]:
    """Two unit vectors orthogonal to ``axis`` and to each other."""
    a = _unit(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = _unit(np.cross(a, helper))
    return u, np.cross(a, u)


def _random_directions(n: int, rng: np.random.Generator) -> Array:
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


class Primitive:
    def area(self) -> float:
        raise NotImplementedError

    def sample(self, n: int, rng: np.random.Generator) -> Array:
        raise NotImplementedError

    def inside(self, p: Array, margin: float) -> Array:
        raise NotImplementedError


@dataclass
class Capsule(Primitive):
    """Segment ``a``-``b`` swept by a sphere of ``radius`` (legs, tails, necks, horns)."""

    a: Array
    b: Array
    radius: float

    def __post_init__(self):
        self.a = np.asarray(self.a, dtype=np.float64)
        self.b = np.asarray(self.b, dtype=np.float64)

    def area(self) -> float:
        length = float(np.linalg.norm(self.b - self.a))
        return 2 * np.pi * self.radius * length + 4 * np.pi * self.radius**2

    def sample(self, n, rng):
        axis = self.b - self.a
        length = float(np.linalg.norm(axis))
        side_area = 2 * np.pi * self.radius * length
        on_side = rng.random(n) < side_area / self.area()
        out = np.empty((n, 3))
        ns = int(on_side.sum())
        if ns:
            u, v = _frame(axis)
            ang = rng.uniform(0, 2 * np.pi, ns)
            s = rng.random(ns)[:, None]
            radial = np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v
            out[on_side] = self.a + s * axis + self.radius * radial
        nc = n - ns
        if nc:
            d = _random_directions(nc, rng)
            # each cap is the hemisphere facing away from the segment
            ends = np.where((d @ axis)[:, None] > 0, self.b, self.a)
            out[~on_side] = ends + self.radius * d
        return out

    def inside(self, p, margin):
        ab = self.b - self.a
        denom = max(float(ab @ ab), 1e-12)
        s = np.clip((p - self.a) @ ab / denom, 0.0, 1.0)
        d = np.linalg.norm(p - (self.a + s[:, None] * ab), axis=1)
        return d < self.radius - margin


@dataclass
class Ellipsoid(Primitive):
    center: Array
    radii: Array
    rotation: Array = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        self.center = np.asarray(self.center, dtype=np.float64)
        self.radii = np.asarray(self.radii, dtype=np.float64)

    def area(self) -> float:
        a, b, c = self.radii  # Knud Thomsen's approximation, within ~1%
        q = 1.6075
        return 4 * np.pi * (((a * b) ** q + (a * c) ** q + (b * c) ** q) / 3) ** (1 / q)

    def sample(self, n, rng):
        out = []
        got = 0
        # area element of x = r * n on the unit sphere is prod(r) * |n / r|: rejection-sample it
        max_w = float(np.max(np.prod(self.radii) / self.radii))
        while got < n:
            d = _random_directions(2 * n, rng)
            w = np.prod(self.radii) * np.linalg.norm(d / self.radii, axis=1)
            keep = rng.random(2 * n) < w / max_w
            out.append(d[keep] * self.radii)
            got += int(keep.sum())
        local = np.concatenate(out)[:n]
        return local @ self.rotation.T + self.center

    def inside(self, p, margin):
        local = (p - self.center) @ self.rotation
        shrunk = np.maximum(self.radii - margin, 1e-6)
        return np.sum((local / shrunk) ** 2, axis=1) < 1.0


class Hull(Primitive):
    """Convex hull of a vertex set (boxes, wedges, pyramids, star arms, plates)."""

    def __init__(self, vertices: Array):
        self.vertices = np.asarray(vertices, dtype=np.float64)
        hull = ConvexHull(self.vertices)
        self.triangles = self.vertices[hull.simplices]
        self.equations = hull.equations
        e1 = self.triangles[:, 1] - self.triangles[:, 0]
        e2 = self.triangles[:, 2] - self.triangles[:, 0]
        self.tri_area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)

    @classmethod
    def box(cls, center, half, rotation=None) -> Hull:
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        corners = signs * np.asarray(half, float)
        if rotation is not None:
            corners = corners @ np.asarray(rotation).T
        return cls(corners + np.asarray(center, float))

    def area(self) -> float:
        return float(self.tri_area.sum())

    def sample(self, n, rng):
        idx = rng.choice(len(self.tri_area), size=n, p=self.tri_area / self.tri_area.sum())
        r1 = np.sqrt(rng.random(n))[:, None]
        r2 = rng.random(n)[:, None]
        t = self.triangles[idx]
        return (1 - r1) * t[:, 0] + r1 * (1 - r2) * t[:, 1] + r1 * r2 * t[:, 2]

    def inside(self, p, margin):
        return np.all(p @ self.equations[:, :3].T + self.equations[:, 3] < -margin, axis=1)


@dataclass
class Cylinder(Primitive):
    """Solid cylinder from ``a`` to ``b``; with ``inner_radius > 0`` a tube (cup walls)."""

    a: Array
    b: Array
    radius: float
    inner_radius: float = 0.0

    def __post_init__(self):
        self.a = np.asarray(self.a, dtype=np.float64)
        self.b = np.asarray(self.b, dtype=np.float64)

    def _parts(self) -> Array:
        h = float(np.linalg.norm(self.b - self.a))
        ring = np.pi * (self.radius**2 - self.inner_radius**2)
        return np.array([2 * np.pi * self.radius * h, 2 * np.pi * self.inner_radius * h, ring, ring])

    def area(self) -> float:
        return float(self._parts().sum())

    def sample(self, n, rng):
        parts = self._parts()
        which = rng.choice(4, size=n, p=parts / parts.sum())
        axis = self.b - self.a
        u, v = _frame(axis)
        ang = rng.uniform(0, 2 * np.pi, n)
        radial = np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v
        s = rng.random(n)
        # caps: radius distributed so the annulus is sampled uniformly by area
        r_cap = np.sqrt(rng.uniform(self.inner_radius**2, self.radius**2, n))
        r = np.select([which == 0, which == 1], [self.radius, self.inner_radius], r_cap)
        s = np.select([which == 2, which == 3], [0.0, 1.0], s)
        return self.a + s[:, None] * axis + r[:, None] * radial

    def inside(self, p, margin):
        axis = self.b - self.a
        h = float(np.linalg.norm(axis))
        rel = p - self.a
        s = rel @ axis / h
        radial = np.linalg.norm(rel - s[:, None] * axis / h, axis=1)
        ok = (s > margin) & (s < h - margin) & (radial < self.radius - margin)
        if self.inner_radius > 0:
            ok &= radial > self.inner_radius + margin
        return ok


@dataclass
class Torus(Primitive):
    center: Array
    major: float
    minor: float
    rotation: Array = field(default_factory=lambda: np.eye(3))  # local y is the torus axis

    def __post_init__(self):
        self.center = np.asarray(self.center, dtype=np.float64)

    def area(self) -> float:
        return 4 * np.pi**2 * self.major * self.minor

    def sample(self, n, rng):
        out, got = [], 0
        while got < n:
            u = rng.uniform(0, 2 * np.pi, 2 * n)
            v = rng.uniform(0, 2 * np.pi, 2 * n)
            # area element is proportional to (R + r cos v)
            keep = rng.random(2 * n) < (self.major + self.minor * np.cos(v)) / (self.major + self.minor)
            u, v = u[keep], v[keep]
            ring = self.major + self.minor * np.cos(v)
            out.append(np.stack([ring * np.cos(u), self.minor * np.sin(v), ring * np.sin(u)], 1))
            got += int(keep.sum())
        return np.concatenate(out)[:n] @ self.rotation.T + self.center

    def inside(self, p, margin):
        local = (p - self.center) @ self.rotation
        ring = np.sqrt(local[:, 0] ** 2 + local[:, 2] ** 2) - self.major
        return ring**2 + local[:, 1] ** 2 < max(self.minor - margin, 0.0) ** 2


def union_surface(
    prims: list[Primitive], n: int, rng: np.random.Generator, margin: float = 1e-3
) -> Array:
    """``n`` points uniform (by area) on the surface of the union of ``prims``."""
    areas = np.array([p.area() for p in prims])
    kept: list[Array] = []
    total = 0
    for _ in range(20):
        counts = rng.multinomial(int(2 * n) + 64, areas / areas.sum())
        for i, (prim, c) in enumerate(zip(prims, counts)):
            if c == 0:
                continue
            pts = prim.sample(int(c), rng)
            hidden = np.zeros(len(pts), dtype=bool)
            for j, other in enumerate(prims):
                if j != i:
                    hidden |= other.inside(pts, margin)
            kept.append(pts[~hidden])
            total += int((~hidden).sum())
        if total >= n:
            break
    pts = np.concatenate(kept)
    return pts[rng.permutation(len(pts))[:n]]


def rot_y(angle: float) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(angle: float) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rot_x(angle: float) -> Array:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
