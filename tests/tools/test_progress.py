"""The progress display: plain periodic lines off a terminal, a bar on one, both ending at 100 %."""
import io

from tools.analysis.progress import Progress


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_plain_lines_every_period_with_simulated_time_speed_and_eta():
    out, clock = io.StringIO(), Clock()
    p = Progress("adcs sim mission", stream=out, tty=False, period_s=10.0, clock=clock)
    p(0, 1000)
    clock.t += 5.0
    p(200, 1000)                                   # within the period: nothing yet
    assert out.getvalue() == ""
    clock.t += 5.0
    p(400, 1000)                                   # 2 s simulated in 10 s: 0.2x, 15 s to go
    line = out.getvalue().strip()
    assert line == ("adcs sim mission:  40.0 %, 2 / 5 s simulated, elapsed 0:10, 0.2x real time, ETA 0:15")
    clock.t += 20.0
    p.close(complete=True)
    last = out.getvalue().strip().splitlines()[-1]
    assert last == "adcs sim mission: 100.0 %, 5 s simulated in 0:30, 0.167x real time"


def test_a_run_that_stops_early_says_where_not_100():
    out, clock = io.StringIO(), Clock()
    p = Progress("run", stream=out, tty=False, clock=clock)
    p(6000, 20000)                                 # 5 ms ticks (bus/contract.py)
    p.close(complete=False)
    assert out.getvalue().strip() == "run: stopped at 30.0 %, 30 s simulated"
    p(10000, 20000)                                # closed: no more output
    assert out.getvalue().count("\n") == 1


def test_the_terminal_bar_ends_at_100_percent_with_eta_and_speed():
    out, clock = io.StringIO(), Clock()
    p = Progress("sim", stream=out, tty=True, clock=clock)
    p(0, 2000)
    clock.t += 1.0
    p(1000, 2000)
    assert "ETA" in out.getvalue() and "5x real time" in out.getvalue()
    clock.t += 1.0
    p.close()
    final = out.getvalue().replace("\r", "\n").strip().splitlines()[-1]
    assert "100.0%" in final and "10/10 s sim " in final and final.endswith("]")


def test_the_clock_starts_with_the_run_loop_and_ends_on_the_runners_wall_time():
    """Set-up before the first call is not the run's time; the last line gives the runner's own
    measure of the loop, the figure `adcs sim`'s final line prints too."""
    out, clock = io.StringIO(), Clock()
    p = Progress("adcs sim mission", stream=out, tty=False, clock=clock)
    clock.t += 30.0                                # building the plant
    p(0, 2000)
    clock.t += 9.0
    p.close(complete=True, wall_s=8.0)             # the loop's own wall time
    assert out.getvalue().strip() == "adcs sim mission: 100.0 %, 10 s simulated in 0:08, 1.25x real time"


def test_clock_text_is_minutes_then_hours_rounded_to_the_second():
    from tools.analysis.progress import clock_text
    assert [clock_text(s) for s in (-3.0, 0.4, 59.6, 61.0, 3599.4, 3600.0, 36125.0)] == \
        ["0:00", "0:00", "1:00", "1:01", "59:59", "1:00:00", "10:02:05"]
