"""benchmarks/results_tables.py: RESULTS' table blocks hold the files ``diffusebot table`` wrote."""

import pytest

from .conftest import REPO, load_benchmark

results_tables = load_benchmark("results_tables")

DOC = "intro\n<!-- table: t/table1.md -->\nold figures\n<!-- /table -->\nafter\n"


@pytest.fixture
def root(tmp_path):
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "table1.md").write_text("| a | b |\n|---|---|\n| 0.012 | 0.034 |\n")
    return tmp_path


def test_block_gets_its_files_text_and_nothing_else_changes(root):
    out = results_tables.splice(DOC, root)
    assert out == "intro\n<!-- table: t/table1.md -->\n| a | b |\n|---|---|\n| 0.012 | 0.034 |\n<!-- /table -->\nafter\n"
    assert results_tables.splice(out, root) == out  # a second pass changes nothing


def test_a_changed_cell_file_makes_the_block_stale(root):
    current = results_tables.splice(DOC, root)
    (root / "t" / "table1.md").write_text("| a | b |\n|---|---|\n| 0.013 | 0.034 |\n")
    assert results_tables.splice(current, root) != current
    assert "0.013" in results_tables.splice(current, root)


@pytest.mark.parametrize(
    "doc, message",
    [
        ("<!-- table: t/table1.md -->\nno end\n", "no closing"),
        ("<!-- table: t/missing.md -->\n<!-- /table -->\n", "does not exist"),
    ],
)
def test_bad_blocks_are_refused(root, doc, message):
    with pytest.raises(ValueError, match=message):
        results_tables.splice(doc, root)


@pytest.mark.parametrize("document", ["RESULTS.md", "results_log.md"])
def test_the_results_documents_are_in_step_with_the_committed_tables(document):
    # fails when a figure in a table block of the document is edited by hand, or a committed
    # table file changes without the document being regenerated
    assert results_tables.main([str(REPO / "docs" / document), "--check"]) == 0
