"""Where a study's independent cases run: in turn, in local joblib processes, or on a Dask cluster."""

from __future__ import annotations

import atexit
import logging
import numbers
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pwaopt.progress import progress

__all__ = ["BACKENDS", "StudyContext", "close_dask", "dask_client", "parallel_map"]

logger = logging.getLogger(__name__)

#: Back ends of :meth:`StudyContext.map`: local joblib processes or a Dask cluster.
BACKENDS: tuple[str, ...] = ("loky", "dask")


@dataclass(frozen=True)
class StudyContext:
    """Settings of one study run.

    Attributes
    ----------
    quick : bool
        Run the small, seconds-long version (used by the tests).
    seed : int
        Base seed; a study derives every random stream from it.
    jobs : int
        Number of local processes for independent cases (``loky``), or of
        workers of the local Dask cluster (``dask`` without ``scheduler``).
    data_dir : Path or None
        Folder of the real benchmark data (``cascaded_tanks.csv``), if known.
    backend : {"loky", "dask"}, default "loky"
        Where :meth:`map` runs cases: joblib processes on this machine, or a
        Dask cluster (needs the optional ``dask[distributed]``).
    scheduler : str or None
        Address of a running Dask scheduler (``tcp://host:8786``); ``None``
        starts a local cluster of ``jobs`` single-threaded workers.
    """

    quick: bool = False
    seed: int = 0
    jobs: int = 1
    data_dir: Path | None = None
    backend: str = "loky"
    scheduler: str | None = None

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, numbers.Integral) or self.jobs < 1:
            raise ValueError(f"jobs must be an integer of at least 1, got {self.jobs!r}")

    def map(self, func: Callable[..., Any], cases: Iterable[Any], desc: str = "cases") -> list[Any]:
        """Apply ``func`` to every case, locally or on a cluster.

        With ``backend="loky"`` the cases run in ``jobs`` joblib processes
        when ``jobs > 1`` (in turn otherwise); with ``backend="dask"`` they
        are submitted to the Dask cluster of :func:`dask_client`.  Results
        come back in the order of ``cases`` and do not depend on ``jobs``
        or the back end: each case must carry its own seed.  ``func`` and
        the cases must be picklable (a module-level function, or a closure
        cloudpickle can send).  A progress bar counts finished cases on a
        terminal (:mod:`pwaopt.progress`).
        """
        cases = list(cases)
        return parallel_map(func, cases, jobs=self.jobs, backend=self.backend, scheduler=self.scheduler, desc=desc)


def parallel_map(
    func: Callable[..., Any],
    cases: Sequence[Any],
    *,
    jobs: int = 1,
    backend: str = "loky",
    scheduler: str | None = None,
    desc: str = "cases",
    on_result: Callable[[Any], None] | None = None,
) -> list[Any]:
    """``[func(c) for c in cases]``, in parallel as :meth:`StudyContext.map` describes.

    ``on_result``, if given, is called in this process with each result as soon as it is
    back (in the order of completion on Dask, of ``cases`` otherwise), so a caller can keep
    what finished even if a later case is interrupted.
    """
    cases = list(cases)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    keep = on_result or (lambda result: None)
    if backend == "dask" and cases:
        from dask.distributed import as_completed

        client = dask_client(scheduler, jobs)
        futures = client.map(func, cases, pure=False)
        position = {future.key: k for k, future in enumerate(futures)}
        done: list[Any] = [None] * len(futures)
        for future in progress(as_completed(futures), desc, total=len(futures), unit="case"):
            done[position[future.key]] = result = future.result()  # fetched once, kept in case order
            keep(result)
        return done
    if jobs <= 1 or len(cases) <= 1:
        results = (func(c) for c in cases)
    else:
        from joblib import Parallel, delayed

        results = Parallel(n_jobs=jobs, return_as="generator")(delayed(func)(c) for c in cases)
    out = []
    for result in progress(results, desc, total=len(cases), unit="case"):
        keep(result)
        out.append(result)
    return out


_DASK_CLIENTS: dict[str, Any] = {}


def dask_client(scheduler: str | None = None, n_workers: int = 1, *, timeout: float = 10.0) -> Any:
    """A ``dask.distributed.Client`` of ``scheduler``, or of a local cluster (cached).

    Parameters
    ----------
    scheduler : str or None
        Address of a running scheduler; ``None`` starts a local cluster of
        ``n_workers`` single-threaded worker processes on first use (closed
        at exit or by :func:`close_dask`).
    n_workers : int
        Workers of a local cluster.
    timeout : float, default 10
        Seconds to wait for a remote scheduler.

    Raises
    ------
    ImportError
        If ``dask[distributed]`` is not installed (install ``pwaopt[dask]``).
    OSError
        If the scheduler cannot be reached.
    """
    key = scheduler or f"local:{n_workers}"
    client = _DASK_CLIENTS.get(key)
    if client is not None and client.status == "running":
        return client
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ImportError(
            "the dask backend needs dask[distributed]: pip install 'pwaopt[dask]' (or 'dask[distributed]')"
        ) from None
    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError) as exc:
            raise OSError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    else:
        cluster = LocalCluster(n_workers=max(1, n_workers), threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    _DASK_CLIENTS[key] = client
    if len(_DASK_CLIENTS) == 1:
        atexit.register(close_dask)
    logger.info("dask: %s", client)
    return client


def close_dask() -> None:
    """Close every Dask client (and local cluster) opened by :func:`dask_client`."""
    while _DASK_CLIENTS:
        _, client = _DASK_CLIENTS.popitem()
        cluster = getattr(client, "cluster", None)
        client.close()
        if cluster is not None:
            cluster.close()
