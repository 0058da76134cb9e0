"""The simulator's fixed sizes, shared by the host code (``mpm.py``) and the Taichi kernels
(``_kernels.py``, imported only after ``ti.init``)."""

MAX_GROUPS = 16  # actuator groups the kernels hold
MAX_BOXES = 2  # static box colliders per scene (balancing stick, landing target, hurdle)
STATE_DIM = 24  # per particle: x(3) v(3) C(9) F(9), packed row-major
WALL_NODES = 3  # grid nodes within this many of a face are free-slip walls; Scene.around pads by as many
