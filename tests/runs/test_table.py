"""`table` on a stand-in setting: Markdown/CSV structure, bold best, resume from the cell cache, row selection,
and the content keys of cells, co-design results and the embed-opt runs the table reuses."""

import csv
import io
import json
from types import SimpleNamespace

import h5py
import numpy as np
import pytest

from diffusebot_cli.design.buffer import Buffer
from diffusebot_cli.design.cache_key import key_record, weights_hash
from diffusebot_cli.design.embed_opt import HISTORY_COLUMNS, EmbedOptState
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import TASKS, load_recipe
from diffusebot_cli.runs import cells as table_cells
from diffusebot_cli.runs import paper_tables, table
from diffusebot_cli.runs.embed_opt import checkpoint_parts, save_state
from diffusebot_cli.runs.paper_tables import select_rows
from diffusebot_cli.runs.table import Row, TableSpec, compute_table, write_table

from ..conftest import REPO


def spec(calls):
    def row(label, offset):
        def fn(task):
            calls.append((offset, task))
            return [offset + len(task) * 0.01, offset + len(task) * 0.03]
        return Row(label, fn, lambda task: {"offset": offset})

    return TableSpec("Table 1", "stand-in", (row("none", 0.0), row("EO", 1.0)), ("crawling", "landing"))


def test_markdown_csv_png_structure(tmp_path):
    calls = []
    out = write_table(spec(calls), tmp_path)
    md = out["md"].read_text().splitlines()
    assert md[2] == "| method | crawling | landing |"
    assert md[4].startswith("| none | 0.160 ± 0.080 (2) | 0.140 ± 0.070 (2)")
    assert "**1.160 ± 0.080 (2)**" in md[5]
    rows = list(csv.DictReader(io.StringIO(out["csv"].read_text())))
    assert len(rows) == 4 and rows[0]["method"] == "none" and rows[0]["n"] == "2"
    assert all(float(r["wall_s"]) >= 0.0 for r in rows)
    assert md[-1].startswith("Wall time of the cells: ") and md[-1].endswith("over 4 of 4 cells.")
    assert out["png"].read_bytes()[:4] == b"\x89PNG"
    assert len(calls) == 4


def test_resume_uses_cached_cells(tmp_path):
    calls = []
    write_table(spec(calls), tmp_path)
    (tmp_path / "cells" / "table_1" / "eo" / "landing.json").unlink()  # as if killed before this cell
    again = []
    out = write_table(spec(again), tmp_path)
    assert again == [(1.0, "landing")]
    assert "1.140 ± 0.070 (2)" in out["md"].read_text()


def test_a_row_with_the_same_key_in_another_table_is_read_not_recomputed(tmp_path):
    """Table 5's "EO" is Table 1's "EO": the second table copies the first's cell. A row of another
    label with the same key (co-design's key is its embedding's) is computed, not copied."""
    write_table(spec([]), tmp_path)
    calls = []

    def row(label, offset):
        def fn(task):
            calls.append(label)
            return [offset]
        return Row(label, fn, lambda task: {"offset": offset})

    other = TableSpec("Table 5", "stand-in", (row("EO", 1.0), row("EO + CD", 1.0)), ("crawling",))
    cells = compute_table(other, tmp_path)
    assert calls == ["EO + CD"] and cells[("EO + CD", "crawling")].scores == [1.0]
    assert cells[("EO", "crawling")].scores == pytest.approx([1.08, 1.24])  # Table 1's cell
    copied = json.loads((tmp_path / "cells" / "table_5" / "eo" / "crawling.json").read_text())
    assert copied["row"] == "EO" and copied["key"] == key_record(offset=1.0)["key"]
    assert compute_table(other, tmp_path) and calls == ["EO + CD"]


