"""Primitive robot shapes (box, sphere, quadruped) sized to a task's workspace.

Meshes are in the workspace frame used by every robot artifact: the workspace is the box
``[-w/2, w/2]`` centred at the origin, x length, y height (gravity along -y), z width.
"""

from __future__ import annotations

import numpy as np
import trimesh

from diffusebot_cli.errors import DiffusebotError

PRIMITIVES = ("box", "sphere", "quadruped")


def _box(extent: np.ndarray, centre: np.ndarray) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extent, transform=trimesh.transformations.translation_matrix(centre))


def primitive_mesh(name: str, workspace: np.ndarray) -> trimesh.Trimesh:
    """A watertight primitive filling the workspace.

    Parameters
    ----------
    name : ``box`` (the whole workspace), ``sphere`` (diameter = the smallest workspace side) or
        ``quadruped`` (a slab body on four corner legs, legs 40% of the height, each leg 30% of
        the length and width, the body spanning the full length and width).
    workspace : (3,) workspace extent (length, height, width).

    Returns
    -------
    A watertight :class:`trimesh.Trimesh` centred in the workspace.
    """
    w = np.asarray(workspace, dtype=np.float64).reshape(3)
    if name == "box":
        return _box(w, np.zeros(3))
    if name == "sphere":
        return trimesh.creation.icosphere(subdivisions=4, radius=float(w.min()) / 2)
    if name == "quadruped":
        leg_h = 0.4 * w[1]
        body = _box(np.array([w[0], w[1] - leg_h, w[2]]), np.array([0.0, leg_h / 2, 0.0]))
        leg = np.array([0.3 * w[0], leg_h, 0.3 * w[2]])
        parts = [body]
        for sx in (-1, 1):
            for sz in (-1, 1):
                centre = np.array([sx * (w[0] - leg[0]) / 2, -w[1] / 2 + leg_h / 2, sz * (w[2] - leg[2]) / 2])
                parts.append(_box(leg, centre))
        return trimesh.boolean.union(parts, engine="manifold")
    raise DiffusebotError(f"`primitive`: unknown primitive '{name}' (expected one of {', '.join(PRIMITIVES)})")


def load_mesh(path: str) -> trimesh.Trimesh:
    """Read a watertight STL/OBJ/PLY mesh; raise :class:`DiffusebotError` naming the file otherwise."""
    try:
        mesh = trimesh.load(path, force="mesh")
    except ImportError:  # trimesh guessing the text encoding of bytes that are no mesh at all
        raise DiffusebotError(f"{path}: not a readable STL, OBJ or PLY mesh") from None
    except Exception as exc:  # trimesh raises many kinds for unreadable files
        raise DiffusebotError(f"{path}: cannot read a mesh ({exc.__class__.__name__}: {exc})") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise DiffusebotError(f"{path}: the file holds no triangle mesh")
    if not mesh.is_watertight:
        raise DiffusebotError(f"{path}: the mesh is not watertight, so it has no well-defined interior")
    parts = mesh.split(only_watertight=False)
    if len(parts) > 1:
        # Separate closed shells in one file (two boxes modelled overlapping): ray parity would leave
        # their overlap hollow, so the solid is their union.
        try:
            mesh = trimesh.boolean.union(list(parts), engine="manifold")
        except Exception as exc:  # manifold3d refuses shells that are not manifold
            raise DiffusebotError(f"{path}: its {len(parts)} shells cannot be united into one solid ({exc})") from exc
    return mesh


def fit_to_workspace(points: np.ndarray, workspace: np.ndarray, fill: float = 1.0) -> tuple[np.ndarray, float]:
    """Centre and uniform scale that put a point set's bounding box inside the workspace.

    ``x_workspace = (x - centre) * scale``: the bounding box is centred at the origin and scaled
    uniformly so its tightest side spans ``fill`` of the workspace side.

    Returns
    -------
    centre : (3,) float64, the source-frame bounding-box centre.
    scale : float, the uniform scale factor (keep it to undo the map).
    """
    points = np.asarray(points, dtype=np.float64)
    lo, hi = points.min(axis=0), points.max(axis=0)
    size = hi - lo
    if not np.all(np.isfinite(size)) or size.max() <= 0:
        raise DiffusebotError("the shape is degenerate: all its points coincide")
    w = np.asarray(workspace, dtype=np.float64)
    ratio = np.where(size > 0, w / np.maximum(size, 1e-300), np.inf)
    return (lo + hi) / 2, float(fill * ratio.min())
