"""Algorithm 1 on a tiny prior and a stand-in analytic task: only c trains, and resume equals no kill."""

import h5py
import numpy as np
import pytest
import torch

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.transformer import PointDiffusionTransformer, TransformerConfig
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.embed_opt import load_state, run_embed_opt

from .standin import CentroidEvaluator, GaussianPrior, spread_factory

SETTINGS = [
    "embed_opt.epochs=4", "embed_opt.samples_per_epoch=4", "embed_opt.buffer_size=6", "embed_opt.min_buffer_size=4",
    "embed_opt.top_k=2", "embed_opt.batch_size=3", "embed_opt.train_iters_per_epoch=2", "embed_opt.learning_rate=0.05",
    "prior.steps=4",
]


def tiny_prior(cond_dim: int = 8) -> PointDiffusionTransformer:
    torch.manual_seed(0)
    cfg = TransformerConfig(input_channels=3, output_channels=3, n_ctx=16, width=16, layers=1, heads=2, cond_dim=cond_dim)
    model = PointDiffusionTransformer(cfg).eval()
    torch.nn.init.normal_(model.output_proj.weight, std=0.2)  # Point-E zero-inits it: no gradient to c
    return model


def run(tmp_path, name, recipe=None, seed=3, weights_sha256="weights-a", model=None, **kw):
    recipe = recipe or load_recipe("crawling", "quick", SETTINGS)
    return run_embed_opt(recipe, tmp_path / name / "embedding.h5", spread_factory, model=model or tiny_prior(),
                         weights_sha256=weights_sha256, seed=seed, **kw)


def test_only_the_embedding_trains(tmp_path):
    model = tiny_prior()
    before = {k: v.clone() for k, v in model.state_dict().items()}
    recipe = load_recipe("crawling", "quick", SETTINGS)
    state = run_embed_opt(recipe, tmp_path / "e.h5", spread_factory, model=model, weights_sha256="", seed=3)
    assert all(torch.equal(before[k], v) for k, v in model.state_dict().items())
    assert np.abs(state.embedding).sum() > 0  # c moved away from the null condition
    assert state.epochs_done == 4 and len(state.history["mean_score"]) == 4
    assert all(np.isfinite(state.history["loss"]))  # D reaches min_buffer_size in the first epoch
    assert len(state.buffer) <= 6 + 2


def test_resume_after_interruption_equals_uninterrupted(tmp_path):
    full = run(tmp_path, "full")
    run(tmp_path, "killed", stop_after=2)
    recipe = load_recipe("crawling", "quick", SETTINGS)
    partial, _ = load_state(tmp_path / "killed" / "embedding.h5", recipe, mode="embedding")
    assert partial.epochs_done == 2
    resumed = run(tmp_path, "killed", resume=True)
    np.testing.assert_array_equal(resumed.embedding, full.embedding)
    np.testing.assert_array_equal(resumed.buffer.scores, full.buffer.scores)
    assert resumed.history["mean_score"] == full.history["mean_score"]


def test_the_captions_space_keeps_c_in_their_span_and_resumes_exactly(tmp_path):
    # space captions: c = start + w B, so c - start has no part outside the rows of B; a killed
    # run resumes from its saved w to the same c as an uninterrupted one
    from diffusebot_cli.prior.caption_space import load_basis

    recipe = load_recipe("crawling", "quick", SETTINGS + ["embed_opt.space=captions", "embed_opt.rank=4"])
    start = np.full(384, 0.1, np.float32)
    full = run(tmp_path, "full", recipe=recipe, model=tiny_prior(384), prompt_embedding=start)
    basis = load_basis(4).astype(np.float64)
    moved = full.embedding - start
    inside = moved @ np.linalg.pinv(basis) @ basis
    assert np.linalg.norm(moved) > 0.01 and np.linalg.norm(moved - inside) < 1e-5 * np.linalg.norm(moved)
    np.testing.assert_allclose(full.coordinates @ basis + start, full.embedding, atol=1e-5)
    run(tmp_path, "killed", recipe=recipe, model=tiny_prior(384), prompt_embedding=start, stop_after=2)
    resumed = run(tmp_path, "killed", recipe=recipe, model=tiny_prior(384), prompt_embedding=start, resume=True)
    np.testing.assert_array_equal(resumed.embedding, full.embedding)
    assert resumed.history["mean_score"] == full.history["mean_score"]


