"""The artifact schema: read, write and validate every HDF5 artifact kind, and PLY point clouds.

Every HDF5 artifact carries the root attributes ``kind``, ``schema_version``, ``created_by``,
``config`` (the resolved recipe as YAML text), ``seed`` and ``parents`` (JSON list of input paths
with their SHA-256). Datasets are declared once, in :data:`SCHEMA`; ``docs/artifacts.md`` is
generated from it (``python -m diffusebot_cli.artifacts > docs/artifacts.md``) and a test checks
that the two agree.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import yaml

from diffusebot_cli import __version__
from diffusebot_cli.errors import ArtifactError
from diffusebot_cli.outputs import guard_replace, replaced

SCHEMA_VERSION = 1

# Datasets at or above this many elements are chunked and gzip-compressed.
COMPRESS_MIN_ELEMENTS = 4096

Shape = tuple[int | str, ...]


@dataclass(frozen=True)
class DatasetSpec:
    """One dataset of an artifact kind.

    Parameters
    ----------
    dtype : the numpy dtype the dataset is stored as.
    shape : ints are fixed sizes, strings are symbolic sizes that must agree across datasets.
    required : whether the dataset must be present.
    doc : one line for ``docs/artifacts.md``.
    """

    dtype: str
    shape: Shape
    required: bool
    doc: str
    bounds: tuple[float, float] | None = None  # values must lie in (low, high]
    nan_ok: bool = False  # NaN is a value (its meaning in ``doc``); Inf never is


def _req(dtype: str, shape: Shape, doc: str, bounds: tuple[float, float] | None = None) -> DatasetSpec:
    return DatasetSpec(dtype, shape, True, doc, bounds)


def _opt(dtype: str, shape: Shape, doc: str, bounds: tuple[float, float] | None = None) -> DatasetSpec:
    return DatasetSpec(dtype, shape, False, doc, bounds)


_ROBOT: dict[str, DatasetSpec] = {
    "positions": _req("float32", ("N", 3), "solid particle positions in the task's local workspace frame"),
    "actuator": _req("int32", ("N",), "actuator group of each particle, -1 for passive material"),
    "fibre": _req("float32", ("N", 3), "unit muscle fibre direction of each particle"),
    "stiffness": _req("float32", ("N",), "Young's modulus of each particle, > 0", bounds=(0.0, math.inf)),
    "fill": _opt("float32", ("N",), "share of its lattice cell each particle fills, (0, 1] (1 when absent)",
                 bounds=(0.0, 1.0)),
    "mesh/vertices": _opt("float32", ("V", 3), "reconstructed surface mesh vertices (workspace frame)"),
    "mesh/faces": _opt("int32", ("F", 3), "reconstructed surface mesh triangles"),
    "source_points": _opt("float32", ("P", 3), "the surface point cloud (x0_hat) the robot was made from"),
}

SCHEMA: dict[str, dict[str, DatasetSpec]] = {
    "samples": {
        "points": _req("float32", ("S", "P", 3), "generated surface point clouds, one per sample"),
        "embedding": _opt("float32", ("D",), "the conditioning vector c the samples were drawn with"),
    },
    "robot": dict(_ROBOT),
    "rollout": {
        "positions": _req("float32", ("T", "N", 3), "particle positions at every frame (robot and objects)"),
        "actuation": _req("float32", ("T", "A"), "actuation of each actuator group at every frame"),
        "body": _req("int32", ("N",), "body id of each particle: 0 robot, 1.. objects"),
    },
    "embedding": {
        "embedding": _req("float32", ("D",), "the optimised conditioning vector c"),
        "buffer/points": _opt("float32", ("B", "P", 3), "the online dataset D of Algorithm 1: samples"),
        "buffer/scores": _opt("float32", ("B",), "the task score of each buffered sample"),
        "buffer/order": _opt("int64", ("B",), "arrival order of each buffered sample (larger is newer)"),
        "coordinates": _opt("float32", ("K",), "embed_opt.space captions: the trained w of c = start + w B"),
        "history/loss": DatasetSpec("float32", ("E",), False, "Eq. 5's mean loss in each epoch, NaN in one that did "
                                    "not train", nan_ok=True),
        "incumbent": _opt("float32", ("W",), "embed_opt.accept paired: the trained c (or w) before its untested step"),
    },
    "design": {
        **_ROBOT,
        "history/t": _opt("int32", ("H",), "diffusion time (co-design) or step index (baselines) of each history entry"),
        "history/score": _opt("float32", ("H",), "task score of the design at each history entry"),
        "history/loss": _opt("float32", ("H",), "task loss of the design at each history entry"),
        "history/x0_hat": _opt("float32", ("H", "P", 3), "the predicted clean sample at each co-design step"),
        "history/score_term": _opt("float32", ("H",), "co-design: RMS of Eq. 6's score term, mean over the K steps"),
        "history/physics_term": _opt("float32", ("H",), "co-design: RMS of Eq. 6's physics term (kappa g, capped)"),
        "history/control_change": _opt("float32", ("H",), "co-design: Eq. 7's relative controller change over K steps"),
    },
}

# Dataset groups whose members are free-form (controller parameters, histories, RNG state):
# any name below these prefixes is accepted, checked only for finiteness and non-emptiness.
OPEN_GROUPS: dict[str, tuple[str, ...]] = {
    "samples": (),
    "robot": (),
    "rollout": (),
    "embedding": ("history/", "optimizer/", "incumbent_optimizer/"),
    "design": ("controller/", "history/"),
}

ROOT_ATTRS = ("kind", "schema_version", "created_by", "config", "seed", "parents")


@dataclass
class Artifact:
    """An artifact read from disk."""

    kind: str
    path: Path
    data: dict[str, np.ndarray]
    attrs: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    seed: int | None = None
    parents: list[dict[str, str]] = field(default_factory=list)


def sha256_file(path: str | os.PathLike) -> str:
    """SHA-256 hex digest of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp creates 0600; give the result the mode a plain open() would (0666 less the umask)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)
        guard_replace(path)
        os.replace(tmp_path, path)
        replaced(path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


@contextmanager
def all_or_none() -> Iterator[Callable[[str | os.PathLike], Path]]:
    """A command's outputs written together: ``stage(path)`` gives a temporary path beside ``path``
    (same suffix) to write instead; when the block succeeds every staged file is renamed into
    place, and when it fails or is interrupted none is and the temporaries are removed."""
    staged: list[tuple[Path, Path]] = []

    def stage(path: str | os.PathLike) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent)
        os.close(fd)
        staged.append((Path(tmp), path))
        return Path(tmp)

    try:
        yield stage
        for _, path in staged:
            guard_replace(path)
        umask = os.umask(0)
        os.umask(umask)
        for tmp, path in staged:
            os.chmod(tmp, 0o666 & ~umask)
            os.replace(tmp, path)
            replaced(path)
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)


