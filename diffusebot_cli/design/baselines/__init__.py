"""Baseline design representations co-optimised with the simulator (paper Table 2)."""

from diffusebot_cli.design.baselines.run import METHODS, BaselineResult, attempt_factory, run_baseline

__all__ = ["METHODS", "BaselineResult", "attempt_factory", "run_baseline"]
