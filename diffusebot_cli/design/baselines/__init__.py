"""Baseline design representations co-optimised with the simulator (paper Table 2)."""

from diffusebot_cli.design.baselines.run import METHODS, BaselineResult, run_baseline

__all__ = ["METHODS", "BaselineResult", "run_baseline"]
