"""Every task's metric on hand-made robots has the sign and size the physics implies."""

import math

import numpy as np
import pytest
import torch

from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.sim.controllers import SequenceController
from diffusebot_cli.sim.tasks import get_task
from tests.sim import robots

H = 0.005  # quick profile spacing: dx 0.01 / 2 particles per cell


def score(task, robot, overrides=(), controller="prescribed"):
    recipe = load_recipe(task, overrides=list(overrides))
    assert recipe.sim.dx / recipe.sim.particles_per_cell == H
    t = get_task(task)
    ep = t.build(robot, recipe, arch="cpu")
    ctrl = ep.controller if controller == "prescribed" else controller
    with torch.no_grad():
        traj = ep.run(controller=ctrl)
    assert not traj.failed, traj.failure
    return t.metric(traj, ep), float(t.loss(traj, ep)), ep


def body_travel_x(ep, controller, body):
    """Signed x travel of a body's centre of mass, from the positions (not through the task)."""
    with torch.no_grad():
        x = ep.run(controller=controller).positions()[:, torch.from_numpy(ep.sim.particles.body == body), 0]
    return float(x[-1].double().mean() - x[0].double().mean())


def test_crawling_prescribed_gait_moves_a_quadruped_and_rest_does_not():
    q = robots.quadruped(H)
    moved, loss, ep = score("crawling", q)
    still, _, _ = score("crawling", q, controller=SequenceController(np.zeros((100, 4))))
    assert moved > 1e-3 and loss == pytest.approx(-moved, abs=1e-6)
    assert still < 0.2 * moved
    # the metric is the robot's own centre-of-mass travel along x (|dx|, the appendix's), and the
    # gait played backwards walks the other way: direction comes from the phases, not the metric
    dt = ep.sim.scene.frame_dt
    table = np.stack([ep.controller(f, f * dt, None).detach().numpy() for f in range(100)])
    forward = body_travel_x(ep, SequenceController(table), body=0)
    backward = body_travel_x(ep, SequenceController(table[::-1].copy()), body=0)
    assert moved == pytest.approx(abs(forward), rel=1e-4)
    assert forward * backward < 0


def test_hurdling_metric_is_signed_travel_toward_the_obstacle():
    # the prescribed ramp drives the obstacle-side group harder; swapping the two channels
    # mirrors the push, so the signed x travel must flip
    robot = robots.split(robots.box([0.06, 0.04, 0.04], H), 0)
    ramp, _, ep = score("hurdling", robot)
    table = ep.controller.values.detach().numpy()
    swapped, _, _ = score("hurdling", robot, controller=SequenceController(table[:, ::-1].copy()))
    assert abs(ramp) > 0.01 and abs(swapped) > 0.01 and ramp * swapped < 0
    assert ep.info["obstacle"].center[0] > 0.07  # the obstacle is ahead, along +x


def test_a_robot_pushed_into_the_hurdle_does_not_pass_through_it():
    # lower than the hurdle, thrown at it at 1 m/s with no actuation: it must stop at its near face
    robot = robots.split(robots.box([0.04, 0.025, 0.04], H), 0)
    ep = get_task("hurdling").build(robot, load_recipe("hurdling"), arch="cpu")
    obstacle = ep.info["obstacle"]
    near_face = obstacle.center[0] - obstacle.half[0]
    start = ep.sim.particles.x[:, 0].max()
    v0 = torch.tensor([[1.0, 0.0, 0.0]]).expand(ep.sim.n, 3)
    with torch.no_grad():
        traj = ep.run(v0=v0, controller=SequenceController(np.zeros((100, 2))))
    x = traj.positions()[:, :, 0]
    assert not traj.failed
    assert float(x.max()) > near_face - 0.01 > start  # it did reach the hurdle
    assert float(x.max()) < near_face + 0.01  # within the one cell of grid contact, never beyond


def test_gripping_closing_fingers_lift_the_cube():
    finger = robots.split(robots.box([0.02, 0.08, 0.04], H), 0)
    lift, _, ep = score("gripping", finger)
    rest, _, _ = score("gripping", finger, controller=SequenceController(np.zeros((100, 2))))
    assert lift > 2e-3
    assert abs(rest) < 1e-3
    assert ep.sim.particles.glued.any() and (ep.sim.particles.body == 1).any()