def test_cells_cached_without_a_time_are_counted_as_such(tmp_path):
    import json

    write_table(spec([]), tmp_path)
    old = tmp_path / "cells" / "table_1" / "none" / "crawling.json"
    data = json.loads(old.read_text())
    assert data["wall_s"] >= 0.0
    del data["wall_s"]  # a cell written before cells were timed
    old.write_text(json.dumps(data))
    out = write_table(spec([]), tmp_path)
    assert out["md"].read_text().rstrip().endswith("over 3 of 4 cells; 1 cached without a time.")
    rows = csv.DictReader(io.StringIO(out["csv"].read_text()))  # read before the next write replaces it
    none_crawling = next(r for r in rows if r["method"] == "none" and r["task"] == "crawling")
    assert none_crawling["wall_s"] == "" and none_crawling["mean"] == "0.16"
    for cell in (tmp_path / "cells").rglob("*.json"):
        data = json.loads(cell.read_text())
        data.pop("wall_s", None)
        cell.write_text(json.dumps(data))
    untimed = write_table(spec([]), tmp_path)["md"].read_text().rstrip()
    assert untimed.endswith("not recorded (all 4 were cached before cells were timed).")


def test_a_single_value_cell_shows_no_spread(tmp_path):
    one = TableSpec("Table 2", "best of", (Row("particle", lambda task: [0.25], lambda task: {}),), ("crawling",))
    md = write_table(one, tmp_path)["md"].read_text().splitlines()
    assert md[4] == "| particle | 0.250 (1) |"


def test_best_of_shows_each_cells_maximum(tmp_path):
    rows = (Row("particle", lambda task: [0.1, 0.7, 0.2], lambda task: {}),
            Row("DiffuseBot", lambda task: [0.4, 0.5, 0.6], lambda task: {}))
    out = write_table(TableSpec("Table 2", "stand-in", rows, ("crawling",), best_of=True), tmp_path)
    md = out["md"].read_text().splitlines()
    at = md.index("Best of each cell's attempts (the paper's measure):")
    assert md[at + 4] == "| particle | **0.700** |" and md[at + 5] == "| DiffuseBot | 0.600 |"
    assert "**0.500 ± 0.082 (3)**" in md[5]  # the main table still bolds the best mean
    assert [r["max"] for r in csv.DictReader(io.StringIO(out["csv"].read_text()))] == ["0.7", "0.6"]
    assert not any("Best of" in ln for ln in write_table(spec([]), tmp_path / "t1")["md"].read_text().splitlines())


def test_table2_cells_are_one_baseline_attempt_per_seed(tmp_path, monkeypatch):
    from diffusebot_cli.design.baselines import run as baseline_run

    attempts, simulators = [], []

    def fake_baseline(method, recipe, *, seed, inits, simulator):
        attempts.append((method, recipe.task, seed, inits))
        return SimpleNamespace(score=seed + 0.1 * len(method), failure="")

    monkeypatch.setattr(baseline_run, "run_baseline", fake_baseline)
    monkeypatch.setattr(baseline_run, "TaskSimulator", lambda recipe, arch: simulators.append(arch) or object())
    monkeypatch.setattr(table_cells.TableRun, "codesign_scores", lambda self, task, *variant: [9.0, 1.0, 2.0])
    run = table_cells.TableRun(tmp_path, n=3, seed=5)
    table = select_rows(paper_tables.table2(run, ("crawling",)), ("voxel", "DiffuseBot"))
    out = write_table(table, tmp_path)
    assert attempts == [("voxel", "crawling", s, 1) for s in (5, 6, 7)]  # one initialisation per seed
    assert len(simulators) == 1  # one simulator for the cell's attempts
    cells = {r["method"]: r for r in csv.DictReader(io.StringIO(out["csv"].read_text()))}
    assert cells["voxel"]["n"] == "3" and float(cells["voxel"]["max"]) == pytest.approx(7.5)
    assert cells["DiffuseBot"]["n"] == "3" and cells["DiffuseBot"]["max"] == "9"  # every co-design sample
    paired_rows = list(csv.DictReader(io.StringIO(out["paired_csv"].read_text())))
    assert [(r["better"], r["worse"], r["n"]) for r in paired_rows] == [("DiffuseBot", "voxel", "3")]


def test_the_code_key_reads_the_scoring_source_but_not_its_presentation():
    from pathlib import Path

    import diffusebot_cli
    from diffusebot_cli.design.cache_key import scoring_files

    root = Path(diffusebot_cli.__file__).parent
    read = {f.relative_to(root).as_posix() for f in scoring_files(root)}
    assert {"sim/mpm.py", "robotize/actuators.py", "prior/sampler.py", "design/baselines/run.py",
            "runs/cells.py", "runs/evaluate.py", "recipes.py", "lattice.py"} <= read
    assert not read & {"runs/table.py", "runs/paper_tables.py", "design/stats.py", "runs/picture.py", "runs/sheet.py",
                       "sim/render.py"}


