"""Each baseline representation: a valid, non-block robot from its initial parameters, finite
nonzero gradients, the occupancy threshold, and the structure the appendix prescribes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from diffusebot_cli.artifacts import read_artifact
from diffusebot_cli.design.baselines.diffaqua import DiffAquaRep
from diffusebot_cli.design.baselines.representations import (
    CPPN_ACTIVATIONS,
    Design,
    ParticleRep,
    VoxelRep,
    materialize,
)
from diffusebot_cli.design.baselines.run import (
    DIFFAQUA_REDRAWS,
    METHODS,
    baseline_steps,
    build_representation,
    design_robot,
    n_groups,
    workspace_lattice,
)
from diffusebot_cli.design.codesign import codesign_times
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.design_file import write_design

TINY = ["setup.workspace=[0.03, 0.03, 0.03]", "baseline.diffaqua_points=64",
        "baseline.diffaqua_shapes=[ball, box, quadruped]"]


@pytest.fixture(scope="module")
def recipe():
    return load_recipe("crawling", overrides=TINY)


def _stand_in_loss(mat, lattice) -> torch.Tensor:
    """A loss that touches every material channel: density, stiffness and membership."""
    x = torch.as_tensor(lattice.positions[mat.keep][:, 0], dtype=mat.density.dtype)
    groups = torch.arange(mat.onehot.shape[1], dtype=mat.density.dtype)
    return (mat.density * x).sum() + (mat.density * mat.stiffness).sum() * 1e-5 + (mat.onehot * groups).sum()


@pytest.mark.parametrize("method", METHODS)
def test_initial_design_is_a_valid_robot(method, recipe, tmp_path):
    lattice = workspace_lattice(recipe)
    assert lattice.positions.shape == (6**3, 3)
    rep = build_representation(method, recipe, lattice, torch.Generator().manual_seed(3))
    mat = materialize(rep(), recipe.baseline.threshold)
    robot = design_robot(recipe, lattice, mat)
    n = len(robot.positions)
    assert n > 0
    assert np.all(np.abs(robot.positions) <= np.asarray(recipe.setup.workspace) / 2 + 1e-6)
    assert robot.actuator.min() >= 0 and robot.actuator.max() < recipe.setup.actuator_groups
    np.testing.assert_allclose(np.linalg.norm(robot.fibre, axis=1), 1.0, rtol=1e-6)
    e0 = recipe.sim.youngs_modulus
    lo, hi = recipe.baseline.stiffness_range
    assert np.all(robot.stiffness >= lo * e0 * (1 - 1e-6)) and np.all(robot.stiffness <= hi * e0 * (1 + 1e-6))
    path = write_design(tmp_path / "d.h5", robot, None, 0.0, recipe, method=method, seed=0)
    art = read_artifact(path, "design")
    assert art.attrs["method"] == method and art.data["positions"].shape == (n, 3)


@pytest.mark.parametrize("method", METHODS)
def test_gradient_is_finite_and_nonzero(method, recipe):
    lattice = workspace_lattice(recipe)
    rep = build_representation(method, recipe, lattice, torch.Generator().manual_seed(3))
    mat = materialize(rep(), recipe.baseline.threshold)
    _stand_in_loss(mat, lattice).backward()
    grads = [p.grad for p in rep.parameters()]
    assert all(g is not None for g in grads)
    flat = torch.cat([g.reshape(-1) for g in grads])
    assert torch.isfinite(flat).all() and flat.abs().max() > 0


def occupied_fraction(method: str, recipe, seed: int) -> float:
    """Fraction of the workspace lattice's sites a random start of ``method`` makes particles."""
    lattice = workspace_lattice(recipe)
    with torch.no_grad():
        occ = build_representation(method, recipe, lattice, torch.Generator().manual_seed(seed))().occupancy
    return float((occ >= recipe.baseline.threshold).double().mean())