def test_gripping_reads_the_lift_where_the_fingers_hold_the_cube():
    # the closing ramp ends at frame 50 and the release drops the cube: the metric is frame 50's lift, not the last's
    finger = robots.split(robots.box([0.02, 0.08, 0.04], H), 0)
    recipe = load_recipe("gripping")
    ep = get_task("gripping").build(finger, recipe, arch="cpu")
    with torch.no_grad():
        traj = ep.run()
    y = traj.positions()[:, torch.from_numpy(ep.sim.particles.body == 1), 1].double().mean(1)
    held, last = float(y[50] - y[0]), float(y[-1] - y[0])
    assert get_task("gripping").metric(traj, ep) == pytest.approx(held, rel=1e-4)
    assert held > 2 * last > 0  # the box finger lifts the cube ~21 mm held, ~4 mm after the release
    short = load_recipe("gripping", overrides=["sim.frames=20"])
    assert get_task("gripping").build(finger, short, arch="cpu").info["lift_frame"] == 20
    last_frame = load_recipe("gripping", overrides=["setup.lift_frame=-1"])
    assert get_task("gripping").build(finger, last_frame, arch="cpu").info["lift_frame"] == 100


def test_both_gripping_fingers_carry_the_design_gradient():
    # the mirrored finger starts at the designed one reflected through x = 0 and, differentiably,
    # follows it: d loss / d design must include what the right finger feels
    finger = robots.split(robots.box([0.02, 0.06, 0.04], H), 0)
    ep = get_task("gripping").build(finger, load_recipe("gripping"), arch="cpu")
    n = ep.n_robot
    solid = torch.from_numpy(finger.positions).to(ep.sim.torch_dtype).requires_grad_(True)
    x0 = ep.initial_positions(solid)
    start = torch.from_numpy(ep.sim.particles.x).to(x0.dtype)
    assert torch.allclose(x0.detach(), start, atol=1e-6)
    weights = torch.randn(n, 3, dtype=x0.dtype)
    (x0[n : 2 * n] * weights).sum().backward()
    assert torch.allclose(solid.grad, weights * torch.tensor([-1.0, 1.0, 1.0], dtype=x0.dtype))

    def grad(mirror_follows: bool) -> torch.Tensor:
        s = solid.detach().clone().requires_grad_(True)
        x = ep.initial_positions(s)
        if not mirror_follows:
            x = torch.cat([x[:n], x[n:].detach()])
        traj = ep.run(x0=x, frames=8)
        cube = torch.from_numpy(ep.sim.particles.body == 1)
        traj.positions()[-1][cube, 1].mean().backward()
        return s.grad

    both, left_only = grad(True), grad(False)
    assert (both - left_only).norm() > 0.1 * left_only.norm()


def test_moving_box_moves_the_box():
    moved, _, ep = score("moving_box", robots.split(robots.box([0.12, 0.03, 0.04], H), 1, (1.0, 0.0, 0.0)))
    assert moved > 5e-3
    # it is the box's travel (body 1) that scores, not the robot's
    box_travel = body_travel_x(ep, ep.controller, body=1)
    assert moved == pytest.approx(abs(box_travel), rel=1e-4)
    assert abs(body_travel_x(ep, ep.controller, body=0)) != pytest.approx(moved, rel=0.05)
    box = ep.sim.particles.x[ep.sim.particles.body == 1]
    robot = ep.sim.particles.x[ep.sim.particles.body == 0]
    assert box[:, 1].min() > robot[:, 1].max() - 1e-9  # it starts on top of the robot's right end
    assert box[:, 0].mean() == pytest.approx(robot[:, 0].max(), abs=H)


def test_landing_metric_is_exp_minus_distance_and_rewards_landing_on_target():
    cube = robots.box([0.04, 0.04, 0.04], H)
    far, dist, _ = score("landing", cube)
    near, _, _ = score("landing", cube, ["setup.robot_offset=[0.0,0.03,0.0]", "setup.initial_velocity=[0,0,0]"])
    assert far == pytest.approx(math.exp(-dist), rel=1e-5)
    assert 0.5 < far < near <= 1.0 and near > 0.97


def test_balancing_iou_is_high_when_resting_and_low_when_thrown_off():
    slab = robots.box([0.04, 0.02, 0.04], H)
    rest, loss, _ = score("balancing", slab, ["setup.initial_velocity=[0,0,0]"])
    thrown, _, _ = score("balancing", slab, ["setup.initial_velocity=[0.6,0.5,0]"])
    assert rest > 0.5 and thrown < 0.5 * rest and loss < 0
