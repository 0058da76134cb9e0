"""Reports behind ``diffusebot info`` and ``diffusebot inspect``."""

from __future__ import annotations

import importlib
import importlib.metadata
import json
import os
import platform
from pathlib import Path
from typing import Any

import numpy as np

from diffusebot_cli import __version__
from diffusebot_cli.errors import ArtifactError

_PACKAGES = ("torch", "taichi", "numpy", "scipy", "h5py", "trimesh", "scikit-image", "typer", "rich", "pyyaml")


def _version_of(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def taichi_archs() -> str:
    """The Taichi backends this build was compiled with (CPU always; CUDA when the build and a driver allow)."""
    try:
        from taichi._lib import core
    except ImportError as exc:  # pragma: no cover - taichi is a hard dependency
        return f"taichi unavailable ({exc})"
    archs = ["cpu"]
    if core.with_cuda():
        archs.append("cuda (built; a GPU driver decides at run time)")
    if core.with_vulkan():
        archs.append("vulkan")
    return ", ".join(archs)


def cpu_bf16(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """How this CPU runs bfloat16 matrix products: ``"native (AMX)"``, ``"native (AVX512-BF16)"``,
    ``"emulated"`` (no bfloat16 instructions: torch widens to float32, several times slower than
    plain float32) or ``"unknown"`` (no ``/proc/cpuinfo``: not Linux)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return "unknown"
    flags = next((line.split(":", 1)[1].split() for line in text.splitlines() if line.startswith("flags")), [])
    if "amx_bf16" in flags:
        return "native (AMX)"
    if "avx512_bf16" in flags:
        return "native (AVX512-BF16)"
    return "emulated" if flags else "unknown"


def bf16_note(
    precision: str, cpuinfo: Path = Path("/proc/cpuinfo"), option: str = "--set prior.precision=fp32"
) -> str | None:
    """One line advising fp32 (by the command's ``option``) when sampling would run at bf16 on a CPU
    that emulates it; else None."""
    if precision != "bf16" or cpu_bf16(cpuinfo) != "emulated":
        return None
    return ("note: this CPU has no bfloat16 instructions, so sampling at prior.precision=bf16 runs several times "
            f"slower than fp32 here (docs/BENCHMARKS.md); {option} is faster and draws other samples")


PRECISIONS = ("auto", "bf16", "fp32")


def resolve_precision(precision: str, device: str = "cpu", cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The sampling precision ``precision`` asks for on a torch ``device`` (``"cpu"``, ``"cuda"``,
    ``"cuda:N"``): ``"auto"`` is bf16 where the device multiplies in bfloat16 natively (AMX or
    AVX512-BF16, or a CUDA GPU that supports it) and fp32 elsewhere, where bf16 is emulated and
    several times slower; ``"bf16"`` and ``"fp32"`` are themselves."""
    if precision != "auto":
        return precision
    if str(device).startswith("cuda"):
        import torch

        return "bf16" if torch.cuda.is_available() and torch.cuda.is_bf16_supported() else "fp32"
    return "bf16" if cpu_bf16(cpuinfo).startswith("native") else "fp32"


def _prior_report() -> str:
    try:
        prior = importlib.import_module("diffusebot_cli.prior")
    except ImportError:
        return "no prior module in this build"
    describe = getattr(prior, "describe_shipped_prior", None)
    if describe is None:
        return "prior module has no shipped weights yet"
    return describe()


def system_info() -> dict[str, str]:
    """Versions, backends and the shipped prior, as label -> text."""
    import torch

    out = {"diffusebot": __version__, "python": platform.python_version(), "platform": platform.platform()}
    for dist in _PACKAGES:
        out[dist] = _version_of(dist)
    out["taichi archs"] = taichi_archs()
    out["torch device"] = "cuda" if torch.cuda.is_available() else f"cpu ({torch.get_num_threads()} threads)"
    out["cpu bfloat16"] = cpu_bf16()
    out["shipped prior"] = _prior_report()
    return out


def _describe_array(arr: np.ndarray) -> str:
    text = f"{arr.dtype} {tuple(arr.shape)}"
    if arr.dtype.kind in "fi" and arr.size:
        text += f"  min {arr.min():.4g}  max {arr.max():.4g}"
    return text


def inspect_artifact(path: Path) -> dict[str, Any]:
    from diffusebot_cli.artifacts import read_artifact

    art = read_artifact(path)
    attrs = {k: v for k, v in art.attrs.items()}
    return {
        "file": str(path),
        "kind": art.kind,
        "seed": art.seed,
        "attributes": attrs,
        "parents": {p["path"]: p["sha256"][:16] for p in art.parents} or "none",
        "config": f"{art.config.get('task', '?')}/{art.config.get('profile', '?')}" if art.config else "none",
        "datasets": {name: _describe_array(arr) for name, arr in sorted(art.data.items())},
        "verdict": "valid",
    }


def inspect_ply(path: Path) -> dict[str, Any]:
    from diffusebot_cli.artifacts import read_ply

    cloud = read_ply(path)
    pts = cloud["points"]
    report = {
        "file": str(path),
        "kind": "point cloud (PLY)",
        "points": len(pts),
        "bounding box": f"{np.round(pts.min(0), 5).tolist()} .. {np.round(pts.max(0), 5).tolist()}",
        "colors": "yes" if "colors" in cloud else "no",
    }
    if "labels" in cloud:
        labels, counts = np.unique(cloud["labels"], return_counts=True)
        report["labels"] = dict(zip(labels.tolist(), counts.tolist()))
    report["verdict"] = "valid"
    return report


def inspect_mesh(path: Path) -> dict[str, Any]:
    import trimesh

    try:
        mesh = trimesh.load_mesh(path, force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise ArtifactError(f"{path}: not a readable mesh ({exc.__class__.__name__})") from None
    if len(mesh.faces) == 0:
        raise ArtifactError(f"{path}: mesh has no triangles")
    manifold = bool(mesh.is_watertight and mesh.is_winding_consistent)
    lo, hi = mesh.bounds
    report: dict[str, Any] = {
        "file": str(path),
        "kind": f"mesh ({path.suffix.lstrip('.').upper()})",
        "triangles": len(mesh.faces),
        "vertices": len(mesh.vertices),
        "watertight": bool(mesh.is_watertight),
        "manifold": manifold,
        "volume": round(float(mesh.volume), 4) if mesh.is_watertight else "undefined (not watertight)",
        "bounding box (mm)": f"{np.round(hi - lo, 3).tolist()}",
    }
    report.update(_export_record(path))
    report["verdict"] = "valid, printable" if manifold else "valid, NOT watertight/manifold"
    return report


def _export_record(path: Path) -> dict[str, Any]:
    """What a ``diffusebot export`` manifest (``*.export.json`` in the same folder) says about a mesh."""
    from diffusebot_cli.runs.export import MANIFEST_SUFFIX

    for manifest in sorted(path.parent.glob(f"*{MANIFEST_SUFFIX}")):
        try:
            entry = json.loads(manifest.read_text())
            record = entry["files"][path.name]
            break
        except (OSError, json.JSONDecodeError, KeyError, TypeError):
            continue
    else:
        return {}
    out: dict[str, Any] = {"exported from": f"{entry.get('source', '?')} ({record.get('role', 'part')})"}
    lattice = record.get("lattice")
    if lattice:
        out["relative density"] = lattice["relative_density"]
        out["lattice"] = (
            f"Voronoi, spacing {lattice['spacing_mm']} mm, beams {lattice['beam_mm']} mm, shell {lattice['shell_mm']} mm"
        )
    return out


def inspect_file(path: str | os.PathLike) -> dict[str, Any]:
    """Describe any file diffusebot reads or writes; raise ArtifactError when it is invalid."""
    path = Path(path)
    if not path.exists():
        raise ArtifactError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix in (".h5", ".hdf5"):
        return inspect_artifact(path)
    if suffix == ".ply":
        head = path.read_bytes()[:4096]
        if b"element face" in head:
            return inspect_mesh(path)
        return inspect_ply(path)
    if suffix in (".stl", ".obj", ".off", ".glb"):
        return inspect_mesh(path)
    raise ArtifactError(f"{path}: unknown file type '{suffix}' (expected .h5, .ply, .stl or .obj)")
