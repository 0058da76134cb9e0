"""The six tasks of the paper's appendix ("Details in task setup")."""

from __future__ import annotations

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.sim.tasks.balancing import Balancing
from diffusebot_cli.sim.tasks.base import Episode, RobotSpec, Task
from diffusebot_cli.sim.tasks.crawling import Crawling
from diffusebot_cli.sim.tasks.gripping import Gripping
from diffusebot_cli.sim.tasks.hurdling import Hurdling
from diffusebot_cli.sim.tasks.landing import Landing
from diffusebot_cli.sim.tasks.moving_box import MovingBox

TASKS: dict[str, type[Task]] = {
    t.name: t for t in (Balancing, Landing, Crawling, Hurdling, Gripping, MovingBox)
}


def get_task(name: str) -> Task:
    """The task object for a name (``moving-box`` and ``moving_box`` both work)."""
    key = name.replace("-", "_")
    if key not in TASKS:
        raise DiffusebotError(f"`task`: unknown task {name!r} (expected one of {', '.join(TASKS)})")
    return TASKS[key]()


__all__ = ["TASKS", "Episode", "RobotSpec", "Task", "get_task"]