def test_select_rows_keeps_the_named_methods_only(tmp_path):
    calls = []
    only_eo = select_rows(spec(calls), ("eo",))
    assert [row.label for row in only_eo.rows] == ["EO"]
    out = write_table(only_eo, tmp_path)
    assert {offset for offset, _ in calls} == {1.0}
    assert "| none |" not in out["md"].read_text()
    assert len(select_rows(spec(calls), ()).rows) == 2  # no rows given: all kept
    with pytest.raises(DiffusebotError, match="its rows: none, EO"):
        select_rows(spec(calls), ("EO+CD",))


def test_codesign_scores_are_computed_once_per_task(tmp_path, monkeypatch):
    calls = []

    def fake_codesign(recipe, out, *, cond, n, seed, post_hoc, workers, ray_address):
        calls.append((recipe.task, n, seed))
        return None, [SimpleNamespace(score=0.1 * (seed + i)) for i in range(n)]

    monkeypatch.setattr(table_cells, "codesign_for_task", fake_codesign)
    monkeypatch.setattr(table_cells.TableRun, "optimised", lambda self, task: None)
    run = table_cells.TableRun(tmp_path, n=3, seed=2)
    first = run.codesign_scores("crawling")
    assert run.codesign_scores("crawling") == first == pytest.approx([0.2, 0.3, 0.4])
    assert calls == [("crawling", 3, 2)]
    table_cells.TableRun(tmp_path, n=4, seed=2).codesign_scores("crawling")  # another n: run again
    assert calls[-1] == ("crawling", 4, 2)


def test_the_ablation_runs_each_codesign_variant_once_and_reuses_table_1s(tmp_path, monkeypatch):
    calls = []

    def fake_codesign(recipe, out, *, cond, n, seed, post_hoc, workers, ray_address):
        calls.append((recipe.codesign.t_max, post_hoc, out.name))
        return None, [SimpleNamespace(score=recipe.codesign.t_max * (1 + 0.01 * i) + post_hoc) for i in range(n)]

    monkeypatch.setattr(table_cells, "codesign_for_task", fake_codesign)
    monkeypatch.setattr(table_cells.TableRun, "optimised", lambda self, task: None)
    monkeypatch.setattr(table_cells.TableRun, "sample_scores", lambda self, task, cond, weights=None: [0.0, 0.1])
    run = table_cells.TableRun(tmp_path, profile="standard", n=2)
    write_table(select_rows(paper_tables.table1(run, ("crawling",)), ("EO + CD",)), tmp_path)
    assert calls == [(200, False, "crawling.h5")]
    out = write_table(paper_tables.ablation(run), tmp_path)
    assert calls[1:] == [(200, True, "crawling_post_hoc.h5"), (100, False, "crawling_t_max100.h5"),
                         (400, False, "crawling_t_max400.h5")]  # the in-diffusion row read Table 1's samples
    means = {r["method"]: float(r["mean"]) for r in csv.DictReader(io.StringIO(out["csv"].read_text()))}
    assert means == pytest.approx({"EO": 0.05, "EO + CD": 201.0, "post-hoc": 202.0,
                                   "half t_max": 100.5, "twice t_max": 402.0})
    pairs = [(r["better"], r["worse"]) for r in csv.DictReader(io.StringIO(out["paired_csv"].read_text()))]
    assert pairs == [("EO + CD", "EO"), ("EO + CD", "post-hoc"), ("EO + CD", "half t_max"), ("EO + CD", "twice t_max")]
    write_table(paper_tables.ablation(run), tmp_path)
    assert len(calls) == 4  # all cached
    # on another task the sweep starts from that task's t_max (every standard recipe has 200: set 150)
    landing = paper_tables.OverriddenRun(tmp_path, profile="standard", n=2, sets=("landing:codesign.t_max=150",))
    write_table(select_rows(paper_tables.ablation(landing, ("landing",)), ("twice t_max",)), tmp_path)
    assert calls[4:] == [(300, False, "landing_t_max300.h5")]


