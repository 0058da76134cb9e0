"""Every task's metric for three primitive robots (box, quadruped, sphere) under the prescribed
controller, quick profile: the figures a change to the tasks or the simulator moves.

Usage: python benchmarks/task_primitives.py
Runs against whatever ``diffusebot_cli`` is importable, so ``PYTHONPATH=<old checkout>`` measures
older code for a before/after table. Prints one line per cell, then all cells as JSON.
"""

import json

import torch

from diffusebot_cli.design.objective import robot_spec
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.robot import robot_from_mesh
from diffusebot_cli.sim.tasks import get_task

TASKS = ("balancing", "landing", "crawling", "hurdling", "gripping", "moving_box")
PRIMITIVES = ("box", "quadruped", "sphere")


def main() -> None:
    torch.set_num_threads(1)
    cells = {}
    for name in TASKS:
        recipe = load_recipe(name, "quick")
        task = get_task(name)
        for primitive in PRIMITIVES:
            robot = robot_from_mesh(primitive_mesh(primitive, recipe.setup.workspace), recipe)
            episode = task.build(robot_spec(robot), recipe, arch="cpu")
            with torch.no_grad():
                traj = episode.run()
            cells[f"{name}/{primitive}"] = None if traj.failed else round(task.metric(traj, episode), 5)
            print(name, primitive, cells[f"{name}/{primitive}"], flush=True)
    print(json.dumps(cells))


if __name__ == "__main__":
    main()
