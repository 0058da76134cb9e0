"""Which torch device the prior trains or samples on (``auto``, ``cpu``, ``cuda`` or ``cuda:N``), and on
how many CPU threads."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator

import torch

from ..errors import DiffusebotError


def resolve_device(name: str, flag: str = "`device`") -> torch.device:
    """The torch device ``name`` asks for; ``auto`` is the first CUDA GPU when there is one, else the CPU.

    Raises :class:`DiffusebotError` (one line, naming the setting ``flag``) for an unknown name or a CUDA device
    this machine does not have.
    """
    name = str(name).strip().lower()
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cpu":
        return torch.device("cpu")
    match = re.fullmatch(r"cuda(?::(\d+))?", name)
    if match is None:
        raise DiffusebotError(f"{flag} must be auto, cpu, cuda or cuda:N, got '{name}'")
    index = match.group(1)
    if not torch.cuda.is_available():
        why = "this torch build has no CUDA" if torch.version.cuda is None else "no CUDA GPU is visible"
        raise DiffusebotError(f"{flag} {name}: {why}; use {flag} cpu (or auto)")
    count = torch.cuda.device_count()
    if index and int(index) >= count:
        raise DiffusebotError(f"{flag} {name}: this machine has {count} CUDA device(s) (cuda:0..cuda:{count - 1})")
    return torch.device(name)


@contextlib.contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """torch on ``n`` CPU threads inside the block, its previous count after; ``None`` changes nothing.
    The samples are the same bits whatever the count (``benchmarks/profile_embed_opt.py`` checks)."""
    if n is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)