def test_finetune_trains_weights_not_c(tmp_path):
    state = run(tmp_path, "ft", mode="finetune")
    assert np.all(state.embedding == 0)
    assert (tmp_path / "ft" / "finetuned.safetensors").exists()


def test_finetune_uses_its_own_learning_rate(tmp_path):
    from safetensors.torch import load_file

    start = tiny_prior().state_dict()
    moved = {}
    for lr in (1e-4, 1e-2):
        recipe = load_recipe("crawling", "quick", SETTINGS + [f"embed_opt.finetune_learning_rate={lr}"])
        run_embed_opt(recipe, tmp_path / str(lr) / "embedding.h5", spread_factory, model=tiny_prior(),
                      weights_sha256="", seed=3, mode="finetune")
        weights = load_file(str(tmp_path / str(lr) / "finetuned.safetensors"))
        moved[lr] = max(float((weights[k] - v).abs().max()) for k, v in start.items())
    # an Adam step is at most about lr: 4 epochs x 2 steps move a weight by <= ~8 lr, whatever the c rate (0.05)
    assert 0 < moved[1e-4] <= 8e-4 * 1.01 and moved[1e-2] > 10 * moved[1e-4]


def test_text_mode_needs_a_prompt_and_resume_needs_a_checkpoint(tmp_path):
    with pytest.raises(DiffusebotError, match="mode text needs prompt"):
        run(tmp_path, "t", mode="text")
    with pytest.raises(DiffusebotError, match="no checkpoint to resume"):
        run(tmp_path, "none", resume=True)


def test_resume_refuses_a_checkpoint_made_from_other_content(tmp_path):
    run(tmp_path, "ck", stop_after=1)
    for change, kw in (
        ("seed 3 -> 4", {"seed": 4}),
        ("weights weights-a -> weights-b", {"weights_sha256": "weights-b"}),
        ("condition null -> ", {"prompt_embedding": np.ones(8, np.float32)}),
        ("recipe ", {"recipe": load_recipe("crawling", "paper", SETTINGS)}),  # the same embed_opt section
    ):
        with pytest.raises(DiffusebotError, match=change):
            run(tmp_path, "ck", resume=True, **kw)
    with h5py.File(tmp_path / "ck" / "embedding.h5", "a") as fh:
        del fh.attrs["content_key"]  # a checkpoint from before keys
    with pytest.raises(DiffusebotError, match="no content key"):
        run(tmp_path, "ck", resume=True)


class RecordingCentroid(CentroidEvaluator):
    """The centroid stand-in that also records every sample it scores, in order."""

    def __init__(self, seen):
        self.seen = seen

    def __call__(self, points):
        result = super().__call__(points)
        self.seen.append((np.asarray(points, np.float32).copy(), result.score))
        return result


@pytest.mark.parametrize("rule", ["topk", "epoch"])
def test_eq5_trains_only_on_the_best_samples(tmp_path, monkeypatch, rule):
    # topk (the paper's Filter): every training sample must be among the k best of all samples
    # scored up to that epoch (a Filter that kept the worst, or uniform batches over D, fail this).
    # epoch: among the k best of that epoch's own samples, and some epoch must train on none of the
    # best-ever list (so the rule is not the Filter's top-k under another name)
    from diffusebot_cli.design import embed_opt

    seen, trained, off_list = [], [], []
    real_loss = embed_opt.denoising_loss

    def recording_loss(model, x0, c, t, noise, schedule):
        pool = seen[-N:] if rule == "epoch" else seen
        kth = sorted((s for _, s in pool), reverse=True)[K - 1]
        best_ever = sorted((s for _, s in seen), reverse=True)[K - 1]
        for x in x0.numpy():
            score = next(s for p, s in pool if np.array_equal(p, x))
            trained.append(score >= kth)
            off_list.append(score < best_ever)
        return real_loss(model, x0, c, t, noise, schedule)

    K, N = 2, 4
    monkeypatch.setattr(embed_opt, "denoising_loss", recording_loss)
    # c frozen (lr 0), so later epochs do not always outscore earlier ones
    recipe = load_recipe("crawling", "quick", SETTINGS + [f"embed_opt.train_on={rule}", "embed_opt.learning_rate=0.0"])
    run_embed_opt(recipe, tmp_path / "e.h5", lambda: RecordingCentroid(seen), model=GaussianPrior(cond_dim=384),
                  weights_sha256="", seed=3)
    assert recipe.embed_opt.top_k == K and recipe.embed_opt.samples_per_epoch == N
    assert len(trained) == 4 * 2 * 3  # epochs x iterations x batch
    assert all(trained)
    assert any(off_list) == (rule == "epoch")


