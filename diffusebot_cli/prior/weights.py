"""Saving and loading prior weights: the shipped safetensors file and Point-E state_dicts."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import torch

from ..errors import DiffusebotError
from .transformer import PointDiffusionTransformer, TransformerConfig

WEIGHTS_DIR = Path(__file__).parent / "weights"
SHIPPED = WEIGHTS_DIR / "diffusebot_prior.safetensors"
POINT_E_TEXTVEC = TransformerConfig()  # base_40m_textvec: 512 wide, 12 layers, 6 -> 12 channels, 768-d


def save_weights(path: Path, state_dict: dict, meta: dict) -> Path:
    from safetensors.torch import save_file

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    save_file({k: v.detach().float().contiguous() for k, v in state_dict.items()}, str(tmp),
              metadata={"diffusebot": json.dumps(meta)})
    tmp.chmod(0o644)  # a package data file: readable by every user of the install
    tmp.replace(path)
    return path


def _strict_load(model: PointDiffusionTransformer, state: dict, source: Path) -> None:
    expected = model.state_dict()
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    wrong = [f"{k} {tuple(state[k].shape)} (expected {tuple(v.shape)})"
             for k, v in expected.items() if k in state and tuple(state[k].shape) != tuple(v.shape)]
    problems = []
    if missing:
        problems.append(f"missing keys {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''}")
    if unexpected:
        problems.append(f"unexpected keys {', '.join(unexpected[:4])}{' ...' if len(unexpected) > 4 else ''}")
    if wrong:
        problems.append(f"wrong shapes {'; '.join(wrong[:3])}{' ...' if len(wrong) > 3 else ''}")
    if problems:
        raise DiffusebotError(f"{source}: not a {model.config.width}-wide {model.config.layers}-layer "
                              f"Point-E layout: {'; '.join(problems)}")
    model.load_state_dict({k: v.float() for k, v in state.items()}, strict=True)


def weights_file(weights: str | Path | None = None) -> Path:
    """The file :func:`load_prior` reads for ``weights``: that path, or the shipped prior for None or empty."""
    path = Path(weights) if weights else SHIPPED
    if not path.is_file():
        raise DiffusebotError(f"{path}: no such weights file")
    return path


def load_prior(weights: str | Path | None = None) -> tuple[PointDiffusionTransformer, dict]:
    """The prior model (eval mode, float32) and its metadata.

    ``weights=None`` loads the shipped prior.  A ``.safetensors`` file written by
    ``train-prior`` carries its own architecture; any other file is read as a Point-E
    ``base_40m_textvec`` state_dict and loaded strictly into that layout.
    Metadata keys: ``model`` (TransformerConfig dict), ``encoder``, ``source``, and for shipped
    weights ``step``, ``train_minutes``.
    """
    path = weights_file(weights)
    if path.suffix == ".safetensors":
        from safetensors import safe_open
        from safetensors.torch import load_file

        try:
            with safe_open(str(path), framework="pt") as f:
                meta = json.loads((f.metadata() or {}).get("diffusebot", "{}"))
            state = load_file(str(path))
        except Exception as exc:  # safetensors raises several types for corrupt files
            raise DiffusebotError(f"{path}: not a readable safetensors file ({exc})") from None
        cfg = TransformerConfig(**meta["model"]) if "model" in meta else POINT_E_TEXTVEC
        if "sample_points" in meta:  # n_ctx only sets the default point count of samples
            cfg = replace(cfg, n_ctx=int(meta["sample_points"]))
    else:
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as exc:
            raise DiffusebotError(f"{path}: not a readable torch state_dict ({exc.__class__.__name__})") from None
        if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
            raise DiffusebotError(f"{path}: expected a plain state_dict of tensors")
        meta = {"encoder": "clip-vit-l14"}
        cfg = POINT_E_TEXTVEC
    model = PointDiffusionTransformer(cfg)
    _strict_load(model, state, path)
    meta.update(model=cfg.to_dict(), source=str(path))
    meta.setdefault("encoder", "all-MiniLM-L6-v2")
    return model.eval(), meta


def ship(src: Path, **meta_updates) -> Path:
    """Install a trained EMA weights file as the package's shipped prior; ``meta_updates``
    (e.g. ``sample_points``) are merged into its metadata."""
    from safetensors import safe_open
    from safetensors.torch import load_file

    load_prior(src)  # refuse to ship a file that does not load
    with safe_open(str(src), framework="pt") as f:
        meta = json.loads((f.metadata() or {}).get("diffusebot", "{}"))
    meta.update(meta_updates)
    WEIGHTS_DIR.mkdir(parents=True, exist_ok=True)
    return save_weights(SHIPPED, load_file(str(src)), meta)
