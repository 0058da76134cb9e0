"""A cut-away picture of an exported part (the view of the paper's Fig. "interior structure design
used to soften the robot body"): the part is cut through its middle, the half behind the cut is
drawn, shaded, with the cut faces in red, so a lattice's beams and shell show.

Headless: the surface is sampled densely and the samples are drawn through a z-buffer with an
orthographic camera (no display, no GPU, no OpenGL).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from diffusebot_cli.artifacts import atomic_path
from diffusebot_cli.export.lattice import from_manifold, to_manifold

_CUT = np.array([0.80, 0.18, 0.16])
_SKIN = np.array([0.62, 0.70, 0.80])
_BACKGROUND = np.array([1.0, 1.0, 1.0])
# Surface samples per output pixel of the part's projected area: enough that no hole shows through.
_SAMPLES_PER_PIXEL = 10.0
_MAX_SAMPLES = 6_000_000


def _camera(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    fwd = direction / np.linalg.norm(direction)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return fwd, right, np.cross(right, fwd)


def cutaway_png(mesh: trimesh.Trimesh, path: str | os.PathLike, *, size: tuple[int, int] = (900, 700), seed: int = 0) -> Path:
    """Render ``mesh`` (mm, z up) cut by the plane y = centre, seen from the cut side.

    Returns
    -------
    The PNG written.
    """
    centre = mesh.bounds.mean(axis=0)
    normal = np.array([0.0, 1.0, 0.0])  # keep y >= centre; the camera looks from -y at the cut face
    half = from_manifold(to_manifold(mesh).trim_by_plane(normal, float(centre @ normal)))
    fwd, right, up = _camera(np.array([0.45, 1.0, -0.55]))
    w, h = size
    view = half.bounds.mean(axis=0)  # frame the half that is drawn
    corners = np.array([[x, y, z] for x in half.bounds[:, 0] for y in half.bounds[:, 1] for z in half.bounds[:, 2]]) - view
    scale = 0.92 * min(w / (2 * np.abs(corners @ right).max()), h / (2 * np.abs(corners @ up).max()))
    count = int(min(_MAX_SAMPLES, _SAMPLES_PER_PIXEL * half.area * scale**2 / 2))
    points, face = trimesh.sample.sample_surface(half, count, seed=seed)
    normals = half.face_normals[face]
    cut_faces = (np.abs(half.face_normals @ normal + 1.0) < 1e-6) & (
        np.abs((half.triangles_center - centre) @ normal) < 1e-3
    )
    on_cut = cut_faces[face]
    rel = points - view
    u = np.floor(w / 2 + (rel @ right) * scale).astype(np.int64)
    v = np.floor(h / 2 - (rel @ up) * scale).astype(np.int64)
    depth = rel @ fwd
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    pix = (v * w + u)[ok]
    order = np.lexsort((depth[ok], pix))  # per pixel, nearest first
    first = np.ones(len(order), dtype=bool)
    first[1:] = pix[order][1:] != pix[order][:-1]
    chosen = np.flatnonzero(ok)[order[first]]
    light = -fwd + np.array([0.0, 0.0, 0.6])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(normals[chosen] @ light, 0.0, 1.0)
    colour = np.where(on_cut[chosen, None], _CUT, _SKIN) * shade[:, None]
    image = np.broadcast_to(_BACKGROUND, (h * w, 3)).copy()
    image[pix[order][first]] = colour
    path = Path(path)
    with atomic_path(path) as tmp:
        Image.fromarray((np.clip(image, 0, 1) * 255).astype(np.uint8).reshape(h, w, 3)).save(tmp, format="PNG")
    return path
