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
    return fake


def test_a_redirected_run_logs_its_outermost_bar_at_most_every_interval(clock, capsys):
    with console.progress("Table 1", 4) as bar:
        for i in range(4):
            bar.update(description=f"Table 1: cell {i}")
            with console.progress("inner", 20) as inner:  # nested bars stay silent
                for _ in range(20):
                    clock.now += 1.0
                    inner.advance()
            bar.advance()
    lines = capsys.readouterr().err.strip().splitlines()
    # 20 s a step, so a line after every step; the elapsed time is the clock's
    assert lines == ["Table 1: cell 0: 1/4 done, 0:20 elapsed", "Table 1: cell 1: 2/4 done, 0:40 elapsed",
                     "Table 1: cell 2: 3/4 done, 1:00 elapsed", "Table 1: cell 3: 4/4 done, 1:20 elapsed"]


def test_fast_steps_are_thinned_and_the_end_is_logged(clock, capsys):
    with console.progress("sampling", 100) as bar:
        for _ in range(100):
            clock.now += 0.5
            bar.advance()
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0] == "sampling: 20/100 done, 0:10 elapsed"
    assert lines[-1] == "sampling: 100/100 done, 0:50 elapsed" and len(lines) == 5


def test_a_short_bar_and_a_quiet_run_print_nothing(clock, capsys):
    with console.progress("quick", 3) as bar:
        for _ in range(3):
            clock.now += 1.0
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
    assert capsys.readouterr().err.strip().splitlines() == ["embed-opt: 1/6 done, 0:30 elapsed"]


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
    monkeypatch.setattr(console, "LINE_INTERVAL_S", 0.0)
    _three_steps_at_no_interval()
    assert len(capfd.readouterr().err.strip().splitlines()) == 3
