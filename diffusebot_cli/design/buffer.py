"""The online dataset D of Algorithm 1 and its Filter (paper Sec. 2.4, appendix "Theoretical Motivation").

Filter keeps the newest ``capacity`` samples (dropping the oldest, as the paper's Filter does) and,
on top of them, the ``top_k`` best samples seen so far even when they are older. Eq. 5 trains on
the top-k list (:meth:`Buffer.training_weights`), which skews the training distribution toward
high task performance; the newest samples are the pool the next top-k is chosen from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Buffer:
    """Samples, their scores and their arrival order (a monotone counter)."""

    points: np.ndarray  # (B, P, 3) float32
    scores: np.ndarray  # (B,) float32
    order: np.ndarray  # (B,) int64, larger is newer

    @classmethod
    def empty(cls, num_points: int) -> Buffer:
        return cls(np.zeros((0, num_points, 3), np.float32), np.zeros(0, np.float32), np.zeros(0, np.int64))

    def __len__(self) -> int:
        return len(self.scores)

    def add(self, points: np.ndarray, scores: np.ndarray) -> Buffer:
        """A buffer with new samples appended (newest last)."""
        start = int(self.order.max()) + 1 if len(self) else 0
        return Buffer(
            np.concatenate([self.points, np.asarray(points, np.float32)]),
            np.concatenate([self.scores, np.asarray(scores, np.float32)]),
            np.concatenate([self.order, np.arange(start, start + len(scores), dtype=np.int64)]),
        )

    def best(self, k: int) -> np.ndarray:
        """Indices of the ``k`` best samples, best first (ties: the newer wins)."""
        # lexsort: primary key score descending, secondary key order descending
        return np.lexsort((-self.order, -self.scores))[:k]

    def filter(self, capacity: int, top_k: int) -> Buffer:
        """Keep the newest ``capacity`` samples plus the ``top_k`` best (ties: the newer wins)."""
        newest = set(np.argsort(-self.order, kind="stable")[:capacity].tolist())
        keep = np.array(sorted(newest | set(self.best(top_k).tolist()), key=lambda i: self.order[i]), dtype=np.int64)
        return Buffer(self.points[keep], self.scores[keep], self.order[keep])

    def training_weights(self, top_k: int, rule: str = "topk") -> np.ndarray:
        """Probability of each sample being drawn into an Eq. 5 batch.

        ``topk``: uniform over the ``top_k`` best, zero elsewhere (the paper's top-k list).
        ``weighted``: every sample, softmax of the z-scored scores (a soft preference for the best).
        """
        w = np.zeros(len(self), np.float64)
        if rule == "topk":
            w[self.best(top_k)] = 1.0
        else:
            s = self.scores.astype(np.float64)
            z = (s - s.mean()) / (s.std() + 1e-12)
            w = np.exp(z - z.max())
        return w / w.sum()
