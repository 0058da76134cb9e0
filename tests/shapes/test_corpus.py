"""The procedural corpus: families, determinism, normalised frame, split, primitive sampling."""

import numpy as np
import pytest

from diffusebot_cli.shapes import FAMILIES, FAMILY_PROMPTS, build_corpus, is_held_out, make_shape
from diffusebot_cli.shapes.primitives import Capsule, Cylinder, Ellipsoid, Hull, Torus, union_surface


def test_at_least_twenty_families_each_with_a_prompt():
    assert len(FAMILIES) >= 20 and set(FAMILY_PROMPTS) == set(FAMILIES)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_shape_is_deterministic_normalised_and_captioned(family):
    a, b = make_shape(family, 3, 256), make_shape(family, 3, 256)
    assert np.array_equal(a.points, b.points) and a.caption == b.caption and a.caption.strip()
    assert a.points.shape == (256, 3) and a.points.dtype == np.float32
    ext = a.points.max(0) - a.points.min(0)
    assert np.isclose(ext.max(), 2.0, atol=1e-5)  # the frame [-1, 1]
    np.testing.assert_allclose((a.points.max(0) + a.points.min(0)) / 2, 0, atol=1e-5)
    assert not np.array_equal(a.points, make_shape(family, 4, 256).points)


def test_held_out_split_is_disjoint():
    train = build_corpus(20, 64, "train", families=["ball", "table"])
    test = build_corpus(20, 64, "test", families=["ball", "table"])
    assert len(train["points"]) == 36 and len(test["points"]) == 4
    assert all(is_held_out(i) for i in test["index"]) and not any(is_held_out(i) for i in train["index"])


def test_legged_shapes_stand_on_legs():
    # the lowest 10% of a quadruped is four separate feet, not a body: few points near the centre
    pts = make_shape("quadruped", 0, 2048).points
    low = pts[pts[:, 1] < pts[:, 1].min() + 0.1]
    assert len(low) > 20
    assert np.mean(np.abs(low[:, 0]) < 0.2) < 0.2


@pytest.mark.parametrize("prim,area", [
    (Capsule([0, 0, 0], [1, 0, 0], 0.5), 2 * np.pi * 0.5 + 4 * np.pi * 0.25),
    (Hull.box([0, 0, 0], [0.5, 1.0, 1.5]), 2 * (1 * 2 + 1 * 3 + 2 * 3)),
    (Ellipsoid([0, 0, 0], [1, 1, 1]), 4 * np.pi),
    (Cylinder([0, 0, 0], [0, 2, 0], 1.0), 2 * np.pi * 2 + 2 * np.pi),
    (Torus([0, 0, 0], 1.0, 0.25), 4 * np.pi**2 * 0.25),
])
def test_primitive_area_and_samples_on_surface(prim, area):
    assert np.isclose(prim.area(), area, rtol=0.01)
    pts = prim.sample(500, np.random.default_rng(0))
    assert not prim.inside(pts, 1e-6).any() and prim.inside(pts, -1e-6).all()


def test_union_surface_drops_buried_points():
    a, b = Ellipsoid([0, 0, 0], [1, 1, 1]), Ellipsoid([0.5, 0, 0], [1, 1, 1])
    pts = union_surface([a, b], 2000, np.random.default_rng(0))
    assert not (a.inside(pts, 1e-3) | b.inside(pts, 1e-3)).any()
    # uniform by area: the two visible caps are equal, so the split is about half-half
    assert abs(np.mean(pts[:, 0] > 0.25) - 0.5) < 0.05


def test_lopsided_bodies_stand_on_the_legs_their_captions_count():
    # feet are the separate clusters of the lowest points; a leg that stops short of the ground
    # (the sloping body's short legs, say) leaves fewer clusters than the caption's count
    from scipy.cluster.hierarchy import fcluster, linkage

    words = {"three": 3, "five": 5}
    agree = 0
    for i in range(30):
        shape = make_shape("lopsided", i, 2048)
        low = shape.points[shape.points[:, 1] < shape.points[:, 1].min() + 0.08]
        feet = len(set(fcluster(linkage(low[:, [0, 2]], "single"), 0.12, "distance")))
        agree += feet == next((n for w, n in words.items() if w in shape.caption), 4)
    assert agree >= 26
