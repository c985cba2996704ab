"""Shared helpers of the simulator tests."""

import contextlib
import signal

import pytest


class HangGuard(Exception):
    """Raised by :func:`hang_guard` when the guarded block runs past its limit (a hang, not a slow run)."""


@contextlib.contextmanager
def _hang_guard(seconds: float):
    def expire(signum, frame):
        raise HangGuard(f"still running after {seconds:g} s: the call hangs")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture
def hang_guard():
    """``with hang_guard(s):`` stops a call that hangs (SIGALRM), so a regression cannot stall CI.

    The limit is generous (a hang, not a slow run); no test asserts a duration.
    """
    return _hang_guard