def test_tasks_and_prompts_draw_their_own_samples(tmp_path):
    # the per-epoch streams include the task and the starting condition: same seed, other task or
    # prompt -> other samples (the six shipped embeddings had come out as one vector)
    crawl = run(tmp_path, "crawl")
    land = run(tmp_path, "land", recipe=load_recipe("landing", "quick", SETTINGS))
    prompt = run(tmp_path, "prompt", prompt_embedding=np.full(8, 0.1, np.float32))
    assert not np.array_equal(crawl.buffer.points, land.buffer.points)
    assert not np.array_equal(crawl.buffer.points, prompt.buffer.points)
    assert np.array_equal(crawl.buffer.points, run(tmp_path, "again").buffer.points)


def test_the_baseline_is_the_same_loss_on_the_fresh_samples():
    # one kept sample and the same sample as the baseline: the control variate (same t, same noise)
    # cancels Eq. 5 exactly and c stays put; without it c moves. Another t or noise for the
    # baseline, or its sign flipped, moves c.
    from diffusebot_cli.design.buffer import Buffer
    from diffusebot_cli.design.embed_opt import _train
    from diffusebot_cli.prior.schedule import Schedule

    model = tiny_prior()
    points = np.random.default_rng(0).normal(size=(1, 16, 3)).astype(np.float32)
    buffer = Buffer.empty(16).add(points, np.ones(1, np.float32))
    moved = {}
    for name, baseline in (("none", None), ("fresh", points)):
        c = torch.zeros(8, requires_grad=True)
        opt = torch.optim.Adam([c], lr=0.05)
        loss = _train(model, lambda c=c: c, opt, buffer, np.ones(1), baseline, 3, 4, Schedule.cosine(),
                      torch.Generator().manual_seed(0))
        moved[name] = float(c.detach().abs().max())
        assert loss > 0  # the logged loss is Eq. 5's, not the difference
    assert moved["none"] > 0.05 and moved["fresh"] == 0.0


def test_the_advantage_weights_cancel_at_shared_t_and_noise():
    # two copies of one sample, scored 1 and 0: their z-scores are +1 and -1 and both losses are
    # taken at the same t and noise, so the objective's gradient is 0 and c stays put (to float
    # rounding; SGD, since Adam would blow rounding up to a full step). Drawing t or noise per
    # sample instead, or weights that do not sum to zero, moves c; two different samples move it.
    # Which way c moves is the end-to-end test's below.
    from diffusebot_cli.design.embed_opt import _train_advantage
    from diffusebot_cli.prior.schedule import Schedule

    model = tiny_prior()
    rng = np.random.default_rng(0)
    one = rng.normal(size=(1, 16, 3)).astype(np.float32)
    two = rng.normal(size=(2, 16, 3)).astype(np.float32)
    moved = {}
    for name, points in (("copies", np.concatenate([one, one])), ("different", two)):
        c = torch.zeros(8, requires_grad=True)
        loss = _train_advantage(model, lambda c=c: c, torch.optim.SGD([c], lr=1.0), points,
                                np.array([1.0, 0.0], np.float32), 3, 8, Schedule.cosine(),
                                torch.Generator().manual_seed(0))
        moved[name] = float(c.detach().abs().max())
        assert loss > 0  # the logged loss is Eq. 5's, not the weighted objective (which is near 0)
    assert moved["copies"] < 1e-6 and moved["different"] > 1e-3, moved


