"""Sweeps on a Dask distributed cluster, through its ``concurrent.futures`` executor.

``dask.distributed`` is imported only here and only when a scheduler address is given, so the
cluster extra (``pip install -e '.[cluster]'``) stays optional.  The workers only compute: each
returns its :class:`comparison.store.RunRecord` to the submitting process, which writes the
store (:func:`comparison.sweep.run_sweep`), so the store needs to be reachable from the
submitting machine only.  The workers need this package installed at the same version.
"""

from __future__ import annotations

import contextlib
import socket
from concurrent.futures import Executor
from typing import Iterator

from comparison.errors import ClusterError

CONNECT_TIMEOUT_S = 10.0
"""How long to wait for the scheduler before giving up [s]: long enough for a busy scheduler on
a loaded login node, short enough that a typo in the address fails fast."""

INSTALL_HINT = "install the cluster extra: pip install -e '.[cluster]'"

NETWORK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
"""Address schemes of a scheduler in another process (``inproc://`` is in-process only)."""


def _check_address(address: str) -> tuple[str, int]:
    """(host, port) of a network scheduler address, or ClusterError for one Dask cannot parse
    or cannot reach over a network (``inproc://``), before a Client exists."""
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, location = parse_address(address)
        if scheme not in NETWORK_SCHEMES:
            # inproc:// lives in another process's memory; anything else is no cluster.
            raise ValueError(f"scheme {scheme!r} is not one of {', '.join(NETWORK_SCHEMES)}")
        host, port = parse_host_port(location)
        if not host or any(c.isspace() for c in host) or not 0 < int(port) < 65536:
            raise ValueError(f"host {host!r} or port {port!r} out of range")
    except (ValueError, TypeError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ClusterError(f"--scheduler {address!r}: malformed address ({reason}); must be "
                            "like tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786") from None
    return host, int(port)


def _check_listening(address: str, host: str, port: int, timeout: float) -> None:
    """Raise ClusterError at once if nothing listens at host:port (a refused connection), so
    a closed port fails in milliseconds, not after Dask's connect timeout of retries."""
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except ConnectionRefusedError:
        raise ClusterError(f"--scheduler {address!r}: nothing listens there (connection "
                            "refused); start the scheduler or check the port") from None
    except OSError:
        pass   # unreachable, unresolvable or slow: Dask's own connect says so within timeout


def _quiet_client(Client):
    """Dask's Client whose destructor never waits or prints: a Client whose constructor failed
    is left half-built, and its ``__del__`` would wait 20 s for an event loop that never
    started and print a traceback after the one-line error."""

    class QuietClient(Client):
        def __del__(self):
            with contextlib.suppress(Exception):
                self.close(timeout=1)

    return QuietClient


@contextlib.contextmanager
def dask_executor(address: str, *, connect_timeout_s: float | None = None) -> Iterator[Executor]:
    """Connect to a Dask scheduler and yield its executor; close the connection afterwards.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``tcp://10.0.0.5:8786``.
    connect_timeout_s : float, optional
        Connection timeout [s]; default :data:`CONNECT_TIMEOUT_S`.

    Yields
    ------
    concurrent.futures.Executor
        ``Client.get_executor(pure=False)``: every submission runs (Dask must not hand back a
        result it still holds from an earlier identical submission, e.g. an error record the
        user wants retried).

    Raises
    ------
    ClusterError
        If dask.distributed is not installed, the address is malformed or the scheduler cannot
        be reached in time (one line each: the CLI prints it and exits 2).
    """
    timeout = CONNECT_TIMEOUT_S if connect_timeout_s is None else connect_timeout_s
    try:
        from distributed import Client
    except ImportError:
        raise ClusterError(f"--scheduler {address!r}: dask.distributed is not installed; "
                            f"{INSTALL_HINT}") from None
    host, port = _check_address(address)
    _check_listening(address, host, port, timeout)
    try:
        client = _quiet_client(Client)(address, timeout=timeout, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 - see below
        # Anything: besides OSError/TimeoutError/ValueError, a server that is not a Dask
        # scheduler answers the handshake with bytes Dask misreads (seen: a MemoryError from a
        # garbage frame length).  Dask's texts run over several lines; the CLI promises one.
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ClusterError(f"--scheduler {address!r}: cannot connect within {timeout:g} s "
                            f"({reason})") from None
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()
