"""Write a robot artifact and a labelled PLY from a box of particles, read them back, and compare.

Usage: python examples/artifact_round_trip.py OUT_DIR
"""

import sys
from pathlib import Path

import numpy as np

from diffusebot_cli.artifacts import read_artifact, read_ply, write_artifact, write_ply
from diffusebot_cli.recipes import load_recipe, recipe_to_dict

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/demo")
recipe = load_recipe("crawling", "quick")
spacing = recipe.sim.dx / recipe.sim.particles_per_cell
axis = np.arange(0.0, 0.04, spacing, dtype=np.float32)
positions = np.stack(np.meshgrid(axis, axis / 2, axis, indexing="ij"), -1).reshape(-1, 3)
# Four actuator quadrants on the xz plane, as the crawling task prescribes.
centre = positions.mean(0)
actuator = ((positions[:, 0] > centre[0]) * 2 + (positions[:, 2] > centre[2])).astype(np.int32)
data = {
    "positions": positions,
    "actuator": actuator,
    "fibre": np.tile(np.float32([0, 1, 0]), (len(positions), 1)),
    "stiffness": np.full(len(positions), recipe.sim.youngs_modulus, np.float32),
}
path = write_artifact(out / "robot.h5", "robot", data, config=recipe_to_dict(recipe), seed=0, attrs={"task": "crawling"})
back = read_artifact(path, "robot")
assert all(np.array_equal(back.data[k], v) for k, v in data.items())
ply = write_ply(out / "robot.ply", positions, labels=actuator)
assert np.array_equal(read_ply(ply)["labels"], actuator)
print(f"round trip ok: {len(positions)} particles -> {path} and {ply}")