@pytest.mark.parametrize("rule", ["topk", "epoch", "fresh", "advantage", "captions"])
def test_embedding_optimisation_raises_the_stand_in_score(tmp_path, rule):
    # the loop end to end on a prior whose samples follow c (a Gaussian with mean c_0 along x) and a
    # score that rewards a larger mean x: Eq. 5 on the best samples (alone, or less the fresh-sample
    # baseline) or the advantage-weighted loss must raise the fresh samples' score epoch by epoch
    # against the same streams with c frozen (lr 0). The stand-in prior is consistent, so the
    # baseline only cuts noise.
    train_on, baseline = {"fresh": ("topk", "fresh"), "captions": ("advantage", "none")}.get(rule, (rule, "none"))
    space = ["embed_opt.space=captions", "embed_opt.rank=8"] if rule == "captions" else []
    steps = ["embed_opt.epochs=6", "embed_opt.samples_per_epoch=6", "embed_opt.buffer_size=12",
             "embed_opt.min_buffer_size=6", "embed_opt.top_k=3", "embed_opt.batch_size=6",
             "embed_opt.train_iters_per_epoch=10", "prior.steps=16", "prior.guidance_scale=1.0",
             f"embed_opt.baseline={baseline}", f"embed_opt.train_on={train_on}", *space]
    curves = {}
    for lr in (0.0, 0.1):
        recipe = load_recipe("crawling", "quick", SETTINGS + steps + [f"embed_opt.learning_rate={lr}"])
        state = run_embed_opt(recipe, tmp_path / str(lr) / "e.h5", CentroidEvaluator, model=GaussianPrior(cond_dim=384),
                              weights_sha256="", seed=3)
        curves[lr] = np.array(state.history["mean_score"])
    gain = curves[0.1] - curves[0.0]
    assert gain[0] == 0  # the same first epoch: c starts at the null condition
    assert (gain[2:] > 0.05).all(), gain
    assert gain[-1] > gain[1]


@pytest.mark.parametrize("later_sign,margin", [(1.0, 0.0), (-1.0, 0.0), (1.0, 1e9)])
def test_a_paired_step_is_kept_only_if_it_raised_the_score_on_shared_noise(later_sign, margin):
    # accept paired, two epochs: epoch 0 scores the mean x of the samples (so Eq. 5's top-k step
    # raises c_0) and trains; epoch 1 only tests that step, sampling the new c and the old one from
    # the same noise. On the stand-in Gaussian prior a shift of c_0 moves every sample by the same
    # amount, so the per-sample differences are all equal (shared noise). If epoch 1 scores mean x
    # too, the step is kept; if it scores -mean x, the step is undone (c back at the null condition
    # exactly) and the learning rate shrunk by accept_shrink. So is a gain below a margin of 1e9
    # standard errors of the (nearly equal) differences. Accepting on a loss, never undoing, or
    # undoing c but not Adam's moments fails this.
    from diffusebot_cli.design.buffer import Buffer
    from diffusebot_cli.design.embed_opt import EmbedOptState, optimise_embedding
    from diffusebot_cli.design.objective import EvalResult

    recipe = load_recipe("crawling", "quick", SETTINGS + [
        "embed_opt.epochs=2", "embed_opt.samples_per_epoch=4", "embed_opt.min_buffer_size=4", "embed_opt.top_k=2",
        "embed_opt.train_iters_per_epoch=10", "embed_opt.learning_rate=0.1", "prior.steps=16",
        "prior.guidance_scale=1.0", "embed_opt.accept=paired", "embed_opt.accept_shrink=0.25",
        f"embed_opt.accept_margin={margin}"])
    seen = []

    def evaluate(samples, epoch):
        sign = 1.0 if epoch == 0 else later_sign
        seen.append(np.array([s[:, 0].mean() for s in samples]))
        return [EvalResult(score=float(sign * m), loss=float(-sign * m)) for m in seen[-1]]

    state = optimise_embedding(recipe, EmbedOptState(np.zeros(384, np.float32), Buffer.empty(16)), evaluate,
                               model=GaussianPrior(cond_dim=384), seed=3)
    assert [len(s) for s in seen] == [4, 8]  # epoch 1: the step's 4 samples, then the old c's 4
    shift = seen[1][:4] - seen[1][4:]
    assert shift.min() > 0.05 and np.ptp(shift) < 1e-4, shift  # c_0 rose; the same noise under both
    assert np.isnan(state.history["loss"][1])  # the last epoch only tests
    if later_sign > 0 and margin == 0:
        assert state.step_scale == 1.0 and state.embedding[0] > 0.05
        assert state.history["paired_gain"][1] == pytest.approx(shift.mean(), rel=1e-5)
        assert state.optimizer  # the kept step's Adam moments
    else:
        assert state.step_scale == 0.25 and not state.embedding.any()
        assert not state.optimizer  # Adam's moments undone with the step: a fresh optimiser again
        assert state.history["paired_gain"][1] == pytest.approx(later_sign * shift.mean(), rel=1e-5)