def test_each_table_runs_on_its_own_tasks_unless_tasks_are_named(tmp_path, monkeypatch):
    from diffusebot_cli.runs import table as table_module

    written = {}
    monkeypatch.setattr(table_module, "write_table", lambda spec, folder: written.setdefault(spec.name, spec.tasks))
    run = table_cells.TableRun(tmp_path, profile="standard", n=2)
    paper_tables.run_tables(run, ("1", "2", "5", "ablation"))
    assert written == {"Table 1": TASKS, "Table 2": TASKS, "Table 5": ("crawling",), "Ablation": ("crawling",)}
    written.clear()
    paper_tables.run_tables(run, ("1", "5", "ablation"), ("landing",))
    assert written == {"Table 1": ("landing",), "Table 5": ("crawling",), "Ablation": ("landing",)}


@pytest.fixture
def content(tmp_path, monkeypatch):
    """TableRun on stand-in content that a test can change: a weights file (only hashed, never
    loaded) and the optimised embedding (no embed-opt runs)."""
    state = SimpleNamespace(weights=tmp_path / "prior.safetensors", embedding=np.full(8, 0.5, np.float32),
                            patch=monkeypatch)
    state.weights.write_bytes(b"weights A")
    monkeypatch.setattr(table_cells.TableRun, "recipe",
                        lambda self, task, overrides=(): load_recipe(task, self.profile, [f"prior.weights={state.weights}"]))
    monkeypatch.setattr(table_cells.TableRun, "optimised", lambda self, task: state.embedding)
    return state


BASE = {"seed": 0, "n": 1, "profile": "quick"}
LAST = {"seed": 7, "n": 3, "profile": "paper"}
# one change of content after another: (what changed, the TableRun settings, the change to the stand-in content)
CHANGES = [
    ("seed", {**BASE, "seed": 7}, None),
    ("n", {**BASE, "seed": 7, "n": 3}, None),
    ("profile", LAST, None),
    ("weights", LAST, lambda c: c.weights.write_bytes(b"weights B")),  # the same path, other bytes
    ("embedding", LAST, lambda c: setattr(c, "embedding", c.embedding + 1)),
    ("code", LAST, lambda c: c.patch.setattr(table_cells, "code_hash", lambda: "a fixed simulator")),
]


def test_a_cell_is_recomputed_when_its_content_changes(tmp_path, monkeypatch, content):
    computed = []

    def fake_scores(self, task, cond, weights=None):
        computed.append("EO" if cond.any() else "none")
        return [float(self.seed)] * self.n

    monkeypatch.setattr(table_cells.TableRun, "sample_scores", fake_scores)

    def table(settings):
        computed.clear()
        run = table_cells.TableRun(tmp_path / "t", **settings)
        cells = compute_table(select_rows(paper_tables.table1(run, ("crawling",)), ("none", "EO")), run.folder)
        return set(computed), cells[("EO", "crawling")].scores

    assert table(BASE) == ({"none", "EO"}, [0.0])
    assert table(BASE) == (set(), [0.0])  # the same content: both cells reused
    for name, settings, change in CHANGES:
        if change:
            change(content)
        # an EO cell is keyed by what its embed-opt run is made from, not by c: c alone changing
        # (here without a cause) re-keys nothing, and the "none" row never used it
        recomputed = set() if name == "embedding" else {"none", "EO"}
        assert table(settings) == (recomputed, [7.0] * settings["n"]), name
        assert table(settings) == (set(), [7.0] * settings["n"]), name
    cell = tmp_path / "t" / "cells" / "table_1" / "none" / "crawling.json"
    old = json.loads(cell.read_text())
    assert set(old["parts"]) == {"recipe", "seed", "n", "weights", "condition", "code"}
    cell.write_text(json.dumps({k: v for k, v in old.items() if k not in ("key", "parts")}))  # a cell from before keys
    assert table(LAST)[0] == {"none"}


def test_a_codesign_result_is_recomputed_when_its_content_changes(tmp_path, monkeypatch, content):
    calls = []

    def fake_codesign(recipe, out, *, cond, n, seed, post_hoc, workers, ray_address):
        calls.append((recipe.profile, n, seed, float(cond[0])))
        return None, [SimpleNamespace(score=float(seed + i)) for i in range(n)]

    monkeypatch.setattr(table_cells, "codesign_for_task", fake_codesign)

    def scores(settings):
        return table_cells.TableRun(tmp_path, **settings).codesign_scores("crawling")

    assert scores(BASE) == scores(BASE) == [0.0] and len(calls) == 1
    expected = 1
    for name, settings, change in CHANGES:
        if change:
            change(content)
        expected += name != "embedding"  # keyed by the embed-opt run's provenance, not by c
        for _ in range(2):  # run once, then reused
            assert scores(settings) == [7.0 + s for s in range(settings["n"])] and len(calls) == expected, name
    assert calls[-1] == ("paper", 3, 7, 1.5)
    cache = tmp_path / "codesign" / "crawling.json"
    cache.write_text(json.dumps({"n": 3, "seed": 7, "profile": "paper", "scores": [9.0]}))  # a result from before keys
    assert scores(LAST) == [7.0, 8.0, 9.0] and len(calls) == expected + 1


