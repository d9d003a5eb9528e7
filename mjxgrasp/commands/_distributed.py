"""Joining the processes of `mjxgrasp evaluate --distributed`, or failing within a timeout.

`jax.distributed.initialize` waits for every process to register, and when one never comes it
aborts the whole program after `initialization_timeout` (SIGABRT, a C++ stack trace) without
saying which one is missing. So the processes first meet in a rendezvous of their own, on the
coordinator's port before JAX's service binds it:

- process 0 listens on the port of JAX_COORDINATOR_ADDRESS; every other process connects
  (retrying until the timeout) and sends its process id;
- when all have come, process 0 answers each "go", waits until each has hung up (so the port is
  free again for JAX's service), and all call `jax.distributed.initialize`;
- when the timeout passes first, process 0 raises InputError naming the missing process ids and
  tells the waiting ones, which raise the same line; a process that cannot reach process 0 says
  so. `mjxgrasp.cli` prints the line and exits with status 2.

Without a coordinator address in the environment (JAX's own cluster detection: SLURM, Open
MPI, ...) there is no port to meet on: a watchdog thread prints one line and exits with status
2 when `jax.distributed.initialize` has not returned within the timeout, before JAX's abort.
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time

from mjxgrasp.errors import InputError

GO, MISSING = b"go\n", b"missing "


def _address(coordinator: str) -> tuple[str, int]:
    host, sep, port = coordinator.rpartition(":")
    if not sep or not port.isdigit():
        raise InputError(f"--distributed: JAX_COORDINATOR_ADDRESS must be host:port, got "
                         f"{coordinator!r}")
    return host.strip("[]") or "127.0.0.1", int(port)


def _missing_line(missing: list[int], n: int, timeout: float) -> str:
    who = ("process " if len(missing) == 1 else "processes ") + ", ".join(map(str, missing))
    return (f"--distributed: {who} of 0..{n - 1} did not join within {timeout:g} s "
            f"(--join-timeout; {n - len(missing)} of {n} joined)")


def rendezvous(coordinator: str, n: int, rank: int, timeout: float) -> None:
    """Meet the other `n - 1` processes at `coordinator` (host:port) within `timeout` seconds
    (module docstring). Raises InputError naming the processes that did not join."""
    if n == 1:
        return
    host, port = _address(coordinator)
    deadline = time.monotonic() + timeout
    if rank == 0:
        _host(port, n, timeout, deadline)
    else:
        _join(host, port, n, rank, timeout, deadline)


def _host(port: int, n: int, timeout: float, deadline: float) -> None:
    family = socket.AF_INET6 if socket.has_dualstack_ipv6() else socket.AF_INET
    try:
        server = socket.create_server(("", port), family=family, reuse_port=False,
                                      dualstack_ipv6=family == socket.AF_INET6)
    except OSError as e:
        raise InputError(f"--distributed: process 0 cannot listen on port {port} of "
                         f"JAX_COORDINATOR_ADDRESS ({e.strerror or e})") from None
    joined: dict[int, socket.socket] = {}
    try:
        while len(joined) < n - 1 and (left := deadline - time.monotonic()) > 0:
            server.settimeout(left)
            try:
                conn, _ = server.accept()
            except TimeoutError:
                break
            conn.settimeout(max(1.0, deadline - time.monotonic()))
            try:
                k = int(conn.recv(64).decode().strip())
            except (OSError, ValueError):
                conn.close()
                continue
            if not 0 < k < n or k in joined:
                conn.sendall(f"error process id {k} is not 1..{n - 1} or came twice\n".encode())
                conn.close()
                continue
            joined[k] = conn
        missing = [k for k in range(1, n) if k not in joined]
        for conn in joined.values():
            conn.sendall(GO if not missing else
                         MISSING + ",".join(map(str, missing)).encode() + b"\n")
        for conn in joined.values():  # they hang up first: the port is free for JAX at once
            conn.settimeout(10.0)
            try:
                conn.recv(1)
            except OSError:
                pass
    finally:
        for conn in joined.values():
            conn.close()
        server.close()
    if missing:
        raise InputError(_missing_line(missing, n, timeout))


def _join(host: str, port: int, n: int, rank: int, timeout: float, deadline: float) -> None:
    while True:
        try:
            conn = socket.create_connection((host, port),
                                            timeout=max(0.1, deadline - time.monotonic()))
            break
        except OSError:
            if time.monotonic() >= deadline:
                raise InputError(f"--distributed: process {rank} of {n}: process 0 (the "
                                 f"coordinator, {host}:{port}) did not answer within "
                                 f"{timeout:g} s (--join-timeout)") from None
            time.sleep(0.2)
    with conn:
        conn.sendall(f"{rank}\n".encode())
        # process 0 answers by its own deadline, at most `timeout` after this connection
        conn.settimeout(timeout + 10.0)
        try:
            reply = conn.recv(256)
        except OSError:
            reply = b""
    if reply == GO:
        return
    if reply.startswith(MISSING):
        missing = [int(k) for k in reply[len(MISSING):].decode().split(",")]
        raise InputError(_missing_line(missing, n, timeout))
    text = reply.decode(errors="replace").strip() or "no answer"
    raise InputError(f"--distributed: process {rank} of {n}: process 0 refused the join ({text})")


def watchdog(timeout: float, what: str) -> threading.Event:
    """Print one line and exit with status 2 unless the returned event is set within
    `timeout` seconds (for waits that JAX would end with an abort instead)."""
    done = threading.Event()

    def watch():
        if not done.wait(timeout):
            print(f"mjxgrasp evaluate: error: --distributed: {what} within {timeout:g} s "
                  "(--join-timeout)", file=sys.stderr, flush=True)
            os._exit(2)

    threading.Thread(target=watch, daemon=True).start()
    return done