def _check_values(name: str, where: str, arr: np.ndarray, nan_ok: bool = False) -> None:
    if arr.size == 0:
        raise ArtifactError(f"{where}: dataset '{name}' is empty")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr) | (nan_ok & np.isnan(arr))):
        raise ArtifactError(f"{where}: dataset '{name}' contains NaN or Inf")


def _match(kind: str, name: str) -> DatasetSpec | None:
    return SCHEMA[kind].get(name)


def validate(kind: str, data: Mapping[str, np.ndarray], where: str) -> None:
    """Check ``data`` against the schema of ``kind``; raise :class:`ArtifactError` on the first problem."""
    if kind not in SCHEMA:
        raise ArtifactError(f"{where}: unknown artifact kind '{kind}' (expected one of {', '.join(SCHEMA)})")
    for name, spec in SCHEMA[kind].items():
        if spec.required and name not in data:
            raise ArtifactError(f"{where}: missing required dataset '{name}' for a {kind} artifact")
    sizes: dict[str, int] = {}
    for name, arr in data.items():
        spec = _match(kind, name)
        if spec is None:
            if not name.startswith(OPEN_GROUPS[kind]):
                raise ArtifactError(f"{where}: unexpected dataset '{name}' in a {kind} artifact")
            _check_values(name, where, np.asarray(arr))
            continue
        arr = np.asarray(arr)
        if arr.dtype != np.dtype(spec.dtype):
            raise ArtifactError(f"{where}: dataset '{name}' has dtype {arr.dtype}, expected {spec.dtype}")
        if arr.ndim != len(spec.shape):
            raise ArtifactError(
                f"{where}: dataset '{name}' has shape {arr.shape}, expected {_shape_text(spec.shape)}"
            )
        for axis, (got, want) in enumerate(zip(arr.shape, spec.shape)):
            if isinstance(want, int):
                ok = got == want
            else:
                ok = sizes.setdefault(want, got) == got
            if not ok:
                raise ArtifactError(
                    f"{where}: dataset '{name}' axis {axis} has size {got}, expected "
                    f"{want if isinstance(want, int) else f'{want}={sizes[want]}'}"
                )
        _check_values(name, where, arr, spec.nan_ok)
        if spec.bounds is not None and not (arr.min() > spec.bounds[0] and arr.max() <= spec.bounds[1]):
            low, high = spec.bounds
            raise ArtifactError(f"{where}: dataset '{name}' must lie in ({low:g}, {high:g}], holds "
                                f"{float(arr.min()):g} to {float(arr.max()):g}")


