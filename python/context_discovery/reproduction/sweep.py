"""Independent runs of an experiment (seeds x configurations x worlds)
through joblib: serially, on the local cores, or on a Dask cluster.

``n_jobs=1`` (the default everywhere) runs the tasks one after the other
in this process, as a plain loop would; ``n_jobs=2`` or ``-1`` (all cores)
runs them in worker processes (joblib's default backend). The results come
back in the order of the tasks, whatever ``n_jobs`` or backend, and each
run is the same computation with the same seeds, so a sweep gives the same
numbers however it runs. A user with a Dask cluster selects joblib's
``"dask"`` backend around the call (``pip install
"context-discovery[dask]"``)::

    from dask.distributed import Client
    import joblib

    client = Client("tcp://scheduler:8786")        # or Client() for a local cluster
    with joblib.parallel_config(backend="dask"):
        result = cd.experiments.rooms(n_jobs=-1)

Each task and its arguments are pickled to the workers and each result
(fitted models included) back; the package's tasks and default factories
are module-level functions and classes, which pickle under any backend
(joblib's and Dask's cloudpickle also take lambdas; the standard pickle
does not).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

import joblib

from ..validation import check_n_jobs

__all__ = ["sweep"]

T = TypeVar("T")


def sweep(function: Callable[..., T], tasks: Iterable[tuple[Any, ...]],
          n_jobs: int = 1) -> Iterator[T]:
    """``function(*task)`` for each task, yielded in the order of ``tasks``
    as each becomes available.

    Parameters
    ----------
    function : callable
        A module-level function (it is pickled to the workers when
        ``n_jobs != 1``).
    tasks : iterable of tuple
        The positional arguments of each call.
    n_jobs : int, default 1
        1: in this process, one call after the other; ``k > 1``: ``k``
        workers of the active joblib backend; -1: as many as cores (or, on
        a Dask cluster, as the cluster's workers take).

    Yields
    ------
    object
        Each call's result, in task order.
    """
    n_jobs = check_n_jobs(n_jobs)
    if n_jobs == 1:
        # a plain loop: no pickling, the same objects as a direct call
        return (function(*task) for task in tasks)
    parallel = joblib.Parallel(n_jobs=n_jobs, return_as="generator")
    return iter(parallel(joblib.delayed(function)(*task) for task in tasks))
