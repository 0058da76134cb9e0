"""Procedural shape families.  Each family maps a random generator to a union of primitives and
a caption worded from the sampled parameters.  Frame: y up (the simulator's gravity axis), the
creature's front along +x, its width along z, feet on y = 0 (normalisation recentres later)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .primitives import Capsule, Cylinder, Ellipsoid, Hull, Primitive, Torus, rot_x, rot_z

Rng = np.random.Generator
Family = Callable[[Rng], tuple[list[Primitive], str]]


def _pick(rng: Rng, options) -> str:
    return options[int(rng.integers(len(options)))]


def _size_word(value: float, lo: float, hi: float, small: str, large: str) -> str:
    """'small' below the lower third of [lo, hi], 'large' above the upper third, else ''."""
    f = (value - lo) / (hi - lo)
    return small if f < 0.33 else large if f > 0.67 else ""


def _phrase(*words: str) -> str:
    return " ".join(w for w in words if w)


def _legs(rng: Rng, n_pairs: int, body_len: float, body_w: float, height: float, radius: float,
          splay: float, knee: float) -> list[Primitive]:
    """Pairs of legs along the body, each an upper and a lower segment meeting at a knee that
    bends outward by ``knee`` (0 = straight) and whose feet spread out by ``splay``."""
    prims: list[Primitive] = []
    xs = np.linspace(-0.38, 0.38, n_pairs) * body_len if n_pairs > 1 else np.zeros(1)
    for x in xs:
        for side in (-1.0, 1.0):
            hip = np.array([x, height, side * body_w * 0.35])
            foot = np.array([x * (1 + 0.3 * splay), 0.0, side * (body_w * 0.35 + splay * height)])
            mid = 0.5 * (hip + foot) + np.array([0.0, 0.15 * knee * height, side * knee * height * 0.5])
            prims += [Capsule(hip, mid, radius), Capsule(mid, foot, radius * 0.85)]
    return prims


def _leg_words(rng: Rng, leg_len: float, radius: float) -> str:
    return _phrase(_size_word(leg_len, 0.12, 0.7, "short", "long"),
                   _size_word(radius, 0.025, 0.09, "thin", "thick"))


def _creature(rng: Rng, n_pairs: int, *, body_len=(0.6, 1.3), body_h=(0.15, 0.45), body_w=(0.25, 0.55),
              leg_len=(0.12, 0.7), leg_r=(0.025, 0.09), knee=(0.0, 0.3), head=True, tail=None):
    L, H, W = rng.uniform(*body_len), rng.uniform(*body_h), rng.uniform(*body_w)
    ll, lr = rng.uniform(*leg_len), rng.uniform(*leg_r)
    splay = rng.uniform(0.0, 0.5)
    kn = rng.uniform(*knee)
    y = ll + 0.3 * H
    prims: list[Primitive] = [Ellipsoid([0, y, 0], [L / 2, H / 2, W / 2])]
    prims += _legs(rng, n_pairs, L, W, y, lr, splay, kn)
    extras = {}
    if head:
        neck = rng.uniform(0.0, 0.35)
        hr = rng.uniform(0.09, 0.18)
        base = np.array([L * 0.42, y + 0.1 * H, 0.0])
        tip = base + np.array([0.6, 0.8, 0.0]) * neck + np.array([hr * 0.5, 0, 0])
        prims += [Capsule(base, tip, min(H, W) * 0.25), Ellipsoid(tip, [hr * 1.3, hr, hr])]
        extras["neck"] = neck
        extras["head_tip"] = tip
        extras["head_r"] = hr
    has_tail = tail if tail is not None else rng.random() < 0.6
    if has_tail:
        tl = rng.uniform(0.15, 0.5)
        up = rng.uniform(-0.3, 0.8)
        start = np.array([-L * 0.45, y, 0.0])
        prims.append(Capsule(start, start + tl * np.array([-1.0, up, 0.0]) / np.hypot(1, up),
                             rng.uniform(0.02, 0.05)))
    extras.update(L=L, H=H, W=W, y=y, ll=ll, lr=lr, tail=has_tail)
    return prims, extras


def quadruped(rng: Rng):
    prims, e = _creature(rng, 2)
    legs = _leg_words(rng, e["ll"], e["lr"])
    body = _size_word(e["L"], 0.6, 1.3, "short", "long")
    tail = " and a tail" if e["tail"] else ""
    cap = _pick(rng, [
        f"a four-legged animal{tail}",
        _phrase("a quadruped with four", legs, "legs") + tail,
        _phrase("a", body, "body on four", legs, "legs"),
        _phrase("a four-legged creature with", legs, "legs"),
        "an animal standing on four legs",
    ])
    return prims, cap


def hexapod(rng: Rng):
    prims, e = _creature(rng, 3, body_h=(0.1, 0.25), leg_len=(0.1, 0.45), knee=(0.1, 0.5), tail=False)
    legs = _leg_words(rng, e["ll"], e["lr"])
    flat = "flat" if e["H"] < 0.18 else ""
    return prims, _pick(rng, [
        _phrase("a", flat, "body with six", legs, "legs"),
        "a six-legged insect",
        _phrase("an insect with six", legs, "legs"),
        "a six-legged crawler",
    ])


def spider(rng: Rng):
    prims, e = _creature(rng, 4, body_len=(0.35, 0.7), body_h=(0.15, 0.35), body_w=(0.3, 0.55),
                         leg_len=(0.15, 0.6), leg_r=(0.02, 0.05), knee=(0.4, 1.0), head=False, tail=False)
    legs = _leg_words(rng, e["ll"], e["lr"])
    return prims, _pick(rng, [
        "an eight-legged spider",
        _phrase("a spider with eight", legs, "legs"),
        _phrase("a round body with eight", legs, "bent legs"),
        "an eight-legged creature",
    ])


def biped(rng: Rng):
    prims, e = _creature(rng, 1, body_len=(0.3, 0.6), body_h=(0.35, 0.8), body_w=(0.25, 0.45),
                         leg_len=(0.25, 0.7), leg_r=(0.03, 0.08), tail=None)
    legs = _leg_words(rng, e["ll"], e["lr"])
    return prims, _pick(rng, [
        "a two-legged creature",
        _phrase("a biped with two", legs, "legs"),
        _phrase("a bird-like body on two", legs, "legs"),
        "an animal walking on two legs",
    ])


def horned(rng: Rng):
    prims, e = _creature(rng, 2, leg_len=(0.15, 0.55), tail=None)
    tip, hr = e["head_tip"], e["head_r"]
    n = int(rng.integers(1, 3))
    hl = rng.uniform(0.15, 0.4)
    for z in ([0.0] if n == 1 else [-hr * 0.6, hr * 0.6]):
        base = tip + np.array([0.0, hr * 0.7, z])
        d = np.array([0.5, 1.0, 0.6 * np.sign(z)])
        prims.append(Capsule(base, base + hl * d / np.linalg.norm(d), rng.uniform(0.015, 0.035)))
    horn = "a horn" if n == 1 else "two horns"
    return prims, _pick(rng, [
        f"a four-legged animal with {horn}",
        f"a horned animal with {horn}",
        "a unicorn" if n == 1 else "a bull with two horns",
        "a horned quadruped",
    ])


def camel(rng: Rng):
    prims, e = _creature(rng, 2, leg_len=(0.35, 0.7), body_h=(0.2, 0.35), tail=None)
    n = int(rng.integers(1, 3))
    for x in ([0.0] if n == 1 else [-0.2 * e["L"], 0.2 * e["L"]]):
        r = rng.uniform(0.1, 0.2)
        prims.append(Ellipsoid([x, e["y"] + e["H"] * 0.4, 0], [r * 1.2, r, min(r, e["W"] / 2)]))
    hump = "a hump" if n == 1 else "two humps"
    return prims, _pick(rng, [
        f"a camel with {hump}",
        f"a four-legged animal with {hump} on its back",
        "a humped animal with long legs",
        "a camel",
    ])


def winged(rng: Rng):
    prims, e = _creature(rng, 1, body_len=(0.5, 0.9), body_h=(0.2, 0.35), body_w=(0.2, 0.35),
                         leg_len=(0.15, 0.45), tail=True)
    span = rng.uniform(0.4, 0.9)
    chord = rng.uniform(0.2, 0.4)
    lift = rng.uniform(-0.2, 0.6)
    y = e["y"] + e["H"] * 0.3
    for side in (-1, 1):
        root = np.array([0.0, y, side * e["W"] * 0.3])
        tip = np.array([-0.15, y + lift * span, side * (e["W"] * 0.3 + span)])
        verts = [root + [chord / 2, 0.02, 0], root + [-chord / 2, -0.02, 0], root + [chord / 2, -0.02, 0],
                 root + [-chord / 2, 0.02, 0], tip + [0.02, 0, 0], tip + [-0.02, 0.01, 0]]
        prims.append(Hull(np.array(verts)))
    return prims, _pick(rng, [
        "a creature with a pair of wings",
        "a winged animal",
        _phrase("a bird with", _size_word(span, 0.4, 0.9, "short", "wide"), "wings"),
        "a dragon with wings",
    ])


def snake(rng: Rng):
    n = 14
    length = rng.uniform(1.0, 1.8)
    amp = rng.uniform(0.05, 0.3)
    waves = rng.uniform(0.7, 2.0)
    r = rng.uniform(0.04, 0.1)
    s = np.linspace(0, 1, n)
    pts = np.stack([s * length, np.full(n, r), amp * np.sin(2 * np.pi * waves * s)], 1)
    radii = r * np.clip(1.2 - 0.7 * s, 0.3, 1.0)
    prims: list[Primitive] = [Capsule(pts[i], pts[i + 1], radii[i]) for i in range(n - 1)]
    prims.append(Ellipsoid(pts[0] - [0.03, 0, 0], [r * 1.6, r * 1.1, r * 1.2]))
    return prims, _pick(rng, [
        "a snake", "a long wavy worm",
        _phrase("a", _size_word(r, 0.04, 0.1, "thin", "thick"), "snake slithering"),
        "a legless crawling worm",
    ])


def turtle(rng: Rng):
    L, W = rng.uniform(0.6, 1.0), rng.uniform(0.5, 0.8)
    H = rng.uniform(0.15, 0.35)
    ll = rng.uniform(0.05, 0.15)
    prims: list[Primitive] = [Ellipsoid([0, ll + 0.02, 0], [L / 2, H, W / 2])]
    lr = rng.uniform(0.04, 0.08)
    for x in (-0.3 * L, 0.3 * L):
        for z in (-0.38 * W, 0.38 * W):
            prims.append(Capsule([x, ll + 0.03, z], [x * 1.2, 0.02, z * 1.25], lr))
    prims.append(Capsule([L * 0.4, ll + 0.05, 0], [L * 0.6, ll + 0.1, 0], rng.uniform(0.06, 0.1)))
    return prims, _pick(rng, ["a turtle", "a turtle with a domed shell", "a shelled animal with four stubby legs",
                              "a tortoise"])


def fish(rng: Rng):
    L, H, W = rng.uniform(0.7, 1.2), rng.uniform(0.2, 0.5), rng.uniform(0.1, 0.25)
    prims: list[Primitive] = [Ellipsoid([0, 0, 0], [L / 2, H / 2, W / 2])]
    t = rng.uniform(0.15, 0.35)
    x0 = -L / 2 + 0.05
    prims.append(Hull(np.array([[x0, 0, 0.02], [x0, 0, -0.02], [x0 - t, t, 0.01], [x0 - t, t, -0.01],
                                [x0 - t, -t, 0.01], [x0 - t, -t, -0.01]])))
    if rng.random() < 0.7:
        f = rng.uniform(0.08, 0.2)
        prims.append(Hull(np.array([[0.1, H / 2 - 0.03, 0.015], [0.1, H / 2 - 0.03, -0.015],
                                    [-0.15, H / 2 - 0.03, 0.015], [-0.15, H / 2 - 0.03, -0.015],
                                    [-0.12, H / 2 + f, 0.0]])))
    return prims, _pick(rng, ["a fish", "a fish with a tail fin", "a swimming fish",
                              _phrase("a", _size_word(H, 0.2, 0.5, "slender", "deep-bodied"), "fish")])


def ball(rng: Rng):
    r = np.array([1.0, rng.uniform(0.6, 1.0), rng.uniform(0.7, 1.0)]) * 0.5
    round_ = r.min() / r.max() > 0.9
    return [Ellipsoid([0, 0, 0], r)], _pick(rng, [
        "a ball" if round_ else "an egg-shaped ball", "a sphere" if round_ else "a squashed sphere",
        "a round ball", "a ball" ])


def star(rng: Rng):
    k = int(rng.integers(4, 7))
    R, core = rng.uniform(0.35, 0.6), rng.uniform(0.1, 0.2)
    th = rng.uniform(0.04, 0.15)
    prims: list[Primitive] = [Cylinder([0, -th, 0], [0, th, 0], core * 1.05)]
    for i in range(k):
        a = 2 * np.pi * i / k
        d = np.array([np.cos(a), 0, np.sin(a)])
        n = np.array([-np.sin(a), 0, np.cos(a)])
        verts = [d * R + [0, th * 0.3, 0], d * R - [0, th * 0.3, 0]]
        verts += [n * core * s + [0, y, 0] for s in (-1, 1) for y in (-th, th)]
        prims.append(Hull(np.array(verts)))
    words = {4: "four", 5: "five", 6: "six"}
    return prims, _pick(rng, [
        "a star", f"a flat star with {words[k]} points", f"a {words[k]}-pointed star",
        _phrase("a", "thick" if th > 0.1 else "thin", "star shape") ])


def torus(rng: Rng):
    R = 0.5
    r = rng.uniform(0.07, 0.25)
    upright = rng.random() < 0.4
    rot = rot_x(np.pi / 2) if upright else np.eye(3)
    return [Torus([0, 0, 0], R - r, r, rot)], _pick(rng, [
        "a torus", "a donut" if r > 0.15 else "a thin ring",
        "a standing ring" if upright else "a flat ring", "a donut-shaped torus"])


def arch(rng: Rng):
    h, span = rng.uniform(0.4, 1.0), rng.uniform(0.5, 1.0)
    t = rng.uniform(0.06, 0.15)
    depth = rng.uniform(0.1, 0.4)
    n = 10
    prims: list[Primitive] = []
    angles = np.linspace(0, np.pi, n)
    pts = np.stack([span / 2 * np.cos(angles), h * np.sin(angles), np.zeros(n)], 1)
    for i in range(n - 1):
        a, b = pts[i], pts[i + 1]
        mid = (a + b) / 2
        d = b - a
        ang = np.arctan2(d[1], d[0])
        prims.append(Hull.box(mid, [np.linalg.norm(d) / 2 + t / 2, t / 2, depth / 2], rot_z(ang)))
    return prims, _pick(rng, [
        "an arch", _phrase("a", _size_word(h / span, 0.4, 2.0, "low", "tall"),
                           "thin" if t < 0.1 else "thick", "arch"),
        "a curved arch", "a rainbow-shaped arch"])


def wedge(rng: Rng):
    L, W, H = rng.uniform(0.6, 1.0), rng.uniform(0.3, 0.8), rng.uniform(0.15, 0.6)
    v = np.array([[0, 0, 0], [L, 0, 0], [0, H, 0], [0, 0, W], [L, 0, W], [0, H, W]], float)
    return [Hull(v)], _pick(rng, ["a wedge", "a ramp",
                                 _phrase("a", "steep" if H / L > 0.6 else "shallow", "wedge"),
                                 "a triangular wedge"])


def plate(rng: Rng):
    t = rng.uniform(0.02, 0.1)
    if rng.random() < 0.5:
        r = 0.5
        return [Cylinder([0, 0, 0], [0, t, 0], r)], _pick(rng, ["a round plate", "a flat disk", "a disc",
                                                              "a thin round plate"])
    W = rng.uniform(0.3, 1.0)
    return [Hull.box([0, 0, 0], [0.5, t / 2, W / 2])], _pick(rng, [
        "a flat plate", "a thin rectangular plate", "a flat slab", "a square plate" if W > 0.85 else "a plank"])


def table(rng: Rng):
    L, W, h = rng.uniform(0.6, 1.0), rng.uniform(0.4, 0.9), rng.uniform(0.25, 0.8)
    t, lr = rng.uniform(0.03, 0.08), rng.uniform(0.025, 0.06)
    prims: list[Primitive] = [Hull.box([0, h, 0], [L / 2, t / 2, W / 2])]
    for x in (-L / 2 + lr * 1.5, L / 2 - lr * 1.5):
        for z in (-W / 2 + lr * 1.5, W / 2 - lr * 1.5):
            prims.append(Cylinder([x, 0, z], [x, h, z], lr))
    return prims, _pick(rng, ["a table", _phrase("a", _size_word(h, 0.25, 0.8, "low", "tall"), "table"),
                             "a table with four legs", "a flat table top on four legs"])


def tripod(rng: Rng):
    h = rng.uniform(0.5, 1.0)
    spread = rng.uniform(0.2, 0.5)
    lr = rng.uniform(0.02, 0.05)
    top = np.array([0, h, 0])
    prims: list[Primitive] = [Ellipsoid(top, [0.08, 0.06, 0.08])]
    for i in range(3):
        a = 2 * np.pi * i / 3
        prims.append(Capsule(top, [spread * np.cos(a), 0, spread * np.sin(a)], lr))
    return prims, _pick(rng, ["a tripod", "a three-legged stand", "a tripod with three legs",
                             _phrase("a", "wide" if spread > 0.38 else "narrow", "tripod")])


def comb(rng: Rng):
    k = int(rng.integers(5, 12))
    L, tl = rng.uniform(0.7, 1.0), rng.uniform(0.2, 0.6)
    spine = rng.uniform(0.05, 0.12)
    d = rng.uniform(0.05, 0.15)
    tr = rng.uniform(0.015, 0.035)
    prims: list[Primitive] = [Hull.box([0, tl + spine / 2, 0], [L / 2, spine / 2, d / 2])]
    for x in np.linspace(-L / 2 + tr, L / 2 - tr, k):
        prims.append(Capsule([x, tl + spine / 2, 0], [x, tr, 0], tr))
    return prims, _pick(rng, ["a comb", f"a comb with {'many' if k > 8 else 'a few'} teeth",
                             _phrase("a comb with", "long" if tl > 0.4 else "short", "teeth"), "a rake"])


def claw(rng: Rng):
    k = int(rng.integers(2, 6))
    pr = rng.uniform(0.1, 0.2)
    fl = rng.uniform(0.25, 0.5)
    curl = rng.uniform(0.2, 1.0)
    fr = rng.uniform(0.02, 0.05)
    prims: list[Primitive] = [Ellipsoid([0, fl, 0], [pr, pr * 0.6, pr])]
    for i in range(k):
        a = 2 * np.pi * i / k
        d = np.array([np.cos(a), 0, np.sin(a)])
        p0 = np.array([0, fl, 0]) + d * pr * 0.8
        p1 = p0 + d * fl * 0.5 + [0, -fl * 0.4, 0]
        p2 = p1 + d * fl * 0.5 * (1 - curl) + [0, -fl * 0.6, 0] - d * fl * 0.3 * curl
        prims += [Capsule(p0, p1, fr), Capsule(p1, p2, fr * 0.8)]
    return prims, _pick(rng, [f"a claw with {k} fingers", "a gripping claw",
                             _phrase("a", "curled" if curl > 0.6 else "", "claw"), "a robotic claw"])


def fingers(rng: Rng):
    k = int(rng.integers(3, 6))
    W = rng.uniform(0.3, 0.5)
    fl = rng.uniform(0.3, 0.6)
    fr = rng.uniform(0.025, 0.05)
    palm_h = rng.uniform(0.25, 0.4)
    prims: list[Primitive] = [Hull.box([0, palm_h / 2, 0], [0.06, palm_h / 2, W / 2])]
    bend = rng.uniform(0.0, 0.5)
    for z in np.linspace(-W / 2 + fr, W / 2 - fr, k):
        base = np.array([0, palm_h, z])
        mid = base + [bend * fl * 0.3, fl * 0.5, 0]
        prims += [Capsule(base, mid, fr), Capsule(mid, mid + [bend * fl * 0.5, fl * 0.5 * (1 - bend), 0], fr)]
    if rng.random() < 0.6:
        prims.append(Capsule([0, palm_h * 0.4, W / 2], [0.05, palm_h * 0.7, W / 2 + fl * 0.4], fr))
    return prims, _pick(rng, ["a hand with fingers", f"a hand with {k} fingers", "an open hand",
                             _phrase("a palm with", "long" if fl > 0.45 else "short", "fingers")])


def spring(rng: Rng):
    turns = rng.uniform(2.0, 6.0)
    R, h = rng.uniform(0.2, 0.4), rng.uniform(0.5, 1.0)
    wr = rng.uniform(0.025, 0.06)
    n = int(12 * turns)
    s = np.linspace(0, 1, n + 1)
    pts = np.stack([R * np.cos(2 * np.pi * turns * s), h * s, R * np.sin(2 * np.pi * turns * s)], 1)
    prims: list[Primitive] = [Capsule(pts[i], pts[i + 1], wr) for i in range(n)]
    return prims, _pick(rng, ["a spring", "a coil spring", "a helix",
                             _phrase("a", "tightly wound" if turns / h > 6 else "loose", "coil")])


def cup(rng: Rng):
    r, h = rng.uniform(0.2, 0.4), rng.uniform(0.3, 0.9)
    wall = rng.uniform(0.02, 0.06)
    prims: list[Primitive] = [Cylinder([0, 0, 0], [0, h, 0], r, r - wall), Cylinder([0, 0, 0], [0, wall, 0], r - wall * 0.5)]
    handle = rng.random() < 0.5
    if handle:
        hr = h * 0.25
        prims.append(Torus([r + hr * 0.6, h * 0.55, 0], hr, wall * 0.8, rot_x(np.pi / 2)))
    return prims, _pick(rng, ["a cup", "a mug with a handle" if handle else "a cup without a handle",
                             _phrase("a", "tall" if h > 2.2 * r else "short", "cup"), "a hollow cylinder cup"])


def bridge(rng: Rng):
    L, W = rng.uniform(0.8, 1.0), rng.uniform(0.2, 0.4)
    h, t = rng.uniform(0.2, 0.5), rng.uniform(0.03, 0.07)
    k = int(rng.integers(2, 5))
    pr = rng.uniform(0.03, 0.06)
    prims: list[Primitive] = [Hull.box([0, h, 0], [L / 2, t / 2, W / 2])]
    for x in np.linspace(-L / 2 + pr, L / 2 - pr, k):
        prims.append(Hull.box([x, h / 2, 0], [pr, h / 2, W / 2 * 0.8]))
    return prims, _pick(rng, ["a bridge", f"a bridge on {k} pillars", "a flat bridge deck on pillars",
                             _phrase("a", "high" if h > 0.38 else "low", "bridge")])


def box(rng: Rng):
    half = np.array([0.5, rng.uniform(0.15, 0.5), rng.uniform(0.2, 0.5)])
    cube = half.min() > 0.42
    return [Hull.box([0, 0, 0], half)], _pick(rng, [
        "a cube" if cube else "a box", "a rectangular block", "a brick" if half[1] < 0.3 else "a box",
        "a cube-like box"])


def pyramid(rng: Rng):
    b, h = rng.uniform(0.4, 0.5), rng.uniform(0.4, 1.0)
    k = int(rng.integers(3, 5))
    base = [[b * np.cos(2 * np.pi * i / k), 0, b * np.sin(2 * np.pi * i / k)] for i in range(k)]
    return [Hull(np.array(base + [[0, h, 0]]))], _pick(rng, [
        "a pyramid", f"a {'triangular' if k == 3 else 'square'} pyramid",
        _phrase("a", "tall" if h > 0.75 else "squat", "pyramid"), "a pointed pyramid"])


def pillar(rng: Rng):
    r, h = rng.uniform(0.08, 0.3), rng.uniform(0.6, 1.0)
    return [Cylinder([0, 0, 0], [0, h, 0], r)], _pick(rng, [
        "a cylinder", "a pillar", _phrase("a", "thin" if r < 0.15 else "thick", "upright cylinder"),
        "a column"])


_COUNT = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight", 10: "ten",
          12: "twelve", 14: "fourteen", 16: "sixteen"}


def _leg(hip, foot, radius: float, knee: float, side: float) -> list[Primitive]:
    """One leg from ``hip`` to ``foot``, its knee bent outward (along ``side`` z) by ``knee``."""
    hip, foot = np.asarray(hip, float), np.asarray(foot, float)
    mid = 0.5 * (hip + foot) + np.array([0.0, 0.1 * knee, side * 0.5 * knee])
    return [Capsule(hip, mid, radius), Capsule(mid, foot, radius * 0.85)]


def segmented(rng: Rng):
    """A caterpillar or centipede: a chain of touching segments along x, with or without a pair of
    short legs under each segment."""
    n = int(rng.integers(3, 9))
    r = rng.uniform(0.08, 0.16)
    squash = rng.uniform(0.6, 1.0)
    legged = rng.random() < 0.6
    ll = rng.uniform(0.05, 0.2) if legged else 0.0
    y = ll + r * squash
    prims: list[Primitive] = []
    for i in range(n):
        x = i * 1.6 * r
        prims.append(Ellipsoid([x, y, 0], [r, r * squash, r * rng.uniform(0.9, 1.2)]))
        if legged:
            for side in (-1.0, 1.0):
                prims += _leg([x, y, side * 0.5 * r], [x, 0.0, side * (0.9 * r + 0.5 * ll)], r * 0.25, 0.3 * ll, side)
    prims.append(Ellipsoid([(n - 0.4) * 1.6 * r, y + 0.3 * r, 0], [r * 1.1, r * squash * 1.1, r * 1.1]))
    if legged:
        cap = _pick(rng, [f"a centipede with {_COUNT.get(2 * n, 'many')} legs" if n >= 6 else
                          f"a segmented crawler with {_COUNT.get(2 * n, 'many')} legs",
                          f"a segmented body with {_COUNT[n]} segments on short legs",
                          _phrase("a", _size_word(ll, 0.05, 0.2, "low", "raised"), "many-legged segmented crawler")])
    else:
        cap = _pick(rng, [f"a caterpillar with {_COUNT[n]} segments", "a segmented worm",
                          _phrase("a", "flat" if squash < 0.75 else "round", "segmented body without legs")])
    return prims, cap


def lopsided(rng: Rng):
    """A body on an odd number of legs, or a sloping body on legs longer at one end than the other."""
    L, H, W = rng.uniform(0.6, 1.2), rng.uniform(0.15, 0.35), rng.uniform(0.3, 0.55)
    lr = rng.uniform(0.03, 0.08)
    kind = _pick(rng, ["three", "five", "raked"])
    front = rng.uniform(0.2, 0.6)
    back = front if kind != "raked" else front * rng.choice([rng.uniform(0.3, 0.6), rng.uniform(1.6, 2.5)])
    back = float(np.clip(back, front - 0.4 * L, front + 0.4 * L))  # a slope of at most 0.5 (27 degrees)
    pairs = 3 if kind == "five" else 2
    xs = np.linspace(0.4, -0.4, pairs) * L
    lens = np.linspace(front, back, pairs)
    slope = (front - back) / (0.8 * L)  # the body's axis tilts so that every foot stands on y = 0
    legs = [(x, side, ln) for x, ln in zip(xs, lens) for side in (-1.0, 1.0)]
    if kind != "raked":  # drop one leg: the body stands on an odd number
        legs.pop(int(rng.integers(len(legs))))
    centre_y = float(np.mean(lens)) + 0.3 * H
    prims: list[Primitive] = [Ellipsoid([0, centre_y, 0], [L / 2, H / 2, W / 2], rot_z(np.arctan(slope)))]
    for x, side, ln in legs:
        hip_y = centre_y + slope * x
        prims += _leg([x, hip_y, side * 0.35 * W], [x, 0.0, side * (0.4 * W + 0.2 * ln)], lr, 0.1, side)
    legs_word = _leg_words(rng, float(np.mean(lens)), lr)
    if kind == "raked":
        longer, shorter = ("front", "back") if front > back else ("back", "front")
        cap = _pick(rng, [f"a body on long {longer} legs and short {shorter} legs",
                          f"a four-legged creature with longer {longer} legs", "a sloping body on four uneven legs"])
    else:
        word = _COUNT[len(legs)]
        cap = _pick(rng, [f"a {word}-legged creature", _phrase("a lopsided body on", word, legs_word, "legs"),
                          f"an asymmetric animal with {word} legs"])
    return prims, cap


def lizard(rng: Rng):
    """A long low body on four short splayed legs with a long tail (a crawler's layout)."""
    L, H, W = rng.uniform(0.5, 0.9), rng.uniform(0.08, 0.18), rng.uniform(0.15, 0.3)
    ll, lr = rng.uniform(0.06, 0.2), rng.uniform(0.025, 0.05)
    y = ll * 0.6 + H / 2
    prims: list[Primitive] = [Ellipsoid([0, y, 0], [L / 2, H / 2, W / 2])]
    for x in (0.3 * L, -0.3 * L):
        for side in (-1.0, 1.0):
            prims += _leg([x, y, side * 0.4 * W], [x + 0.05 * L, 0.0, side * (0.5 * W + ll)], lr, 0.5 * ll, side)
    tl = rng.uniform(0.4, 1.0) * L
    curve = rng.uniform(-0.25, 0.25)
    tail = np.array([[-L / 2 + 0.05, y, 0], [-L / 2 - tl / 2, y * 0.6, curve * tl / 2], [-L / 2 - tl, y * 0.3, curve * tl]])
    prims += [Capsule(tail[0], tail[1], H * 0.35), Capsule(tail[1], tail[2], H * 0.2)]
    prims.append(Ellipsoid([L / 2 + 0.08, y, 0], [0.12, H * 0.4, W * 0.35]))
    return prims, _pick(rng, ["a lizard", _phrase("a lizard with a", _size_word(tl / L, 0.4, 1.0, "short", "long"),
                                                  "tail"),
                              "a crocodile", "a low body on four short legs with a tail"])


def pincer_arms(rng: Rng):
    """A body with one or two arms reaching forward (+x), each ending in a two-pronged gripper."""
    L, H, W = rng.uniform(0.4, 0.8), rng.uniform(0.15, 0.35), rng.uniform(0.3, 0.6)
    legged = rng.random() < 0.5
    ll = rng.uniform(0.1, 0.3) if legged else 0.0
    y = ll + H / 2
    prims: list[Primitive] = [Hull.box([0, y, 0], [L / 2, H / 2, W / 2])] if rng.random() < 0.5 else \
        [Ellipsoid([0, y, 0], [L / 2, H / 2, W / 2])]
    if legged:
        for x in (0.3 * L, -0.3 * L):
            for side in (-1.0, 1.0):
                prims += _leg([x, y, side * 0.35 * W], [x, 0.0, side * (0.45 * W + 0.3 * ll)], 0.035, 0.2 * ll, side)
    arms = int(rng.integers(1, 3))
    reach, ar = rng.uniform(0.25, 0.6), rng.uniform(0.03, 0.06)
    lift = rng.uniform(-0.1, 0.3)
    prong = rng.uniform(0.1, 0.25)
    for z in ([0.0] if arms == 1 else [-0.3 * W, 0.3 * W]):
        base = np.array([L / 2 - 0.05, y, z])
        tip = base + np.array([reach, lift * reach, 0.4 * z])
        prims.append(Capsule(base, tip, ar))
        for dz in (-1.0, 1.0):
            prims.append(Capsule(tip, tip + np.array([prong, -0.3 * prong, dz * 0.4 * prong]), ar * 0.7))
    if arms == 1:
        cap = _pick(rng, ["a robot with a gripper arm", "a body with one arm ending in a pincer",
                          _phrase("a", "legged" if legged else "", "body with a", _size_word(reach, 0.25, 0.6, "short",
                                                                                             "long"), "gripper arm")])
    else:
        cap = _pick(rng, ["a crab with two pincers" if legged else "a robot with two gripper arms",
                          "a body with two arms reaching forward",
                          _phrase("a", "legged" if legged else "", "body with two", _size_word(reach, 0.25, 0.6, "short",
                                                                                             "long"), "pincer arms")])
    return prims, cap


def finned(rng: Rng):
    """A flat body with a fin or flipper on each side and sometimes a tail fin (a ray, a seal)."""
    L, H, W = rng.uniform(0.5, 1.0), rng.uniform(0.08, 0.2), rng.uniform(0.2, 0.4)
    y = H / 2
    prims: list[Primitive] = [Ellipsoid([0, y, 0], [L / 2, H / 2, W / 2])]
    span, chord = rng.uniform(0.2, 0.6), rng.uniform(0.15, 0.4) * L
    sweep = rng.uniform(0.0, 0.3)
    x = rng.uniform(-0.1, 0.2) * L
    for side in (-1.0, 1.0):
        root = np.array([x, y, side * 0.4 * W])
        tip = np.array([x - sweep, 0.02, side * (0.4 * W + span)])
        prims.append(Hull(np.array([root + [chord / 2, 0.02, 0], root + [chord / 2, -0.02, 0],
                                    root + [-chord / 2, 0.02, 0], root + [-chord / 2, -0.02, 0],
                                    tip + [0.03, 0.01, 0], tip + [-0.03, -0.01, 0]])))
    tail_fin = rng.random() < 0.6
    if tail_fin:
        t = rng.uniform(0.1, 0.25)
        x0 = -L / 2 + 0.03
        prims.append(Hull(np.array([[x0, y + 0.02, 0], [x0, y - 0.02, 0], [x0 - t, y + 0.01, t],
                                    [x0 - t, y - 0.01, t], [x0 - t, y + 0.01, -t], [x0 - t, y - 0.01, -t]])))
    fins = _size_word(span, 0.2, 0.6, "small", "wide")
    return prims, _pick(rng, [_phrase("a flat body with two", fins, "side fins") + (" and a tail fin" if tail_fin else ""),
                              "a manta ray" if span > 0.4 else "a seal with flippers",
                              _phrase("a", fins, "finned swimmer"), "a flat creature with flippers"])


FAMILIES: dict[str, Family] = {
    "quadruped": quadruped, "hexapod": hexapod, "spider": spider, "biped": biped, "horned": horned,
    "camel": camel, "winged": winged, "snake": snake, "turtle": turtle, "fish": fish,
    "ball": ball, "star": star, "torus": torus, "arch": arch, "wedge": wedge, "plate": plate,
    "table": table, "tripod": tripod, "comb": comb, "claw": claw, "fingers": fingers,
    "spring": spring, "cup": cup, "bridge": bridge, "box": box, "pyramid": pyramid, "pillar": pillar,
    "segmented": segmented, "lopsided": lopsided, "lizard": lizard, "pincer_arms": pincer_arms, "finned": finned,
}

# A prompt per family naming it, for the prompt-fidelity evaluation and sample sheets.
FAMILY_PROMPTS: dict[str, str] = {
    "quadruped": "a four-legged animal", "hexapod": "a six-legged insect", "spider": "an eight-legged spider",
    "biped": "a two-legged creature", "horned": "a horned animal", "camel": "a camel with a hump",
    "winged": "a creature with a pair of wings", "snake": "a snake", "turtle": "a turtle", "fish": "a fish",
    "ball": "a ball", "star": "a star", "torus": "a torus", "arch": "an arch", "wedge": "a wedge",
    "plate": "a flat plate", "table": "a table", "tripod": "a tripod", "comb": "a comb",
    "claw": "a gripping claw", "fingers": "a hand with fingers", "spring": "a spring", "cup": "a cup",
    "bridge": "a bridge", "box": "a box", "pyramid": "a pyramid", "pillar": "a cylinder",
    "segmented": "a caterpillar", "lopsided": "a three-legged creature", "lizard": "a lizard",
    "pincer_arms": "a robot with a gripper arm", "finned": "a flat body with two side fins",
}
