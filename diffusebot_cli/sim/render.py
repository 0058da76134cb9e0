"""Headless rollout rendering: particles splatted as shaded discs through a z-buffer, an
orthographic camera looking at the scene from the front (+z), slightly right and above, a
checkered ground, colliders drawn as grey particle blocks. No display and no GPU needed.

Colours: each actuator group has its own hue and its brightness follows its activation
(brighter = contracting, darker = extending); passive robot parts are blue-grey, glued
particles dark grey, objects orange. The frames are written by :mod:`diffusebot_cli.runs.simulate`.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
from PIL import Image, ImageDraw

from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.sim.scene import Box

GROUP_COLOURS = np.array(
    [[0.90, 0.25, 0.25], [0.20, 0.60, 0.95], [0.25, 0.80, 0.35], [0.95, 0.75, 0.15],
     [0.70, 0.35, 0.90], [0.15, 0.80, 0.80], [0.95, 0.45, 0.70], [0.55, 0.55, 0.20]]
)
PASSIVE = np.array([0.55, 0.62, 0.72])
GLUED = np.array([0.30, 0.30, 0.32])
OBJECT = np.array([0.95, 0.55, 0.15])
COLLIDER = np.array([0.60, 0.60, 0.60])


class Camera:
    """Orthographic camera framing a box; ``project`` gives pixel coordinates and depth."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray, size: tuple[int, int] = (640, 400)):
        self.w, self.h = size
        fwd = -np.array([0.35, 0.45, 1.0])  # looking toward -z, from the right and above
        fwd /= np.linalg.norm(fwd)
        right = np.cross(fwd, [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        self.fwd, self.right, self.up = fwd, right, up
        self.center = (np.asarray(lower) + np.asarray(upper)) / 2
        corners = np.array([[a, b, c] for a in (lower[0], upper[0]) for b in (lower[1], upper[1]) for c in (lower[2], upper[2])])
        rel = corners - self.center
        span_u = np.abs(rel @ right).max() * 2
        span_v = np.abs(rel @ up).max() * 2
        self.scale = 0.9 * min(self.w / span_u, self.h / span_v)  # pixels per unit

    def project(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rel = x - self.center
        u = self.w / 2 + (rel @ self.right) * self.scale
        v = self.h / 2 - (rel @ self.up) * self.scale
        return u, v, rel @ self.fwd

    def ground(self, tile: float) -> np.ndarray:
        """(H, W, 3) image of a checkered ground plane y = 0 (sky where the ray misses it)."""
        uu, vv = np.meshgrid(np.arange(self.w) + 0.5, np.arange(self.h) + 0.5)
        a = (uu - self.w / 2) / self.scale
        b = -(vv - self.h / 2) / self.scale
        origin = self.center + a[..., None] * self.right + b[..., None] * self.up
        t = -origin[..., 1] / self.fwd[1]
        hit = origin + t[..., None] * self.fwd
        check = (np.floor(hit[..., 0] / tile) + np.floor(hit[..., 2] / tile)) % 2
        # orthographic: every pixel's ray meets the plane (t < 0 is in front of the centre plane)
        return np.where(check[..., None] > 0, 0.86, 0.78) * np.ones(3)


def _stamp(radius: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel offsets of a disc and the Lambert shade of a sphere seen at each."""
    r = np.arange(-radius, radius + 1)
    dy, dx = np.meshgrid(r, r, indexing="ij")
    d2 = (dx**2 + dy**2) / max(radius, 1) ** 2
    keep = d2 <= 1.0
    nz = np.sqrt(np.clip(1 - d2[keep], 0, 1))
    light = np.array([-0.4, 0.6, 0.7]) / np.linalg.norm([-0.4, 0.6, 0.7])
    nx, ny = dx[keep] / max(radius, 1), -dy[keep] / max(radius, 1)
    shade = 0.35 + 0.65 * np.clip(nx * light[0] + ny * light[1] + nz * light[2], 0, 1)
    return dx[keep], dy[keep], shade


def splat(background: np.ndarray, cam: Camera, x: np.ndarray, colours: np.ndarray, radius: int) -> np.ndarray:
    """Draw particles as shaded discs, nearest wins per pixel; returns a float (H, W, 3) image."""
    img = background.copy()
    if len(x) == 0:
        return img
    u, v, depth = cam.project(x)
    ox, oy, shade = _stamp(radius)
    px = (np.floor(u)[:, None] + ox[None]).astype(np.int64).ravel()
    py = (np.floor(v)[:, None] + oy[None]).astype(np.int64).ravel()
    pd = np.repeat(depth, len(ox))
    ok = (px >= 0) & (px < cam.w) & (py >= 0) & (py < cam.h)
    pix = (py * cam.w + px)[ok]
    order = np.lexsort((pd[ok], pix))  # by pixel, then nearest first
    pix_sorted = pix[order]
    first = np.ones(len(order), bool)
    first[1:] = pix_sorted[1:] != pix_sorted[:-1]
    src = np.flatnonzero(ok)[order[first]]
    particle, k = np.divmod(src, len(ox))
    lo, hi = depth.min(), depth.max()
    fog = 1.0 - 0.25 * (depth[particle] - lo) / max(hi - lo, 1e-9)
    flat = img.reshape(-1, 3)
    flat[pix_sorted[first]] = colours[particle] * (shade[k] * fog)[:, None]
    return img


def box_points(box: Box, spacing: float) -> np.ndarray:
    c, h = np.asarray(box.center), np.asarray(box.half)
    return particle_lattice(c - h, c + h, spacing)


class RolloutRenderer:
    """Renders the frames of a rollout with fixed framing.

    Parameters
    ----------
    positions : (T, N, 3) particle positions per frame.
    body, actuator, glued : per-particle ids (body 0 robot, 1.. objects; actuator -1 passive).
    actuation : (T, A) activation per frame (brightness of each group).
    colliders : static boxes to draw.
    spacing : particle spacing (sets the disc radius).
    title : text drawn in the corner with the frame number and time.
    """

    def __init__(
        self,
        positions: np.ndarray,
        body: np.ndarray,
        actuator: np.ndarray,
        glued: np.ndarray,
        actuation: np.ndarray,
        colliders: Sequence[Box],
        spacing: float,
        frame_dt: float,
        title: str = "",
        size: tuple[int, int] = (640, 400),
    ):
        self.positions = np.asarray(positions, dtype=np.float64)
        self.body, self.actuator, self.glued = np.asarray(body), np.asarray(actuator), np.asarray(glued, bool)
        self.actuation = np.asarray(actuation, dtype=np.float64)
        self.frame_dt, self.title = frame_dt, title
        self.extra = np.concatenate([box_points(b, spacing) for b in colliders]) if colliders else np.zeros((0, 3))
        everything = np.concatenate([self.positions.reshape(-1, 3), self.extra])
        lower, upper = everything.min(0), everything.max(0)
        lower[1] = min(lower[1], 0.0)
        pad = 0.15 * (upper - lower).max()
        self.cam = Camera(lower - pad, upper + pad, size)
        self.background = self.cam.ground(tile=0.02)
        self.radius = max(1, int(round(0.75 * spacing * self.cam.scale)))
        self.scale_act = max(np.abs(self.actuation).max(), 1e-9) if self.actuation.size else 1.0

    def colours(self, frame: int) -> np.ndarray:
        n = len(self.body)
        col = np.tile(PASSIVE, (n, 1))
        act = self.actuator
        if self.actuation.size:
            a = self.actuation[min(frame, len(self.actuation) - 1)]
            has = act >= 0
            level = np.clip(a[np.clip(act[has], 0, a.shape[0] - 1)] / self.scale_act, -1, 1)
            col[has] = GROUP_COLOURS[act[has] % len(GROUP_COLOURS)] * (0.75 + 0.25 * level)[:, None]
        col[self.glued] = GLUED
        col[self.body > 0] = OBJECT
        return col

    def frame(self, f: int) -> np.ndarray:
        """(H, W, 3) uint8 image of frame ``f``."""
        x = np.concatenate([self.positions[f], self.extra])
        col = np.concatenate([self.colours(f), np.tile(COLLIDER, (len(self.extra), 1))])
        img = splat(self.background, self.cam, x, col, self.radius)
        out = Image.fromarray((np.clip(img, 0, 1) * 255).astype(np.uint8))
        ImageDraw.Draw(out).text((8, 6), f"{self.title}  frame {f:3d}  t = {f * self.frame_dt:.3f} s", fill=(20, 20, 20))
        return np.asarray(out)

    def frames(self) -> Iterator[np.ndarray]:
        for f in range(len(self.positions)):
            yield self.frame(f)
