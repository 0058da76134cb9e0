"""The package's layers (pyproject.toml ``[tool.importlinter]``): no stage imports upward."""

import pytest

from .conftest import REPO


def test_stages_import_downward_only(monkeypatch):
    cli = pytest.importorskip("importlinter.cli", reason="import-linter is a dev dependency: pip install -e .[dev]")
    monkeypatch.chdir(REPO)
    assert cli.lint_imports(no_cache=True) == 0  # 0: every contract kept (the report is printed above)


def _graph():
    grimp = pytest.importorskip("grimp", reason="grimp comes with import-linter: pip install -e .[dev]")
    return grimp.build_graph("diffusebot_cli", "rich", "typer", "matplotlib")


def test_no_import_cycles():
    # grimp sees imports inside functions too, so a circle hidden by a lazy import counts
    graph = _graph()
    cycles = sorted({tuple(sorted((a, b))) for a in graph.modules if a.startswith("diffusebot_cli")
                     for b in graph.find_modules_directly_imported_by(a)
                     if graph.chain_exists(importer=b, imported=a)})
    assert cycles == []


def test_stage_modules_do_not_print_or_draw():
    # what prints, shows progress or draws lives in runs/ (docs/ARCHITECTURE.md, "The orchestration layer")
    graph = _graph()
    stages = tuple(f"diffusebot_cli.{s}." for s in ("prior", "robotize", "sim", "design", "export", "shapes"))
    offenders = {m for m in graph.modules if m.startswith(stages)
                 and any(b.split(".")[0] in ("rich", "typer", "matplotlib") or b == "diffusebot_cli.console"
                         for b in graph.find_modules_directly_imported_by(m))}
    assert offenders == set()
