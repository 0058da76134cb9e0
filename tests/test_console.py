"""Progress of a run whose stderr is redirected (a log file): plain lines from the outermost bar."""

import pytest

from diffusebot_cli import console


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock(monkeypatch):
    fake = Clock()
    monkeypatch.setattr(console.time, "monotonic", fake)
    # an in-process CLI test run with --quiet leaves the process quiet
    monkeypatch.setitem(console._state, "quiet", False)
    return fake


def test_a_redirected_run_logs_its_open_bars_at_most_every_interval(clock, capsys):
    with console.progress("Table 1", 3) as bar:
        for i in range(3):
            bar.update(description=f"Table 1: cell {i}")
            with console.progress("scoring", 20) as inner:
                for _ in range(20):
                    clock.now += 2.0
                    inner.advance()
            bar.advance()
    lines = capsys.readouterr().err.strip().splitlines()
    # one line every 30 s of the run's clock, naming the open bars outermost first; the last at the end
    assert lines == ["Table 1: cell 0 0/3 > scoring 15/20, 0:30 elapsed",
                     "Table 1: cell 1 1/3 > scoring 10/20, 1:00 elapsed",
                     "Table 1: cell 2 2/3 > scoring 5/20, 1:30 elapsed",
                     "Table 1: cell 2 2/3 > scoring 20/20, 2:00 elapsed",
                     "Table 1: cell 2 3/3, 2:00 elapsed"]


def test_a_bar_without_a_total_and_a_changed_total(clock, capsys):
    with console.progress("lattice", None) as bar:
        clock.now += 31.0
        bar.advance()
        bar.update(description="lattice: 12 beams", total=5)
        clock.now += 31.0
        bar.advance()
    assert capsys.readouterr().err.strip().splitlines() == ["lattice 1, 0:31 elapsed",
                                                            "lattice: 12 beams 2/5, 1:02 elapsed"]


def test_a_short_run_and_a_quiet_run_print_nothing(clock, capsys):
    with console.progress("quick", 3) as bar:
        for _ in range(3):
            clock.now += 5.0
            bar.advance()
    console.set_quiet(True)
    try:
        with console.progress("quiet", 2) as bar:
            clock.now += 60.0
            bar.advance()
    finally:
        console.set_quiet(False)
    assert capsys.readouterr().err == ""


def test_a_bar_left_by_an_error_prints_no_last_line(clock, capsys):
    with pytest.raises(RuntimeError):
        with console.progress("embed-opt", 6) as bar:
            clock.now += 30.0
            bar.advance()
            clock.now += 5.0
            bar.advance()
            raise RuntimeError("bad input")
    assert capsys.readouterr().err.strip().splitlines() == ["embed-opt 1/6, 0:30 elapsed"]


def _three_steps_at_no_interval() -> None:
    console.LINE_INTERVAL_S = 0.0
    with console.progress("worker", 3) as bar:
        for _ in range(3):
            bar.advance()


def test_lines_come_from_the_main_process_only(monkeypatch, capfd):
    """A worker's bars (a design loop's fanned-out samples) stay silent; the same bar in the main
    process logs every step at interval 0."""
    import multiprocessing

    child = multiprocessing.get_context("spawn").Process(target=_three_steps_at_no_interval)
    child.start()
    child.join(60)
    assert child.exitcode == 0 and capfd.readouterr().err == ""
    monkeypatch.setitem(console._state, "quiet", False)
    monkeypatch.setattr(console, "LINE_INTERVAL_S", 0.0)
    _three_steps_at_no_interval()
    assert len(capfd.readouterr().err.strip().splitlines()) == 3
