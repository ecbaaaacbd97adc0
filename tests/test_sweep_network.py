"""What a sweep (and ``--html``) opens on the network: listeners on the loopback alone, and a ``--scheduler``
that is no Dask scheduler refused with one line, in bounded time."""

from __future__ import annotations

import http.server
import ipaddress
import socket
import threading
from collections.abc import Iterator
from urllib.parse import urlsplit

import psutil
import pytest

from roverarm_drake.apps.study.engine import dask_client

from .conftest import assert_one_line_error
from .test_sweep_cli import _free_port, _sweep, tiny_spec  # noqa: F401 - the fixture


def _listening(process: psutil.Process) -> list[tuple[int, str, int]]:
    """``(pid, address, port)`` of every listening socket of ``process`` and its descendants."""
    found = []
    for member in [process, *process.children(recursive=True)]:
        try:
            connections = member.net_connections(kind="inet")
        except psutil.NoSuchProcess:
            continue
        found += [(member.pid, c.laddr.ip, c.laddr.port) for c in connections if c.status == psutil.CONN_LISTEN]
    return found


def test_the_embedded_cluster_listens_on_the_loopback_alone():
    before = set(_listening(psutil.Process()))  # what other tests of this process left listening
    with dask_client(workers=1) as client:
        cluster = client.cluster
        for link in (cluster.scheduler_address, cluster.dashboard_link):
            assert urlsplit(link).hostname == "127.0.0.1", link
        workers = client.scheduler_info(n_workers=-1)["workers"]
        assert len(workers) == 1 and all(urlsplit(address).hostname == "127.0.0.1" for address in workers)
        listeners = set(_listening(psutil.Process())) - before
        assert len(listeners) >= 3, listeners  # the scheduler, its HTTP endpoint, the nanny's and worker's
        assert all(ipaddress.ip_address(address).is_loopback for _, address, _ in listeners), listeners


def test_a_quiet_meshcat_listens_on_the_loopback_alone():
    from roverarm_drake.run.visualization import start_quiet_meshcat

    meshcat = start_quiet_meshcat()  # its port is its own: no other listener of this process has it
    assert urlsplit(meshcat.web_url()).hostname in ("127.0.0.1", "localhost"), meshcat.web_url()
    mine = [address for _, address, port in _listening(psutil.Process()) if port == meshcat.port()]
    assert mine and all(ipaddress.ip_address(address).is_loopback for address in mine), mine


@pytest.fixture()
def silent_server() -> Iterator[str]:
    """A TCP server on 127.0.0.1 that accepts connections and never answers; its ``tcp://`` address."""
    server = socket.create_server(("127.0.0.1", 0))
    accepted: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        server.settimeout(0.05)
        while not stop.is_set():
            try:
                accepted.append(server.accept()[0])
            except TimeoutError:
                continue

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join()
        for connection in accepted:
            connection.close()
        server.close()


@pytest.fixture()
def http_server() -> Iterator[str]:
    """An HTTP server on 127.0.0.1 (it answers requests, and waits for one first); its ``tcp://`` address."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join()


@pytest.fixture()
def talking_server() -> Iterator[str]:
    """A TCP server on 127.0.0.1 that greets each connection with an HTTP response, unasked; its address.

    Its first 8 bytes, read as the length of a Dask message, announce exabytes.
    """
    server = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def greet() -> None:
        server.settimeout(0.05)
        while not stop.is_set():
            try:
                connection = server.accept()[0]
            except TimeoutError:
                continue
            with connection:
                connection.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")

    thread = threading.Thread(target=greet, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join()
        server.close()


@pytest.mark.parametrize("server", ["silent_server", "http_server", "talking_server"])
def test_a_scheduler_that_is_no_dask_scheduler_is_refused_with_one_line(server, request, tiny_spec, tmp_path):  # noqa: F811
    address = request.getfixturevalue(server)
    # The timeout bounds a hang (the bug was one); it asserts no duration.
    completed = _sweep(str(tiny_spec), "--out", str(tmp_path / "out"), "--scheduler", address, timeout=120)
    assert_one_line_error(completed, "--scheduler")
    assert address in completed.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("scheme", "says"), [("tls", "TLS settings"), ("ucx", "ucx:// is not supported"), ("ws", "not supported")]
)
def test_a_scheduler_of_another_scheme_is_refused_with_one_line(scheme, says, tiny_spec, tmp_path):  # noqa: F811
    address = f"{scheme}://127.0.0.1:{_free_port()}"
    completed = _sweep(str(tiny_spec), "--out", str(tmp_path / "out"), "--scheduler", address, timeout=120)
    assert_one_line_error(completed, "--scheduler")
    assert says in completed.stderr
    assert not (tmp_path / "out").exists()
