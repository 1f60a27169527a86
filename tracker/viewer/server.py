"""The Meshcat server's lifetime: our own child process on 127.0.0.1 (:mod:`._loopback_server`),
started with its URLs read from its output, ended at exit, on SIGTERM, and by itself if this
process dies. The scene (:mod:`.view`) draws; this module only starts and stops.
"""

from __future__ import annotations

import atexit
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path as FilePath
from types import FrameType

from ..exceptions import ViewerError

_SERVERS: list[subprocess.Popen] = []
_SERVER_SCRIPT = FilePath(__file__).with_name("_loopback_server.py")
SERVER_START_TIMEOUT = 60.0  # [s] for the server to print its URLs


def stop_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=3)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    if proc in _SERVERS:
        _SERVERS.remove(proc)


def _stop_all_servers() -> None:
    for proc in list(_SERVERS):
        stop_server(proc)


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    """End the servers, then die of SIGTERM as if it had not been caught."""
    _stop_all_servers()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.kill(os.getpid(), signal.SIGTERM)


def _install_cleanup() -> None:
    atexit.register(_stop_all_servers)  # normal exit, sys.exit, KeyboardInterrupt (SIGINT)
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGTERM) in (
        signal.SIG_DFL,
        None,
    ):
        signal.signal(signal.SIGTERM, _on_sigterm)


def start_server() -> tuple[subprocess.Popen, str, str]:
    """Start meshcat's server on 127.0.0.1 (web and zmq) as a child process; returns it with its
    zmq and web URLs. It is ended at exit, on SIGTERM, and by itself if this process dies."""
    proc = subprocess.Popen(
        [sys.executable, "-u", str(_SERVER_SCRIPT), str(os.getpid())],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )  # a Ctrl-C reaches us, and we end it
    _SERVERS.append(proc)
    _install_cleanup()
    urls: dict[str, str] = {}

    def read_urls() -> None:
        for raw in proc.stdout or ():  # a pipe (stdout=PIPE above): never None
            key, _, value = raw.decode("utf-8", "replace").strip().partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
            if len(urls) == 2:
                return

    reader = threading.Thread(target=read_urls, daemon=True)
    reader.start()
    reader.join(SERVER_START_TIMEOUT)
    if len(urls) != 2:
        stop_server(proc)
        raise ViewerError(
            f"the Meshcat server did not start within {SERVER_START_TIMEOUT:g} s "
            f"(exit code {proc.poll()}); try `python -m meshcat.servers.zmqserver` to see why"
        )
    return proc, urls["zmq_url"], urls["web_url"]
