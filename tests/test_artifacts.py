"""Round trips and validation of every artifact kind and of PLY point clouds."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from diffusebot_cli import artifacts
from diffusebot_cli.artifacts import SCHEMA, read_artifact, read_ply, schema_markdown, write_artifact, write_ply
from diffusebot_cli.errors import ArtifactError

from .conftest import REPO

SIZES = {"S": 2, "P": 64, "N": 50, "T": 5, "A": 4, "D": 16, "B": 3, "V": 8, "F": 12, "H": 7, "K": 4, "E": 6, "W": 5}


def example_data(kind: str, required_only: bool = False) -> dict[str, np.ndarray]:
    """Random data of every dataset of ``kind`` with consistent symbolic sizes."""
    rng = np.random.default_rng(0)
    out = {}
    for name, spec in SCHEMA[kind].items():
        if required_only and not spec.required:
            continue
        shape = tuple(SIZES[s] if isinstance(s, str) else s for s in spec.shape)
        if spec.dtype == "int32":
            out[name] = rng.integers(-1, 4, size=shape).astype(np.int32)
        elif spec.bounds is not None:  # inside (low, high]
            low = spec.bounds[0]
            out[name] = (low + min(spec.bounds[1] - low, 1.0) * rng.uniform(0.05, 1.0, size=shape)).astype(spec.dtype)
        else:
            out[name] = rng.standard_normal(shape).astype(spec.dtype)
    return out


@pytest.mark.parametrize("kind", list(SCHEMA))
def test_round_trip_every_kind(tmp_path, kind):
    data = example_data(kind)
    if kind == "design":
        data["controller/phase"] = np.zeros(4, np.float32)
    parent = tmp_path / "parent.txt"
    parent.write_text("hello")
    path = write_artifact(
        tmp_path / f"{kind}.h5", kind, data, config={"task": "crawling", "n": 3}, seed=7, parents=[parent],
        attrs={"note": "x"},
    )
    art = read_artifact(path, kind)
    assert art.kind == kind and art.seed == 7
    assert art.config == {"task": "crawling", "n": 3}
    assert art.parents[0]["sha256"] == "2cf24dba5fb0a30e26e83b2ac5b9e29e1b161e5c1fa7425e73043362938b9824"
    assert art.attrs["note"] == "x" and art.attrs["schema_version"] == artifacts.SCHEMA_VERSION
    for name, arr in data.items():
        np.testing.assert_array_equal(art.data[name], arr)
        assert art.data[name].dtype == arr.dtype


def test_large_datasets_are_chunked_and_compressed(tmp_path):
    data = example_data("rollout")
    data["positions"] = np.zeros((40, 200, 3), np.float32)
    data["body"] = np.zeros(200, np.int32)
    data["actuation"] = np.zeros((40, 4), np.float32)
    path = write_artifact(tmp_path / "r.h5", "rollout", data)
    with h5py.File(path) as fh:
        assert fh["positions"].compression == "gzip" and fh["positions"].chunks is not None
        assert fh["body"].compression is None


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.pop("positions"), "missing required dataset 'positions'"),
        (lambda d: d.__setitem__("positions", d["positions"].astype(np.float64)), "has dtype float64"),
        (lambda d: d.__setitem__("fibre", np.zeros((3, 3), np.float32)), "axis 0 has size 3"),
        (lambda d: d.__setitem__("stiffness", np.full(50, np.nan, np.float32)), "NaN or Inf"),
        (lambda d: d.__setitem__("positions", np.zeros((0, 3), np.float32)), "is empty"),
        (lambda d: d.__setitem__("extra", np.zeros(3, np.float32)), "unexpected dataset 'extra'"),
    ],
)
def test_write_refuses_bad_data_and_leaves_nothing(tmp_path, mutate, message):
    data = example_data("robot", required_only=True)
    mutate(data)
    with pytest.raises(ArtifactError, match=message):
        write_artifact(tmp_path / "robot.h5", "robot", data)
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_previous_file(tmp_path):
    path = write_artifact(tmp_path / "robot.h5", "robot", example_data("robot", required_only=True))
    before = path.read_bytes()

    class Boom(Exception):
        pass

    with pytest.raises(Boom):
        with artifacts.atomic_path(path) as tmp:
            tmp.write_bytes(b"half")
            raise Boom
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["robot.h5"]


def test_read_refuses_wrong_kind_newer_schema_and_truncation(tmp_path):
    path = write_artifact(tmp_path / "s.h5", "samples", example_data("samples"))
    with pytest.raises(ArtifactError, match="is a samples artifact, expected robot"):
        read_artifact(path, "robot")
    with h5py.File(path, "a") as fh:
        fh.attrs["schema_version"] = artifacts.SCHEMA_VERSION + 1
    with pytest.raises(ArtifactError, match="newer than this diffusebot reads"):
        read_artifact(path)
    truncated = tmp_path / "t.h5"
    truncated.write_bytes(path.read_bytes()[:300])
    with pytest.raises(ArtifactError, match="not a readable HDF5 file"):
        read_artifact(truncated)
    plain = tmp_path / "plain.h5"
    with h5py.File(plain, "w") as fh:
        fh["x"] = np.zeros(3)
    with pytest.raises(ArtifactError, match="missing root attribute"):
        read_artifact(plain)


def test_ply_round_trip_with_colors_and_labels(tmp_path):
    rng = np.random.default_rng(1)
    pts = rng.standard_normal((100, 3)).astype(np.float32)
    colors = rng.integers(0, 255, (100, 3)).astype(np.uint8)
    labels = rng.integers(-1, 4, 100).astype(np.int32)
    path = write_ply(tmp_path / "c.ply", pts, colors, labels)
    assert path.read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")
    cloud = read_ply(path)
    np.testing.assert_array_equal(cloud["points"], pts)
    np.testing.assert_array_equal(cloud["colors"], colors)
    np.testing.assert_array_equal(cloud["labels"], labels)


def test_ply_ascii_is_read(tmp_path):
    path = tmp_path / "a.ply"
    path.write_text("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n0 1 2\n3 4 5\n")
    np.testing.assert_array_equal(read_ply(path)["points"], [[0, 1, 2], [3, 4, 5]])


def test_ply_refuses_empty_and_truncated(tmp_path):
    with pytest.raises(ArtifactError, match="N > 0"):
        write_ply(tmp_path / "e.ply", np.zeros((0, 3)))
    path = write_ply(tmp_path / "c.ply", np.ones((10, 3)))
    cut = tmp_path / "cut.ply"
    cut.write_bytes(path.read_bytes()[:-20])
    with pytest.raises(ArtifactError, match="truncated"):
        read_ply(cut)


def test_docs_match_schema():
    assert (REPO / "docs" / "artifacts.md").read_text() == schema_markdown()


def test_an_epoch_without_training_is_a_nan_loss_and_nothing_else_may_be_nan(tmp_path):
    data = example_data("embedding")
    data["history/loss"][0] = np.nan
    write_artifact(tmp_path / "ok.h5", "embedding", data)
    assert np.isnan(read_artifact(tmp_path / "ok.h5", "embedding").data["history/loss"][0])
    for name, value in (("history/loss", np.inf), ("embedding", np.nan)):
        bad = example_data("embedding")
        bad[name][0] = value
        with pytest.raises(ArtifactError, match="NaN or Inf"):
            write_artifact(tmp_path / "bad.h5", "embedding", bad)
