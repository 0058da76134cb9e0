"""Sample evaluation fan-out: one interface, three backends (in-process, local process pool, Ray).

An *evaluator* is a picklable callable ``evaluator(item) -> EvalResult`` with a ``worst_score``
attribute. Items carry everything that decides their result (points, seed, controller), so the
result of an item does not depend on which backend or worker ran it: :func:`evaluate_all` returns
results in the order of the items whichever backend runs them. A worker process builds the
evaluator once and keeps it (and the Taichi fields it allocates) alive between items.
"""

from __future__ import annotations

import logging
import math
import os
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any, Protocol

from diffusebot_cli import console
from diffusebot_cli.design.objective import EvalResult
from diffusebot_cli.errors import DiffusebotError

log = logging.getLogger(__name__)


class Evaluator(Protocol):
    worst_score: float

    def __call__(self, item: Any) -> EvalResult: ...


def _safe_call(evaluator: Evaluator, item: Any) -> EvalResult:
    """Run one evaluation; any exception becomes a failed result with the task's worst score."""
    try:
        result = evaluator(item)
    except Exception as exc:  # a failing sample is scored, never fatal
        message = f"{exc.__class__.__name__}: {' '.join(str(exc).split())}"[:300]
        log.debug("evaluation failed:\n%s", traceback.format_exc())
        return EvalResult(score=float(evaluator.worst_score), failed=True, message=message)
    if not math.isfinite(result.score):
        return EvalResult(score=float(evaluator.worst_score), failed=True, message="non-finite score")
    return result


# A pool worker's evaluator, built once by the initializer and reused for every item it runs.
_WORKER: dict[str, Any] = {}


def _init_worker(factory: Callable[[], Evaluator]) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER["evaluator"] = factory()


def _worker_call(item: Any) -> EvalResult:
    return _safe_call(_WORKER["evaluator"], item)


def evaluate_all(
    factory: Callable[[], Evaluator],
    items: Sequence[Any],
    *,
    workers: int = 0,
    ray_address: str | None = None,
    description: str = "evaluating",
) -> list[EvalResult]:
    """Evaluate every item, in order.

    Parameters
    ----------
    factory : a picklable zero-argument callable that builds the evaluator (run once per worker).
    items : the samples to evaluate.
    workers : 0 runs in this process; N > 0 uses N local worker processes (or N Ray actors).
    ray_address : run on a Ray cluster: ``auto``, ``HOST:PORT``, or ``local`` to start one here.
    description : progress bar label.
    """
    if workers < 0:
        raise DiffusebotError(f"`workers` must be 0 or more, got {workers}")
    if ray_address:
        return _evaluate_ray(factory, items, max(workers, 1), ray_address, description)
    if workers == 0:
        evaluator = factory()
        out = []
        with console.progress(description, len(items)) as bar:
            for item in items:
                out.append(_safe_call(evaluator, item))
                bar.advance()
        return out
    # spawn, not fork: a forked child would inherit a half-initialised Taichi runtime.
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_init_worker, initargs=(factory,)) as pool:
        out = []
        with console.progress(description, len(items)) as bar:
            for result in pool.map(_worker_call, items):
                out.append(result)
                bar.advance()
        return out


def _evaluate_ray(
    factory: Callable[[], Evaluator], items: Sequence[Any], workers: int, address: str, description: str
) -> list[EvalResult]:
    try:
        import ray
    except ImportError:
        raise DiffusebotError("Ray is not installed: pip install 'diffusebot[cluster]'") from None
    if not ray.is_initialized():
        try:
            if address == "local":
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise DiffusebotError(f"cannot connect to Ray at '{address}': {' '.join(str(exc).split())[:200]}") from None

    @ray.remote(num_cpus=1)
    class Worker:
        def __init__(self, build: Callable[[], Evaluator]):
            self.evaluator = build()

        def run(self, item: Any) -> EvalResult:
            return _safe_call(self.evaluator, item)

    actors = [Worker.remote(factory) for _ in range(min(workers, len(items)) or 1)]
    refs = [actors[i % len(actors)].run.remote(item) for i, item in enumerate(items)]
    out = []
    with console.progress(description, len(items)) as bar:
        for ref in refs:  # in submission order, so results keep the items' order
            out.append(ray.get(ref))
            bar.advance()
    for actor in actors:
        ray.kill(actor)
    return out


def idle_worker_threads(workers: int, ray_address: str | None) -> int | None:
    """torch's CPU threads for sampling a batch whose evaluations then fan out: every core, as the
    workers wait meanwhile (``fan_out`` keeps this process to one thread otherwise); ``None``
    (leave torch as it is) when the evaluations run in this process."""
    return (os.cpu_count() or 1) if workers > 0 or ray_address else None


def fan_out(address: str | None, local: bool, workers: int) -> str | None:
    """The Ray address of ``address`` (or a local cluster when ``local``). When simulations fan out
    (workers or Ray), this process keeps torch to one thread: its own work is the prior's
    batch-of-one sampling, where a second thread only spins against the workers (one 128-step
    sample, 2-core machine with two workers busy: 18 CPU s on two threads, 2.9 s on one)."""
    address = address if address else ("local" if local else None)
    if workers > 0 or address:
        import torch

        torch.set_num_threads(1)
    return address