@pytest.mark.parametrize("threshold", [0.3, 0.5, 0.7])
@pytest.mark.parametrize("method", ["particle", "voxel", "implicit", "cppn"])
def test_random_start_occupies_half_the_sites(method, threshold):
    recipe = load_recipe("crawling", profile="quick", overrides=[f"baseline.threshold={threshold}"])
    for seed in range(3):
        fraction = occupied_fraction(method, recipe, seed)
        print(f"{method} threshold {threshold} seed {seed}: occupied fraction {fraction:.4f}")
        assert 0.2 < fraction < 0.8  # not a workspace block, not empty
        assert abs(fraction - 0.5) <= 2 / 16**3  # the median site sits at the threshold (ties aside)


def test_random_diffaqua_start_is_a_barycentre_not_a_block():
    recipe = load_recipe("crawling", profile="quick")  # the default basis of 8 solids
    fraction = occupied_fraction("diffaqua", recipe, 0)
    print(f"diffaqua seed 0: occupied fraction {fraction:.4f}")
    assert 0.05 < fraction < 0.5


def test_empty_diffaqua_start_is_redrawn():
    recipe = load_recipe("crawling", overrides=["setup.workspace=[0.03, 0.03, 0.03]"])
    lattice = workspace_lattice(recipe)
    head = build_representation("particle", recipe, lattice, torch.Generator().manual_seed(0)).head
    with torch.no_grad():  # seed 4's first barycentre is too thin for this 6^3 lattice
        first = DiffAquaRep(lattice, 4, head, torch.Generator().manual_seed(4))().occupancy
        drawn = build_representation("diffaqua", recipe, lattice, torch.Generator().manual_seed(4))().occupancy
    assert not (first >= 0.5).any() and (drawn >= 0.5).any()
    never = load_recipe("crawling", overrides=TINY + ["baseline.threshold=0.99"])  # above the kernel's ceiling
    with pytest.raises(DiffusebotError, match=rf"no random barycentre .* \({DIFFAQUA_REDRAWS} draws\)"):
        build_representation("diffaqua", never, workspace_lattice(never), torch.Generator().manual_seed(0))


def test_different_seeds_give_different_designs(recipe):
    lattice = workspace_lattice(recipe)
    for method in METHODS:
        a = build_representation(method, recipe, lattice, torch.Generator().manual_seed(0))()
        b = build_representation(method, recipe, lattice, torch.Generator().manual_seed(1))()
        assert not torch.allclose(a.occupancy, b.occupancy), method


def test_threshold_removes_particles_differentiably():
    occ = torch.tensor([0.9, 0.2, 0.6, 0.49, 0.51], dtype=torch.float64, requires_grad=True)
    member_logits = torch.tensor([[2.0, 0.0], [0.0, 1.0], [0.0, 3.0], [1.0, 0.0], [0.5, 0.4]], dtype=torch.float64,
                                 requires_grad=True)
    stiff = torch.full((5,), 3e4, dtype=torch.float64)
    mat = materialize(Design(occ, stiff, torch.softmax(member_logits, 1)), threshold=0.5)
    assert mat.keep.tolist() == [True, False, True, False, True]
    # forward: exactly a robot of unit-density particles with hard actuator groups
    assert torch.equal(mat.density.detach(), torch.ones(3, dtype=torch.float64))
    assert mat.actuator.tolist() == [0, 1, 0]
    assert torch.equal(mat.onehot.detach(), torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]], dtype=torch.float64))
    # backward: the kept sites' occupancy gets the density gradient unchanged (straight through)
    w = torch.tensor([1.0, -2.0, 3.0], dtype=torch.float64)
    ((mat.density * w).sum() + mat.onehot[:, 1].sum()).backward()
    np.testing.assert_allclose(occ.grad.numpy(), [1.0, 0.0, -2.0, 0.0, 3.0])
    # and the membership gradient is the softmax's: d softmax_1 / d logit_1 = s1 (1 - s1) on kept rows
    s = torch.softmax(member_logits.detach(), 1)[:, 1]
    expect = (s * (1 - s)).numpy() * np.array([1, 0, 1, 0, 1])
    np.testing.assert_allclose(member_logits.grad[:, 1].numpy(), expect, rtol=1e-12)


