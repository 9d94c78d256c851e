"""Hold points (analysis/hold.py): off without ANALYSIS_HOLD_DIR; with it, a job waits at its
point, says so, and goes on only when released (the point's own release or every point's)."""

from __future__ import annotations

import os
import threading

from analysis.hold import HOLD_ENV, held, hold_point, release, wait_for, wait_held


def test_without_the_variable_a_hold_point_returns_at_once(monkeypatch, tmp_path):
    monkeypatch.delenv(HOLD_ENV, raising=False)
    hold_point("notebook", "x")  # would wait forever if it held
    monkeypatch.setenv(HOLD_ENV, "")
    hold_point("notebook", "x")
    assert not list(tmp_path.iterdir())


def _hold_in_thread(name, key):
    th = threading.Thread(target=hold_point, args=(name, key), daemon=True)
    th.start()
    return th


def test_a_held_point_waits_until_released(monkeypatch, tmp_path):
    monkeypatch.setenv(HOLD_ENV, str(tmp_path))
    a, b = _hold_in_thread("cell", 0), _hold_in_thread("cell", 1)
    points = wait_held(tmp_path, lambda h: len(h) == 2, "two points")
    assert points == {"cell-0": os.getpid(), "cell-1": os.getpid()}
    assert a.is_alive() and b.is_alive()
    release(tmp_path, "cell", 0)
    wait_for(lambda: not a.is_alive(), "cell 0 going on")
    assert b.is_alive() and held(tmp_path) == {"cell-1": os.getpid()}
    release(tmp_path)  # every point, now and later
    wait_for(lambda: not b.is_alive(), "cell 1 going on")
    assert held(tmp_path) == {}
    hold_point("cell", 2)  # released before it arrives: goes straight on
