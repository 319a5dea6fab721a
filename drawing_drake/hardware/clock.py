"""Keeping a period on a thread: sleep to a deadline, not for a delay."""

import time


def every(period: float, step, running) -> None:
    """Call ``step()`` every ``period`` seconds while ``running()``.

    Deadlines advance by ``period`` from the first call, so a late step is
    not carried into the next; after a step overruns a whole period the
    deadlines restart from now. ``step`` may return True to restart them
    (after a long pause of its own).
    """
    deadline = time.perf_counter()
    while running():
        if step():
            deadline = time.perf_counter()
        deadline += period
        delay = deadline - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        else:
            deadline = time.perf_counter()
