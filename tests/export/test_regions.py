"""Actuator regions: one watertight mesh each, volumes adding up to the whole, fibres and centroids."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from diffusebot_cli.artifacts import read_ply
from diffusebot_cli.runs.export import ExportOptions, export_design
from tests.export.helpers import write_designed, write_robotized


@pytest.mark.parametrize("maker, primitive, groups", [(write_robotized, "sphere", 4), (write_designed, "quadruped", 4)])
def test_regions_partition_the_part(tmp_path, maker, primitive, groups):
    src = tmp_path / "in.h5"
    robot = maker(src, primitive=primitive)
    regions = tmp_path / "regions"
    export_design(src, ExportOptions(meshes=[tmp_path / "part.stl"], actuators=regions))
    whole = trimesh.load_mesh(tmp_path / "part.stl")
    doc = json.loads((regions / "regions.json").read_text())
    assert [r["label"] for r in doc["regions"]] == list(range(groups))
    total = 0.0
    for record in doc["regions"]:
        mesh = trimesh.load_mesh(regions / record["mesh"])
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
        assert record["volume_mm3"] == pytest.approx(mesh.volume, rel=1e-4)
        assert record["particles"] == int((robot.actuator == record["label"]).sum())
        # crawling fibres are parallel to gravity: workspace +y is the export's +z
        assert record["fibre_direction"] == pytest.approx([0.0, 0.0, 1.0], abs=1e-6)
        centroid = np.asarray(record["centroid_mm"])
        assert np.all(centroid > whole.bounds[0]) and np.all(centroid < whole.bounds[1])
        start, end = (np.asarray(p) for p in record["tendon_span_mm"])
        assert end[2] > start[2] and np.allclose(end[:2], start[:2])  # a span along the fibre
        total += mesh.volume
    assert total == pytest.approx(whole.volume, rel=0.05)
    # the k-means groups of a crawler lie in four quadrants of the ground plane
    cents = np.array([r["centroid_mm"] for r in doc["regions"]])[:, :2]
    mid = np.asarray(whole.bounds).mean(axis=0)[:2]
    assert len({tuple(np.sign(c - mid)) for c in cents}) == 4


def test_coloured_surface_ply_has_one_colour_per_region(tmp_path):
    src = tmp_path / "robot.h5"
    write_robotized(src)
    export_design(src, ExportOptions(actuators=tmp_path / "regions"))
    cloud = read_ply(tmp_path / "regions" / "regions.ply")
    colours = {tuple(c) for c in cloud["colors"]}
    assert len(colours) == 4
    mesh = trimesh.load_mesh(tmp_path / "regions" / "regions.ply")
    assert mesh.is_watertight
