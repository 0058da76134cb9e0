"""The six shipped task embeddings are six conditions, not one vector (the loops issue's first
done-when: pairwise cosine < 0.9; they were 0.990-0.999 before Eq. 5 trained on the top-k).

``pytest tests/prior/test_shipped_embeddings.py -s`` prints the range that docs/RESULTS.md quotes."""

import itertools

import numpy as np

from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.sim.tasks import TASKS


def test_the_six_shipped_embeddings_are_distinct_conditions():
    embeddings = {task: np.load(task_embedding_path(task)).astype(np.float64).ravel() for task in TASKS}
    assert len(embeddings) == 6
    cosines = {
        (a, b): float(embeddings[a] @ embeddings[b] / np.linalg.norm(embeddings[a]) / np.linalg.norm(embeddings[b]))
        for a, b in itertools.combinations(embeddings, 2)
    }
    low, high = min(cosines, key=cosines.get), max(cosines, key=cosines.get)
    print(f"pairwise cosine {cosines[low]:+.2f} ({'/'.join(low)}) to {cosines[high]:+.2f} ({'/'.join(high)})")
    assert cosines[high] < 0.9