def test_committed_eo_cells_resume_the_table_without_running_embed_opt(tmp_path, monkeypatch):
    """A fresh clone has the cells under results/ but no embed-opt checkpoint: the EO, EO + CD and
    FT cells are keyed by what their embed-opt run would be made from, so they are read, not rerun."""
    def no_embed_opt(*args, **kwargs):
        raise AssertionError("embed-opt ran")

    monkeypatch.setattr(table_cells, "embed_opt_for_task", no_embed_opt)
    run = table_cells.TableRun(tmp_path, n=2, seed=3)
    spec = select_rows(paper_tables.table1(run, ("crawling",)), ("EO", "EO + CD"))
    for row, parts in (("eo", run.optimised_parts("crawling")), ("eo_cd", run.optimised_parts("crawling"))):
        cell = tmp_path / "cells" / "table_1" / row / "crawling.json"
        cell.parent.mkdir(parents=True)
        cell.write_text(json.dumps({"row": row, "task": "crawling", **key_record(**parts), "scores": [0.1, 0.2]}))
    cells = compute_table(spec, tmp_path)
    assert cells[("EO", "crawling")].scores == cells[("EO + CD", "crawling")].scores == [0.1, 0.2]
    other = table_cells.TableRun(tmp_path, n=2, seed=4)  # another seed: another embed-opt run, so it would run
    with pytest.raises(AssertionError, match="embed-opt ran"):
        compute_table(select_rows(paper_tables.table1(other, ("crawling",)), ("EO",)), tmp_path)


def test_the_table_runs_embed_opt_afresh_over_a_checkpoint_of_other_content(tmp_path, monkeypatch):
    out = tmp_path / "embed-opt" / "crawling-embedding" / "embedding.h5"
    recipe = load_recipe("crawling", "quick")

    def checkpoint(epochs_done):
        rng = np.random.default_rng(0)
        buffer = Buffer(rng.normal(size=(2, 4, 3)).astype(np.float32), np.ones(2, np.float32), np.arange(2))
        history = {c: [0.0] * epochs_done for c in HISTORY_COLUMNS}
        parts = checkpoint_parts(recipe, seed=0, weights_sha256=weights_hash(None), prompt_embedding=None)
        state = EmbedOptState(np.zeros(8, np.float32), buffer, epochs_done, history)
        save_state(out, state, recipe, seed=0, mode="embedding", prompt="", parts=parts)

    resumed = []
    monkeypatch.setattr(table_cells, "embed_opt_for_task", lambda recipe, out, *, resume, **kw: resumed.append(resume))
    checkpoint(recipe.embed_opt.epochs)
    table_cells.TableRun(tmp_path).embedding("crawling")
    assert resumed == []  # complete and of the same content: reused
    for settings in ({"seed": 7}, {"profile": "paper"}):
        table_cells.TableRun(tmp_path, **settings).embedding("crawling")
        assert resumed.pop() is False, settings  # run afresh, not resumed
    checkpoint(1)
    table_cells.TableRun(tmp_path).embedding("crawling")
    assert resumed.pop() is True  # the same content, unfinished: resumed
    with h5py.File(out, "a") as fh:
        del fh.attrs["content_key"]  # a checkpoint from before keys
    table_cells.TableRun(tmp_path).embedding("crawling")
    assert resumed.pop() is False