def _shape_text(shape: Shape) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ")"


def _yaml_text(config: Mapping[str, Any] | None) -> str:
    return yaml.safe_dump(dict(config or {}), sort_keys=False)


def write_artifact(
    path: str | os.PathLike,
    kind: str,
    data: Mapping[str, np.ndarray],
    *,
    config: Mapping[str, Any] | None = None,
    seed: int | None = None,
    parents: Sequence[str | os.PathLike] = (),
    attrs: Mapping[str, Any] | None = None,
) -> Path:
    """Validate and write an artifact atomically (temporary file in the same folder, then rename).

    Parameters
    ----------
    path : destination ``.h5`` file.
    kind : one of :data:`SCHEMA`'s kinds.
    data : dataset name (``/`` makes groups) to array; arrays are cast to nothing, so give the schema dtype.
    config : the resolved recipe, stored as YAML text.
    seed : the run's seed, or None.
    parents : input files; each is stored with its SHA-256.
    attrs : extra root attributes (scalars, strings, small arrays).

    Returns
    -------
    The path written.
    """
    path = Path(path)
    arrays = {name: np.asarray(arr) for name, arr in data.items()}
    validate(kind, arrays, str(path))
    parent_records = [{"path": str(p), "sha256": sha256_file(p)} for p in parents]
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as fh:
            fh.attrs["kind"] = kind
            fh.attrs["schema_version"] = SCHEMA_VERSION
            fh.attrs["created_by"] = f"diffusebot {__version__}"
            fh.attrs["config"] = _yaml_text(config)
            fh.attrs["seed"] = -1 if seed is None else int(seed)
            fh.attrs["parents"] = json.dumps(parent_records)
            for key, value in (attrs or {}).items():
                if key in ROOT_ATTRS:
                    raise ValueError(f"attribute '{key}' is reserved")
                fh.attrs[key] = value
            for name, arr in arrays.items():
                if arr.size >= COMPRESS_MIN_ELEMENTS:
                    fh.create_dataset(name, data=arr, chunks=True, compression="gzip", compression_opts=4)
                else:
                    fh.create_dataset(name, data=arr)
    return path


