"""The ensemble's members on dask: the scheduler address checked before connecting, a local
cluster or a remote scheduler, the members submitted and stored as they finish. Called by
:func:`nonaffine.pipeline.ensemble.run_ensemble_plan` (``--workers``, ``--scheduler``).
"""

from __future__ import annotations

import os

from ..errors import InputError

_SCHEDULER_PROTOCOLS = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def check_scheduler_address(address: str) -> None:
    """Refuse a dask scheduler address that is not ``[PROTOCOL://]HOST:PORT`` (before connecting)."""
    import re

    if address.startswith("inproc://") and len(address) > len("inproc://"):
        return  # in-process address (ip/pid/n): not host:port
    m = re.fullmatch(r"(?:([a-z]+)://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})", address.strip())
    if m is None:
        raise InputError(
            f"--scheduler: {address!r} is not a dask scheduler address ([tcp://]HOST:PORT, such as tcp://10.0.0.5:8786)"
        )
    if m.group(1) and m.group(1) not in _SCHEDULER_PROTOCOLS:
        raise InputError(
            f"--scheduler: unknown protocol {m.group(1)!r} in {address!r} (known: {', '.join(_SCHEDULER_PROTOCOLS)})"
        )
    if not 1 <= int(m.group(3)) <= 65535:
        raise InputError(f"--scheduler: port {m.group(3)} of {address!r} is outside 1..65535")


def need_dask() -> None:
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        raise InputError("dask is not installed: pip install 'nonaffine[dask]' (or run with --serial)") from None


def _client(scheduler, workers):
    import logging

    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot connect to the dask scheduler at {scheduler!r}: {exc}") from None
    n = workers or os.cpu_count() or 1
    # no dashboard, HTTP on a free port: other users of the machine may hold 8787
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        scheduler_kwargs={"dashboard": False},
        silence_logs=logging.ERROR,
    )
    return Client(cluster), cluster


def run_dask(compute, request, todo, store, scheduler, workers, say):
    """``compute(request, mp)`` of every member plan ``mp`` in ``todo`` on dask workers (the
    scheduler at ``scheduler``, else a local cluster of ``workers`` processes), each result handed
    to ``store`` as it arrives."""
    from dask.distributed import as_completed

    client, cluster = _client(scheduler, workers)
    try:
        say(f"dask: {len(client.scheduler_info()['workers'])} workers at {client.scheduler.address}")
        request_f = client.scatter(request, broadcast=True)
        futures = [
            client.submit(
                compute,
                request_f,
                mp,
                key=f"nonaffine-member-{mp.member.key}-{mp.fingerprint[:12]}",
                pure=False,
            )
            for mp in todo
        ]
        for fut in as_completed(futures):
            store(fut.result())
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