def test_cppn_and_implicit_architectures(recipe):
    lattice = workspace_lattice(recipe)
    cppn = build_representation("cppn", recipe, lattice, torch.Generator().manual_seed(0))
    assert [(lin.in_features, lin.out_features) for lin in cppn.hidden] == [(7, 28)] + [(28, 28)] * 4
    assert len(cppn.blocks) == len(CPPN_ACTIVATIONS) == 7
    sizes = [b.stop - b.start for _, b in cppn.blocks]
    assert sum(sizes) == 28 and min(sizes) == 4
    mlp = build_representation("implicit", recipe, lattice, torch.Generator().manual_seed(0))
    linears = [m for m in mlp.net if isinstance(m, torch.nn.Linear)]
    assert [(lin.in_features, lin.out_features) for lin in linears] == [(7, 32), (32, 2 + 4)]
    assert isinstance(mlp.net[1], torch.nn.Tanh)


def test_coordinate_features(recipe):
    lattice = workspace_lattice(recipe)
    f = lattice.features().numpy()
    p = lattice.positions / lattice.half
    np.testing.assert_allclose(f[:, :3], p)
    np.testing.assert_allclose(f[:, 3], np.hypot(p[:, 0], p[:, 1]))
    np.testing.assert_allclose(f[:, 4], np.hypot(p[:, 0], p[:, 2]))
    np.testing.assert_allclose(f[:, 5], np.hypot(p[:, 1], p[:, 2]))
    np.testing.assert_allclose(f[:, 6], np.linalg.norm(p, axis=1))


def test_voxel_is_coarser_and_interpolates(recipe):
    lattice = workspace_lattice(recipe)
    gen = torch.Generator().manual_seed(0)
    vox = VoxelRep(lattice, 4, build_representation("particle", recipe, lattice, gen).head, gen, voxel=0.015)
    assert vox.raw.shape[2:] == (3, 3, 3)  # 0.03 / 0.015 + 1 nodes per axis, fewer than 6 sites
    with torch.no_grad():
        vox.raw.zero_()
        vox.raw[0, 1] = 2.0  # a constant stiffness channel interpolates to the same constant
    d = vox()
    np.testing.assert_allclose(d.stiffness.detach().numpy(), d.stiffness[0].item())
    part = ParticleRep(lattice, 4, vox.head, gen)
    assert vox.raw.numel() < part.raw.numel()


def test_diffaqua_barycenter(recipe):
    lattice = workspace_lattice(recipe)
    rep = build_representation("diffaqua", recipe, lattice, torch.Generator().manual_seed(0))
    assert isinstance(rep, DiffAquaRep) and rep.shapes == ("ball", "box", "quadruped")
    with torch.no_grad():
        rep.weight_logits.copy_(torch.tensor([0.0, 50.0, 0.0]))
        np.testing.assert_allclose(rep.barycenter().numpy(), rep.maps[1].numpy(), atol=1e-12)
        box = int((rep().occupancy >= 0.5).sum())
        rep.weight_logits.copy_(torch.tensor([50.0, 0.0, 0.0]))
        ball = int((rep().occupancy >= 0.5).sum())
    assert box > 0.8 * 6**3 and box > ball > 0  # the box fills its workspace (bar corners), a ball less
    # the stored maps are optimal matchings: no random re-pairing transports the reference cheaper
    ref = np.random.default_rng(0).uniform(-0.015, 0.015, size=(64, 3))
    mapped = rep.maps[1].numpy()
    best = ((ref - mapped) ** 2).sum()
    rng = np.random.default_rng(1)
    assert all(best <= ((ref - mapped[rng.permutation(64)]) ** 2).sum() for _ in range(20))


def test_budget_matches_codesign(recipe):
    assert baseline_steps(recipe) == recipe.codesign.mcmc_steps * len(codesign_times(recipe.codesign))
    assert baseline_steps(load_recipe("crawling", overrides=TINY + ["baseline.steps=3"])) == 3
    assert n_groups(load_recipe("balancing")) == 0