def _attr_value(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_artifact(path: str | os.PathLike, kind: str | tuple[str, ...] | None = None) -> Artifact:
    """Read and validate an artifact.

    Parameters
    ----------
    path : the ``.h5`` file.
    kind : the kind (or kinds) the caller accepts; None accepts any.

    Raises
    ------
    ArtifactError
        The file is missing, not HDF5, truncated, of another kind, from a newer schema, or fails validation.
    """
    path = Path(path)
    where = str(path)
    if not path.exists():
        raise ArtifactError(f"{where}: no such file")
    try:
        fh = h5py.File(path, "r")
    except OSError:
        raise ArtifactError(f"{where}: not a readable HDF5 file (truncated or corrupt?)") from None
    try:
        with fh:
            attrs = {k: _attr_value(v) for k, v in fh.attrs.items()}
            for key in ROOT_ATTRS:
                if key not in attrs:
                    raise ArtifactError(f"{where}: not a diffusebot artifact (missing root attribute '{key}')")
            found = str(attrs["kind"])
            accepted = (kind,) if isinstance(kind, str) else kind
            if accepted is not None and found not in accepted:
                raise ArtifactError(f"{where}: is a {found} artifact, expected {' or '.join(accepted)}")
            version = int(attrs["schema_version"])
            if version > SCHEMA_VERSION:
                raise ArtifactError(
                    f"{where}: schema version {version} is newer than this diffusebot reads ({SCHEMA_VERSION}); upgrade"
                )
            data: dict[str, np.ndarray] = {}

            def visit(name: str, obj: Any) -> None:
                if isinstance(obj, h5py.Dataset):
                    data[name] = obj[()]

            fh.visititems(visit)
    except ArtifactError:
        raise
    except (OSError, KeyError, ValueError) as exc:
        raise ArtifactError(f"{where}: cannot be read ({exc})") from None
    validate(found, data, where)
    try:
        config = yaml.safe_load(str(attrs.pop("config"))) or {}
        parents = json.loads(str(attrs.pop("parents")))
        seed = int(attrs.pop("seed"))
    except (yaml.YAMLError, json.JSONDecodeError, TypeError, ValueError) as exc:
        raise ArtifactError(f"{where}: malformed root attribute ({exc.__class__.__name__})") from None
    if not isinstance(config, dict):
        raise ArtifactError(f"{where}: root attribute 'config' must hold a mapping, got {type(config).__name__}")
    if not (isinstance(parents, list) and all(isinstance(p, dict) for p in parents)):
        raise ArtifactError(f"{where}: root attribute 'parents' must hold a list of {{path, sha256}} records")
    attrs.pop("kind")
    return Artifact(
        kind=found,
        path=path,
        data=data,
        attrs=attrs,
        config=config,
        seed=None if seed < 0 else seed,
        parents=parents,
    )


# --- PLY point clouds (binary little-endian) -------------------------------------------------

_PLY_PROPS = {"x": "<f4", "y": "<f4", "z": "<f4", "red": "u1", "green": "u1", "blue": "u1", "label": "<i4"}
_PLY_TYPES = {
    "float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8",
    "uchar": "u1", "uint8": "u1", "char": "i1", "int8": "i1",
    "short": "<i2", "int16": "<i2", "ushort": "<u2", "uint16": "<u2",
    "int": "<i4", "int32": "<i4", "uint": "<u4", "uint32": "<u4",
}
_PLY_NAMES = {"<f4": "float", "u1": "uchar", "<i4": "int"}


def write_ply(
    path: str | os.PathLike,
    points: np.ndarray,
    colors: np.ndarray | None = None,
    labels: np.ndarray | None = None,
) -> Path:
    """Write a binary little-endian PLY point cloud.

    Parameters
    ----------
    points : (N, 3) positions, stored as float32.
    colors : optional (N, 3) uint8 RGB.
    labels : optional (N,) int actuator label, stored as int32 property ``label``.
    """
    path = Path(path)
    points = np.asarray(points, dtype=np.float32)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ArtifactError(f"{path}: a point cloud needs shape (N, 3) with N > 0, got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ArtifactError(f"{path}: point cloud contains NaN or Inf")
    names = ["x", "y", "z"]
    if colors is not None:
        names += ["red", "green", "blue"]
    if labels is not None:
        names.append("label")
    record = np.empty(len(points), dtype=[(n, _PLY_PROPS[n]) for n in names])
    record["x"], record["y"], record["z"] = points.T
    if colors is not None:
        colors = np.asarray(colors, dtype=np.uint8).reshape(len(points), 3)
        record["red"], record["green"], record["blue"] = colors.T
    if labels is not None:
        record["label"] = np.asarray(labels, dtype=np.int32).reshape(len(points))
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(points)}"]
    header += [f"property {_PLY_NAMES[_PLY_PROPS[n]]} {n}" for n in names]
    header.append("end_header")
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(("\n".join(header) + "\n").encode("ascii"))
            fh.write(record.tobytes())
    return path


def read_ply(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read the vertex element of a binary little-endian or ASCII PLY file.

    Returns
    -------
    ``{"points": (N, 3) float32}`` plus ``"colors"`` (N, 3) uint8 and ``"labels"`` (N,) int32 when present.
    """
    path = Path(path)
    where = str(path)
    if not path.exists():
        raise ArtifactError(f"{where}: no such file")
    raw = path.read_bytes()
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        raise ArtifactError(f"{where}: not a PLY file")
    body_start = raw.index(b"\n", end) + 1
    lines = raw[:end].decode("ascii", errors="replace").splitlines()
    fmt, count, props, in_vertex, before = None, 0, [], False, 0
    for line in lines:
        parts = line.split()
        if not parts:
            continue
        try:
            if parts[0] == "format":
                fmt = parts[1]
            elif parts[0] == "element":
                in_vertex = parts[1] == "vertex"
                if in_vertex:
                    count = int(parts[2])
                    if count < 0:
                        raise ValueError("negative count")
                elif not props:
                    before += 1
            elif parts[0] == "property" and in_vertex:
                if parts[1] == "list":
                    raise ArtifactError(f"{where}: list properties on vertices are not supported")
                if parts[1] not in _PLY_TYPES:
                    raise ArtifactError(f"{where}: unknown PLY property type '{parts[1]}'")
                props.append((parts[2], _PLY_TYPES[parts[1]]))
        except (IndexError, ValueError):
            raise ArtifactError(f"{where}: malformed PLY header line '{line.strip()}'") from None
    if before:
        raise ArtifactError(f"{where}: the vertex element must come first")
    names = [p[0] for p in props]
    if not {"x", "y", "z"} <= set(names):
        raise ArtifactError(f"{where}: PLY has no x, y, z vertex properties")
    if count == 0:
        raise ArtifactError(f"{where}: point cloud is empty")
    dtype = np.dtype(props)
    try:
        if fmt == "binary_little_endian":
            record = np.frombuffer(raw, dtype=dtype, count=count, offset=body_start)
        elif fmt == "ascii":
            text = raw[body_start:].decode("ascii").split("\n")[:count]
            table = np.array([[float(v) for v in row.split()[: len(props)]] for row in text])
            record = np.empty(count, dtype=dtype)
            for i, name in enumerate(names):
                record[name] = table[:, i]
        else:
            raise ArtifactError(f"{where}: PLY format '{fmt}' is not supported (binary_little_endian or ascii)")
    except (ValueError, IndexError):
        raise ArtifactError(f"{where}: PLY body is truncated or malformed") from None
    out = {"points": np.stack([record["x"], record["y"], record["z"]], axis=1).astype(np.float32)}
    if not np.all(np.isfinite(out["points"])):
        raise ArtifactError(f"{where}: point cloud contains NaN or Inf")
    if {"red", "green", "blue"} <= set(names):
        out["colors"] = np.stack([record["red"], record["green"], record["blue"]], axis=1).astype(np.uint8)
    if "label" in names:
        out["labels"] = record["label"].astype(np.int32)
    return out


def schema_markdown() -> str:
    """The schema as the Markdown of ``docs/artifacts.md``."""
    out = [
        "# Artifact schema",
        "",
        f"Generated from `diffusebot_cli/artifacts.py` (schema version {SCHEMA_VERSION}) by",
        "`python -m diffusebot_cli.artifacts > docs/artifacts.md`; a test fails when the two disagree.",
        "",
        "## Root attributes (every kind)",
        "",
        "| attribute | meaning |",
        "|---|---|",
        "| `kind` | samples, robot, rollout, embedding or design |",
        "| `schema_version` | integer; readers refuse a newer version |",
        "| `created_by` | `diffusebot <package version>` |",
        "| `config` | the resolved recipe as YAML text |",
        "| `seed` | the run's seed (-1 when none) |",
        "| `parents` | JSON list of `{path, sha256}` of the input files |",
        "",
        "Datasets are float32 unless stated; arrays of 4,096 elements or more are chunked and gzip-compressed.",
        "Symbolic sizes (N, P, ...) must agree across the datasets of one file. Every dataset must be",
        "non-empty and finite. Files are written to a temporary name in the same folder, then renamed.",
        "",
    ]
    for kind, specs in SCHEMA.items():
        out += [f"## `{kind}`", "", "| dataset | dtype | shape | required | meaning |", "|---|---|---|---|---|"]
        for name, spec in specs.items():
            req = "yes" if spec.required else "no"
            out.append(f"| `{name}` | {spec.dtype} | {_shape_text(spec.shape)} | {req} | {spec.doc} |")
        if OPEN_GROUPS[kind]:
            groups = ", ".join(f"`{g}*`" for g in OPEN_GROUPS[kind])
            out.append(f"\nAlso free-form datasets under {groups} (finite, non-empty).")
        out.append("")
    out += [
        "## PLY point clouds",
        "",
        "Binary little-endian; vertex properties `float x, y, z`, optional `uchar red, green, blue`,",
        "optional `int label` (actuator group). ASCII PLY is read too.",
        "",
    ]
    return "\n".join(out)


if __name__ == "__main__":
    print(schema_markdown(), end="")