def test_ordered_rows_get_paired_differences_in_markdown_and_csv(tmp_path):
    rng = np.random.default_rng(0)
    base = rng.normal(size=20)
    gain = {"crawling": 0.5, "landing": 0.0}  # EO ahead on crawling only

    def row(label, fn):
        return Row(label, fn, lambda task: {"label": label})

    table = TableSpec(
        "Table 1", "stand-in",
        (row("none", lambda task: list(base)),
         row("EO", lambda task: list(base + gain[task] + 0.1 * rng.normal(size=20)))),
        ("crawling", "landing"), orderings=(("EO", "none"),),
    )
    out = write_table(table, tmp_path)
    md = out["md"].read_text()
    line = next(ln for ln in md.splitlines() if ln.startswith("| EO - none |"))
    crawling, landing = line.split("|")[2:4]
    assert crawling.strip().startswith("**+0.5") and "p = " in crawling
    assert not landing.strip().startswith("**")
    rows = {r["task"]: r for r in csv.DictReader(io.StringIO(out["paired_csv"].read_text()))}
    assert rows["crawling"]["significant"] == "1" and rows["landing"]["significant"] == "0"
    assert float(rows["crawling"]["ci_low"]) > 0.4 and rows["crawling"]["n"] == "20"
    # a best-of cell (one value) pairs nothing, and says so
    single = TableSpec("Table 2", "best of", (row("particle", lambda task: [0.2]), row("DiffuseBot", lambda task: [0.3])),
                       ("crawling",), orderings=(("DiffuseBot", "particle"),))
    assert "not paired (n = 1)" in write_table(single, tmp_path / "t2")["md"].read_text()
    assert select_rows(table, ("eo",)).orderings == ()


def test_a_corrupt_cell_is_recomputed(tmp_path):
    calls = []
    write_table(spec(calls), tmp_path)
    (tmp_path / "cells" / "table_1" / "eo" / "landing.json").write_text("{not json")
    again = []
    out = write_table(spec(again), tmp_path)
    assert again == [(1.0, "landing")]
    assert "1.140 ± 0.070 (2)" in out["md"].read_text()


def test_check_says_what_a_run_would_reuse_and_compute_and_touches_nothing(tmp_path):
    write_table(spec([]), tmp_path)
    (tmp_path / "cells" / "table_1" / "eo" / "landing.json").unlink()
    before = sorted((p, p.read_bytes()) for p in tmp_path.rglob("*") if p.is_file())

    def row(label, offset, calls):
        return Row(label, lambda task: calls.append(task) or [offset], lambda task: {"offset": offset})

    calls = []
    moved = TableSpec("Table 1", "stand-in", (row("none", 0.5, calls), row("EO", 1.0, calls)), ("crawling", "landing"))
    other = TableSpec("Table 5", "stand-in", (row("EO", 1.0, calls),), ("crawling",))
    checks = table.check_table(moved, tmp_path) + table.check_table(other, tmp_path)
    assert [(c.row, c.task, c.status) for c in checks] == [
        ("none", "crawling", "stale"), ("none", "landing", "stale"),  # cached from offset 0.0
        ("EO", "crawling", "cached"), ("EO", "landing", "missing"),
        ("EO", "crawling", "shared"),  # Table 1's EO cell has Table 5's key
    ]
    assert checks[0].detail == "offset 0.0 -> 0.5" and checks[2].detail == ""
    assert calls == [] and sorted((p, p.read_bytes()) for p in tmp_path.rglob("*") if p.is_file()) == before


def test_cli_check_lists_the_cells_a_run_would_compute(run_cli, tmp_path):
    proc = run_cli("table", "--check", "--profile", "quick", "--tables", "2", "--tasks", "crawling", "--n", "2",
                   "-o", tmp_path / "t")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[-1] == f"0 of {len(lines) - 1} cells would be read from {tmp_path / 't'}, {len(lines) - 1} computed"
    assert all(line.split()[0] == "missing" and "Table 2 / " in line for line in lines[:-1]) and len(lines) > 2
    assert not (tmp_path / "t" / "cells").exists()


def test_cli_check_keys_the_cells_by_the_runs_overrides(run_cli):
    # Table 5's three committed cells: read as they are, stale under another prior.precision
    common = ("--seed", "0", "table", "--check", "--profile", "standard", "--tables", "5", "-o", REPO / "results" / "standard")
    assert run_cli(*common).stdout.splitlines()[-1].startswith("3 of 3 cells would be read")
    proc = run_cli(*common, "--set", "prior.precision=bf16")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[-1].startswith("0 of 3 cells would be read")
    assert all(line.split()[0] == "stale" and "recipe" in line for line in proc.stdout.splitlines()[:-1])
