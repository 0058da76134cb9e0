"""Voronoi-lattice infill: watertight, shell intact, density falling as the spacing grows."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.export.lattice import voronoi_lattice

CUBE_MM = 14.0


@pytest.fixture(scope="module")
def cube() -> trimesh.Trimesh:
    return trimesh.creation.box(extents=[CUBE_MM] * 3)


@pytest.fixture(scope="module")
def lattices(cube):
    return {s: voronoi_lattice(cube, spacing_mm=s, beam_mm=0.6, shell_mm=1.0) for s in (3.0, 4.5)}


def test_lattice_is_watertight_and_keeps_the_outer_surface(cube, lattices):
    for lat in lattices.values():
        assert lat.mesh.is_watertight and lat.mesh.is_winding_consistent
        assert lat.mesh.bounds == pytest.approx(cube.bounds, abs=1e-4)
        assert lat.mesh.volume == pytest.approx(lat.relative_density * cube.volume, rel=1e-6)
        # at least the 1 mm shell, well short of solid
        shell = CUBE_MM**3 - (CUBE_MM - 2.0) ** 3
        assert shell / CUBE_MM**3 < lat.relative_density < 0.9
        # one body: the outer surface plus the foam's sealed cavity
        shells = lat.mesh.split(only_watertight=False)
        assert sum(s.volume > 0 for s in shells) == 1


def test_density_falls_as_spacing_grows(lattices):
    assert lattices[3.0].relative_density > lattices[4.5].relative_density
    assert lattices[3.0].beams > lattices[4.5].beams


def test_foam_reaches_the_core(lattices):
    # a section through the middle cuts beams: more than the one outer and one inner shell loop
    lat = lattices[3.0]
    section = lat.mesh.section(plane_origin=[0, 0, 0.37], plane_normal=[0, 0, 1])
    assert len(section.entities) > 10


@pytest.mark.parametrize(
    "kwargs, message",
    [({"beam_mm": 0.0}, "--beam-mm"), ({"spacing_mm": 0.5, "beam_mm": 0.4}, "--spacing-mm"),
     ({"shell_mm": -1.0}, "--shell-mm"), ({"shell_mm": 8.0}, "thicker than twice")],
)
def test_bad_parameters_are_refused(cube, kwargs, message):
    with pytest.raises(DiffusebotError) as err:
        voronoi_lattice(cube, **{"spacing_mm": 3.0, "beam_mm": 0.4, "shell_mm": 1.0, **kwargs})
    assert message in err.value.for_cli()


def test_same_seed_same_lattice(cube):
    a = voronoi_lattice(cube, 5.0, 0.6, 1.0, seed=3)
    b = voronoi_lattice(cube, 5.0, 0.6, 1.0, seed=3)
    assert a.relative_density == b.relative_density and np.array_equal(a.mesh.vertices, b.mesh.vertices)


def test_cutaway_render_shows_the_cut_and_the_foam(lattices, tmp_path):
    from PIL import Image

    from diffusebot_cli.export.render import cutaway_png

    path = cutaway_png(lattices[4.5].mesh, tmp_path / "cut.png", size=(240, 180))
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)
    red = (rgb[..., 0] > 120) & (rgb[..., 1] < 80) & (rgb[..., 2] < 80)
    skin = (rgb[..., 2] > rgb[..., 0] + 10) & (rgb.sum(-1) < 700)
    assert red.sum() > 500  # the cut shell and beams
    rows, cols = np.nonzero(red)
    inner = skin[rows.min() + 15: rows.max() - 15, cols.min() + 15: cols.max() - 15]
    assert inner.sum() > 100  # foam cells seen through the cut, inside the red frame
