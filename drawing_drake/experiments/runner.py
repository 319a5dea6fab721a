"""One runner for independent runs: in this process, in parallel processes,
or on a Dask distributed cluster.

The paper's experiment, the calibrations and the diagnosis benchmark all
hand their independent runs to ``run_all``. A job is any picklable value,
``function`` a module-level function of one job; results come back in the
jobs' order whatever order they finish in. A progress bar shows on an
interactive terminal unless ``progress=False``.
"""

import concurrent.futures as futures
import sys

from drawing_drake.errors import InputError

#: How to install the optional cluster support.
CLUSTER_EXTRA = "pip install 'drawing-drake[cluster]'"
#: How long to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = "10s"


def check_parallel(jobs: int, scheduler: str | None) -> None:
    """Refuse a nonsensical ``jobs`` or a ``scheduler`` given with jobs."""
    if not (isinstance(jobs, int) and 1 <= jobs <= 64):
        raise InputError(f"--jobs {jobs!r}: must be an integer in [1, 64].")
    if scheduler is not None:
        if jobs != 1:
            raise InputError(
                f"--jobs {jobs} with --scheduler {scheduler}: the cluster "
                "decides how many run at once; give one or the other."
            )
        if not scheduler.strip():
            raise InputError(
                "--scheduler '': give the Dask scheduler's address, e.g. "
                "tcp://10.0.0.5:8786."
            )


def run_all(
    function,
    work,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    description: str = "runs",
) -> list:
    """``[function(job) for job in work]``, run as configured.

    Args:
      jobs: parallel processes on this machine (1: in this process).
      scheduler: a Dask distributed scheduler's address (``tcp://...``);
        needs the ``cluster`` extra.
      description: what the progress bar counts.
    """
    work = list(work)
    check_parallel(jobs, scheduler)
    bar = _progress_bar(len(work), description, progress)
    try:
        if scheduler is not None:
            return _on_cluster(function, work, scheduler, bar)
        if jobs == 1 or len(work) <= 1:
            results = []
            for job in work:
                results.append(function(job))
                bar.update()
            return results
        workers = min(jobs, len(work))
        with futures.ProcessPoolExecutor(max_workers=workers) as pool:
            pending = {
                pool.submit(function, job): k for k, job in enumerate(work)
            }
            results = [None] * len(work)
            for done in futures.as_completed(pending):
                results[pending[done]] = done.result()
                bar.update()
            return results
    finally:
        bar.close()


def _on_cluster(function, work, scheduler, bar) -> list:
    try:
        import distributed
    except ImportError:
        raise InputError(
            f"--scheduler {scheduler}: Dask distributed is not installed; "
            f"{CLUSTER_EXTRA}."
        ) from None
    try:
        client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as error:
        raise InputError(
            f"--scheduler {scheduler}: no Dask scheduler answers there "
            f"({error}); start one with `dask scheduler` and workers with "
            "`dask worker ADDRESS` on machines that have drawing-drake."
        ) from None
    with client:
        # pure=False: equal jobs are still separate runs.
        pending = client.map(function, work, pure=False)
        for _ in distributed.as_completed(pending):
            bar.update()
        return client.gather(pending)


class _NoBar:
    def update(self, n=1):
        pass

    def close(self):
        pass


def _progress_bar(total: int, description: str, progress: bool):
    if not (progress and total > 1 and sys.stderr.isatty()):
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=description, unit="run", leave=False)
