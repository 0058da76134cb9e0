"""benchmarks/codesign_placebo.py: the ``null`` mode draws the null condition's samples, ``none`` the embedding's."""

import json

from .conftest import load_benchmark

codesign_placebo = load_benchmark("codesign_placebo")


def test_null_mode_samples_the_null_condition_and_none_the_embedding(tmp_path, monkeypatch):
    seen = {}

    def sample_scores(self, task, cond, weights=None):
        seen["null" if cond is None else "none"] = cond
        return [0.1 * (cond is None) + 0.01 * i for i in range(self.n)]

    monkeypatch.setattr(codesign_placebo.OverriddenRun, "sample_scores", sample_scores)
    out = tmp_path / "arms.json"
    monkeypatch.setattr("sys.argv", ["codesign_placebo.py", "--task", "crawling", "--n", "3", "--workers", "0",
                                     "--modes", "none,null", "-o", str(out)])
    codesign_placebo.main()
    assert seen["null"] is None and seen["none"].shape == (codesign_placebo.np.load(
        codesign_placebo.task_embedding_path("crawling")).shape)
    pairs = json.loads(out.read_text())["pairs"]
    assert abs(pairs["none - null"]["mean_diff"] + 0.1) < 1e-12  # none's scores are null's minus 0.1


def test_the_embedding_option_conditions_every_mode_on_that_file(tmp_path, monkeypatch):
    seen = {}

    def sample_scores(self, task, cond, weights=None):
        seen["cond"] = cond
        return [0.01 * i for i in range(self.n)]

    monkeypatch.setattr(codesign_placebo.OverriddenRun, "sample_scores", sample_scores)
    cond = codesign_placebo.np.full(384, 0.25, codesign_placebo.np.float32)
    codesign_placebo.np.save(tmp_path / "c.npy", cond)
    monkeypatch.setattr("sys.argv", ["codesign_placebo.py", "--task", "landing", "--n", "2", "--workers", "0",
                                     "--modes", "none", "--embedding", str(tmp_path / "c.npy")])
    codesign_placebo.main()
    assert (seen["cond"] == cond).all()
