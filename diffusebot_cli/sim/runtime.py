"""The Taichi runtime of a process: initialised once, with one backend (cpu or cuda) and one
float type, and the errors of a simulation that cannot run."""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.errors import DiffusebotError

DTYPES = {"f32": (np.float32, torch.float32), "f64": (np.float64, torch.float64)}
_RUNTIME: dict = {}


class SimulationError(DiffusebotError):
    """The simulator cannot run with the given settings (arch, dtype, capacity)."""


def taichi_cache_dir() -> Path:
    """Per-user folder for Taichi's offline kernel cache (``TI_OFFLINE_CACHE_FILE_PATH`` wins)."""
    env = os.environ.get("TI_OFFLINE_CACHE_FILE_PATH")
    if env:
        return Path(env)
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "diffusebot" / "taichi"


def init_taichi(arch: str = "auto", dtype: str = "f32") -> dict:
    """Initialise Taichi once for this process and return ``{"arch", "dtype"}``.

    Default ``ti.init`` optimisation flags are kept on purpose: ``advanced_optimization=False``
    produced wrong reverse-mode gradients in a probe on this code base's Taichi version.
    A second call with a different arch or dtype raises, since Taichi cannot be re-initialised
    without invalidating every field already handed out.
    """
    if dtype not in DTYPES:
        raise SimulationError(f"sim.dtype: expected f32 or f64, got {dtype!r}")
    if arch not in ("auto", "cpu", "cuda"):
        raise SimulationError(f"`arch`: expected auto, cpu or cuda, got {arch!r}")
    if _RUNTIME:
        if dtype != _RUNTIME["dtype"] or (arch != "auto" and arch != _RUNTIME["arch"]):
            raise SimulationError(
                f"Taichi already runs as {_RUNTIME['arch']}/{_RUNTIME['dtype']} in this process; "
                f"cannot switch to {arch}/{dtype}"
            )
        return dict(_RUNTIME)
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
    import taichi as ti

    cache = taichi_cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    kwargs = dict(
        default_fp=ti.f32 if dtype == "f32" else ti.f64,
        offline_cache=True,
        offline_cache_file_path=str(cache),
    )
    if "TI_LOG_LEVEL" not in os.environ:  # Taichi warns when an argument overrides the variable
        kwargs["log_level"] = ti.ERROR  # reverse-mode compiles print hundreds of harmless warnings
    if arch == "cpu":
        ti_arch = ti.cpu
    elif arch == "cuda":
        ti_arch = ti.cuda
    else:
        ti_arch = ti.gpu if _cuda_available() else ti.cpu
    with contextlib.redirect_stdout(io.StringIO()):
        ti.init(arch=ti_arch, **kwargs)
    got = ti.lang.impl.current_cfg().arch
    name = "cuda" if got == ti.cuda else "cpu"
    if arch == "cuda" and name != "cuda":
        raise SimulationError("`arch` cuda: Taichi found no CUDA device; use `arch` cpu or auto")
    _RUNTIME.update(arch=name, dtype=dtype)
    return dict(_RUNTIME)


def check_arch(arch: str) -> str:
    """``arch`` if this machine can run it, refused in one line otherwise (before any work: the
    design commands initialise Taichi only in their worker processes)."""
    if arch not in ("auto", "cpu", "cuda"):
        raise SimulationError(f"sim.arch: expected auto, cpu or cuda, got {arch!r}")
    if arch == "cuda" and not _cuda_available():
        raise SimulationError("sim.arch cuda: no CUDA device on this machine; use cpu or auto")
    return arch


def _cuda_available() -> bool:
    return torch.cuda.is_available() or Path("/dev/nvidiactl").exists()


def runtime() -> dict:
    """The arch/dtype Taichi runs with, initialising it with defaults on first use."""
    return dict(_RUNTIME) if _RUNTIME else init_taichi()


def current_dtype(default: str = "f32") -> str:
    """The float type Taichi runs with, or ``default`` before it is initialised."""
    return _RUNTIME.get("dtype", default)
