"""Sweeps on a Dask cluster: ``undulate.dask.sweep(spec, client=None, partitions=None)``.

The runs are split into ``partitions`` tasks by the same numbering as ``undulate sweep --shard
K/N`` (task K runs runs K-1, K-1+N, K-1+2N, ...). Each task runs its shard in a worker through
the binding (one Rust thread per Dask thread) and returns the shard's Parquet bytes; the client
joins them with the runner's own merge, as ``undulate sweep merge`` does, so the result is row for
row and column for column the table of ``undulate sweep`` for the same spec (sorted by ``run``).

A task is a pure function of the spec and its shard, so Dask's own recovery applies: a worker
that dies costs only the tasks it held, which the scheduler runs again elsewhere. The spec and
the installed package are the only inputs the workers need (see docs/python.md).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import uuid
from typing import Any, List, Optional

from . import SpecLike, _read_table, _spec_source, _undulate

__all__ = ["sweep", "run_shard"]


def run_shard(text: str, origin: str, folder: Optional[str], k: int, n: int) -> bytes:
    """Runs shard ``k`` of ``n`` (1-based) of a spec in this process, one Rust thread, and
    returns its results as Parquet bytes. This is the function each Dask task calls."""
    tmp = tempfile.mkdtemp(prefix=f"undulate-shard-{k}-of-{n}-")
    try:
        path = os.path.join(tmp, "shard.parquet")
        _undulate._sweep(text, origin, path, dir=folder, shard=(k, n), progress=False, threads=1)
        with open(path, "rb") as f:
            return f.read()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _shard_frame(text: str, origin: str, folder: Optional[str], k: int, n: int):
    import io

    import pandas as pd

    return pd.read_parquet(io.BytesIO(run_shard(text, origin, folder, k, n)))


def _default_partitions(client: Any, total: int) -> int:
    try:
        threads = sum(client.nthreads().values())
    except Exception:  # a client without workers yet
        threads = os.cpu_count() or 1
    # A few tasks per thread, so that a lost worker or a slow task costs little, and at most
    # one per run.
    return max(1, min(total, 4 * max(1, threads)))


def sweep(
    spec: SpecLike,
    client: Any = None,
    partitions: Optional[int] = None,
    lazy: bool = False,
):
    """Runs a sweep on a Dask cluster and returns its rows.

    ``spec`` is a spec file path, TOML text or a dict, as for :func:`undulate.sweep`. ``client``
    is a ``distributed.Client`` (default: the current one, ``distributed.get_client()``).
    ``partitions`` is the number of tasks (default: four per worker thread, at most one per
    run). Returns a pandas DataFrame equal to ``undulate.sweep(spec)`` (and to the Parquet of
    ``undulate sweep``), sorted by ``run``; with ``lazy=True`` a dask DataFrame with one
    partition per shard instead, whose rows are those of the shards (sort by ``run`` after
    computing to get the command line's order; columns a shard lacks, e.g. ``error`` when none
    of its runs failed, are missing from that partition's frame).
    Raises :class:`undulate.SweepError` for a bad spec before anything is submitted.
    """
    import distributed

    text, origin, folder = _spec_source(spec)
    if folder is not None:
        folder = os.path.abspath(folder)
    total, _ = _undulate._spec_info(text, origin, folder)
    if client is None:
        client = distributed.get_client()
    n = partitions if partitions is not None else _default_partitions(client, total)
    if not (isinstance(n, int) and n >= 1):
        raise ValueError(f"partitions {partitions!r}: must be a positive integer")
    n = min(n, max(1, total))
    tag = uuid.uuid4().hex[:12]
    keys = [f"undulate-shard-{k}-of-{n}-{tag}" for k in range(1, n + 1)]
    if lazy:
        import dask
        import dask.dataframe as dd

        parts = [
            dask.delayed(_shard_frame, pure=True)(text, origin, folder, k, n, dask_key_name=key)
            for k, key in zip(range(1, n + 1), keys)
        ]
        return dd.from_delayed(parts, verify_meta=False)
    futures = [
        client.submit(run_shard, text, origin, folder, k, n, key=key, pure=False, retries=2)
        for k, key in zip(range(1, n + 1), keys)
    ]
    blobs: List[bytes] = client.gather(futures)
    tmp = tempfile.mkdtemp(prefix="undulate-dask-")
    try:
        inputs = []
        for k, blob in enumerate(blobs, start=1):
            p = os.path.join(tmp, f"shard-{k}.parquet")
            with open(p, "wb") as f:
                f.write(blob)
            inputs.append(p)
        out = os.path.join(tmp, "results.parquet")
        _undulate._merge(inputs, out)
        return _read_table(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
