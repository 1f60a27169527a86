"""The live viewer: its server listens on 127.0.0.1 only, and ends with the viewer on SIGINT,
SIGTERM and even SIGKILL (it watches its parent). Read from /proc, no extra tools."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from problems import SPATIAL_3R

pytest.importorskip("meshcat")

VIEWER = textwrap.dedent(f"""
    import time
    import tracker as tk
    from tracker.viewer import view
    scene = view.open_scene(tk.load_chain({str(SPATIAL_3R)!r}))
    print(scene.server.pid, flush=True)
    time.sleep(120)
""")


def _socket_inodes(pid: int) -> set[str]:
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    return inodes


def _listening(pid: int) -> list[tuple[str, str, int]]:
    """(table, local address hex, port) of the TCP sockets of ``pid`` in state LISTEN (0A)."""
    inodes = _socket_inodes(pid)
    out = []
    for table in ("tcp", "tcp6"):
        with open(f"/proc/net/{table}") as f:
            for line in f.readlines()[1:]:
                fields = line.split()
                address, port = fields[1].split(":")
                if fields[3] == "0A" and fields[9] in inodes:
                    out.append((table, address, int(port, 16)))
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _start_viewer():
    proc = subprocess.Popen([sys.executable, "-c", VIEWER], stdout=subprocess.PIPE, text=True)
    server = int(proc.stdout.readline())
    return proc, server


def _wait_gone(pid: int, seconds: float = 5.0) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if not _alive(pid):
            return True
        time.sleep(0.1)
    return False


@pytest.mark.slow
def test_server_listens_on_loopback_only():
    """Both sockets (zmq and web) are IPv4 127.0.0.1 (0100007F in /proc/net/tcp); none on
    0.0.0.0 or IPv6."""
    proc, server = _start_viewer()
    try:
        sockets = _listening(server)
        assert len(sockets) == 2, sockets
        assert all(table == "tcp" and address == "0100007F" for table, address, _ in sockets), sockets
    finally:
        proc.kill()
        proc.wait()
    assert _wait_gone(server)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_server_ends_with_the_viewer(sig):
    proc, server = _start_viewer()
    os.kill(proc.pid, sig)
    proc.wait(timeout=20)
    assert _wait_gone(server), f"the meshcat server {server} outlived its viewer after {sig.name}"


def test_a_missing_mesh_is_a_viewer_error_and_stops_the_server(tmp_path):
    import tracker as tk
    from tracker.viewer import server, view

    text = SPATIAL_3R.read_text()
    cylinder = '<geometry><cylinder radius="0.25" length="0.2"/></geometry>'  # the base
    assert cylinder in text
    file = tmp_path / "missing_mesh.urdf"
    file.write_text(text.replace(cylinder, '<geometry><mesh filename="package://nowhere/missing.stl"/></geometry>'))
    before = list(server._SERVERS)  # scenes other tests left open in this process
    with pytest.raises(tk.TrackerError, match=r"missing\.stl"):
        view.open_scene(tk.load_chain(file))
    assert before == server._SERVERS


def _fetch(url: str) -> str:
    import urllib.request

    with urllib.request.urlopen(url, timeout=10) as response:
        assert response.status == 200
        return response.read().decode("utf-8")


@pytest.mark.slow
def test_live_page_carries_the_legend():
    """The page the live server gives on 127.0.0.1 is meshcat's viewer with the replay's legend:
    every label and its colour as on the static page (desired path, orders 1-3, T, N, B)."""
    import numpy as np

    import tracker as tk
    from tracker.cli import commands as cli
    from tracker.cli import spec
    from tracker.tracking.generated import generated_paths
    from tracker.viewer import view

    chain = tk.load_chain(SPATIAL_3R)
    q0 = np.radians([40, 10, 70])
    point = chain.position(q0)
    path = spec.build(cli.PAPER_PATH_SPEC, point)
    t, n, _ = path.frenet(path.closest(point).s)
    scene = view.replay(chain, path, q0, generated_paths(chain, q0, path, (1, 2, 3)), frenet=(point, t, n))
    try:
        assert scene.url.startswith("http://127.0.0.1:")
        for url in (scene.url, scene.url + "index.html"):
            page = _fetch(url)
            assert "MeshCat.Viewer" in page and 'id="tracker-legend"' in page
            labels = [label for label, _ in scene.legend]
            assert {"desired path", "tangent T", "normal N", "binormal B"} <= set(labels)
            assert {f"generated path, order {p}" for p in (1, 2, 3)} <= set(labels)
            for label, color in scene.legend:
                assert label in page and f"background:#{color:06x}" in page, label
        assert len(_fetch(scene.url + "main.min.js")) > 100_000  # the viewer's script is still served
    finally:
        scene.close()


def test_live_page_without_a_legend_is_meshcats_own():
    """A scene with no legend serves meshcat's page unchanged (no overlay)."""
    import tracker as tk
    from tracker.viewer import view

    scene = view.open_scene(tk.load_chain(SPATIAL_3R))
    try:
        page = _fetch(scene.url)
        assert "MeshCat.Viewer" in page and "tracker-legend" not in page
    finally:
        scene.close()
