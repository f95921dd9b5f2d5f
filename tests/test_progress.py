"""The time-left estimate of the progress bars, on a synthetic clock."""

from __future__ import annotations

import pytest

from rrrvib.progress import RemainingTime, format_remaining


def _run(unit_s, first_s, total, **kw):
    """Feed a job of ``total`` units (the first taking ``first_s``, the others ``unit_s``)
    to the estimator; return (done, estimate, true time left) after each unit."""
    now = [0.0]
    eta = RemainingTime(clock=lambda: now[0], **kw)
    assert eta.update(0, total) is None
    out = []
    for done in range(1, total + 1):
        now[0] += first_s if done == 1 else unit_s
        out.append((done, eta.update(done, total), (total - done) * unit_s))
    return out


def test_first_unit_with_warm_up_does_not_inflate_the_estimate():
    """A 50 s job whose first of 16 units also compiles for 20 s: every estimate given is the
    true time left (the old rate over the first unit said 3.6x too much), and none is given
    before 10 % of the work after the first unit and 2 s have been measured."""
    steps = _run(unit_s=2.0, first_s=22.0, total=16)
    shown = [(d, e, true) for d, e, true in steps if e is not None]
    assert [d for d, e, _ in steps if e is None] == [1, 2]   # 1 unit = 6 % < 10 %
    for _, est, true in shown:
        assert est == pytest.approx(true, rel=1e-12)
    naive_first = 22.0 * 15  # the old first estimate: the first unit's time per unit
    assert naive_first / steps[2][2] > 10


def test_estimate_follows_a_rate_change_within_its_measured_bounds():
    """Units slowing from 1 s to 3 s: the estimate is the measured mean rate times the units
    left, so it lies between the two rates' predictions."""
    now = [0.0]
    eta = RemainingTime(clock=lambda: now[0], min_fraction=0.0, min_elapsed_s=0.0)
    eta.update(0, 20)
    for done in range(1, 21):
        now[0] += 1.0 if done <= 10 else 3.0
        est = eta.update(done, 20)
        if done >= 12 and done < 20:
            left = 20 - done
            assert 1.0 * left < est < 3.0 * left
    assert est == 0.0


def test_no_estimate_until_enough_time():
    steps = _run(unit_s=0.125, first_s=0.125, total=100, min_fraction=0.0, min_elapsed_s=2.0)
    first = next(d for d, e, _ in steps if e is not None)
    assert first == 17  # 16 units of 0.125 s after the first = 2 s


@pytest.mark.parametrize("seconds, text", [(None, "ETA --:--"), (0.4, "ETA 0:00"),
                                           (65.0, "ETA 1:05"), (3725.0, "ETA 1:02:05")])
def test_format_remaining(seconds, text):
    assert format_remaining(seconds) == text


def test_cli_bar_shows_the_measured_estimate(monkeypatch):
    """The CLI's bar on a terminal: no estimate while the first unit (with its warm-up) is all
    that was measured, then the measured one, never the rate over the warm-up."""
    import io
    import time

    from rrrvib import cli

    class Tty(io.StringIO):
        def isatty(self):
            return True

    now = [1000.0]
    monkeypatch.setattr(time, "monotonic", lambda: now[0])
    err = Tty()
    monkeypatch.setattr(cli.sys, "stderr", err)
    update = cli._progress("excite")
    update(0, 8)
    now[0] += 36.0   # first of 8 batches, compiling included
    update(1, 8)
    assert "ETA --:--" in err.getvalue().rsplit("\r", 1)[-1]
    for done in range(2, 5):
        now[0] += 2.0
        update(done, 8)
    assert "ETA 0:08" in err.getvalue().rsplit("\r", 1)[-1]   # 4 batches x 2 s left
