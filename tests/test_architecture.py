"""The package's layers (pyproject.toml ``[tool.importlinter]``): no stage imports upward."""

import pytest

from .conftest import REPO


def test_stages_import_downward_only(monkeypatch):
    cli = pytest.importorskip("importlinter.cli", reason="import-linter is a dev dependency: pip install -e .[dev]")
    monkeypatch.chdir(REPO)
    assert cli.lint_imports(no_cache=True) == 0  # 0: every contract kept (the report is printed above)