def test_a_paired_run_resumes_exactly(tmp_path):
    # the untested step's origin, Adam's moments there and the halved learning rate are in the
    # checkpoint. On this stand-in epochs 1 and 2 undo steps taken from a fresh optimiser, epoch 3
    # keeps one and epoch 4 undoes the next, back to epoch 3's moments: a kill after epoch 4 resumes
    # from a checkpoint with an untested step over a non-empty Adam state
    recipe = load_recipe("crawling", "quick", SETTINGS + ["embed_opt.accept=paired", "embed_opt.epochs=6"])
    full = run(tmp_path, "full", recipe=recipe)
    assert full.history["step_scale"] == [1.0, 0.5, 0.25, 0.25, 0.125, 0.125]
    for stop in (1, 2, 4):
        run(tmp_path, f"killed{stop}", recipe=recipe, stop_after=stop)
        resumed = run(tmp_path, f"killed{stop}", recipe=recipe, resume=True)
        np.testing.assert_array_equal(resumed.embedding, full.embedding)
        assert resumed.optimizer.keys() == full.optimizer.keys()
        for key, value in full.optimizer.items():
            np.testing.assert_array_equal(resumed.optimizer[key], value)
        for column in ("mean_score", "paired_gain", "step_scale"):  # stored as float32
            np.testing.assert_allclose(resumed.history[column], full.history[column], rtol=1e-6)


def test_an_epoch_samples_on_the_sampling_threads_and_evaluates_on_the_callers(monkeypatch):
    # runs that fan evaluations out sample on every core while the workers wait: the same states
    from diffusebot_cli.design import embed_opt
    from diffusebot_cli.design.buffer import Buffer
    from diffusebot_cli.design.embed_opt import EmbedOptState, optimise_embedding
    from diffusebot_cli.design.objective import EvalResult

    recipe = load_recipe("crawling", "quick", SETTINGS)
    before = torch.get_num_threads()
    other = 1 if before > 1 else 2
    seen = {"sampling": set(), "evaluating": set()}
    original = embed_opt.sample

    def sample(*args, **kw):
        seen["sampling"].add(torch.get_num_threads())
        return original(*args, **kw)

    def evaluate(samples, epoch):
        seen["evaluating"].add(torch.get_num_threads())
        return [EvalResult(score=float(s[:, 0].mean())) for s in samples]

    def run_once(threads):
        return optimise_embedding(recipe, EmbedOptState(np.zeros(8, np.float32), Buffer.empty(16)), evaluate,
                                  model=tiny_prior(), seed=3, sampling_threads=threads)

    plain = run_once(None)
    monkeypatch.setattr(embed_opt, "sample", sample)
    threaded = run_once(other)
    assert seen == {"sampling": {other}, "evaluating": {before}}
    assert torch.get_num_threads() == before
    np.testing.assert_array_equal(threaded.embedding, plain.embedding)
    np.testing.assert_array_equal(threaded.buffer.scores, plain.buffer.scores)
