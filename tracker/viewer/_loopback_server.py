"""meshcat's server (zmq + web), bound to 127.0.0.1 only; run as a script by :mod:`tracker.viewer.view`.

meshcat 0.3.2's ``ZMQWebSocketBridge`` opens its zmq socket on 127.0.0.1 but its web server
with tornado's ``app.listen(port)`` — every interface. Here the application's ``listen`` is
given ``address="127.0.0.1"``. The server also ends by itself when the process that started it
is gone (its parent id changes), so it never outlives a killed viewer.

The page at ``/static/`` is meshcat's ``index.html`` with the scene's legend in it: the viewer
hands the legend over the zmq socket meshcat already uses, as a command ``tracker_legend``
whose data is the legend's HTML (msgpack ``{"html": ...}``); the page served afterwards carries
it just before ``</body>``, as the static export does.

Run by file path (``python -u _loopback_server.py PARENT_PID``), so the child imports
meshcat and tornado only, not tracker. Prints ``zmq_url=...`` and ``web_url=...`` as
meshcat's own server does.
"""

from __future__ import annotations

import contextlib
import os
import sys
from typing import Any

LOOPBACK = "127.0.0.1"
LEGEND_COMMAND = b"tracker_legend"  # zmq command: data is msgpack {"html": the legend's HTML}


def main() -> None:
    import tornado.httpserver
    import tornado.ioloop
    import tornado.web
    import umsgpack
    from meshcat.servers.zmqserver import (
        VIEWER_HTML,
        VIEWER_ROOT,
        StaticFileHandlerNoCache,
        WebSocketHandler,
        ZMQWebSocketBridge,
    )

    class PageWithLegend(tornado.web.RequestHandler):
        """meshcat's index.html with the legend the viewer last handed over."""

        def initialize(self, bridge: Any) -> None:
            self.bridge = bridge

        def get(self, _name: str | None = None) -> None:
            with open(os.path.join(VIEWER_ROOT, VIEWER_HTML), encoding="utf-8") as f:
                page = f.read()
            at = page.rfind("</body>")
            legend = self.bridge.legend_html
            page = page[:at] + legend + page[at:] if at >= 0 else page + legend
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
            self.write(page)

    class LoopbackApplication(tornado.web.Application):
        """tornado's application whose ``listen`` binds 127.0.0.1 only, whatever address it is given."""

        def listen(self, port: int, address: str | None = None, **kwargs: Any) -> tornado.httpserver.HTTPServer:
            return super().listen(port, LOOPBACK, **kwargs)

    class LoopbackBridge(ZMQWebSocketBridge):
        legend_html = ""

        def make_app(self) -> tornado.web.Application:
            app = LoopbackApplication(
                [
                    (r"/static/(index\.html)?", PageWithLegend, {"bridge": self}),
                    (r"/static/(.*)", StaticFileHandlerNoCache, {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}),
                    (r"/", WebSocketHandler, {"bridge": self}),
                ]
            )
            return app

        def handle_zmq(self, frames: list[bytes]) -> None:
            if frames[0] == LEGEND_COMMAND:
                try:
                    self.legend_html = str(umsgpack.unpackb(frames[-1])["html"])
                except (umsgpack.UnpackException, KeyError, TypeError) as e:
                    self.zmq_socket.send(f"error: bad legend ({e})".encode())
                    return
                self.zmq_socket.send(b"ok")
                return
            super().handle_zmq(frames)

    parent = int(sys.argv[1]) if len(sys.argv) > 1 else os.getppid()
    bridge = LoopbackBridge(host=LOOPBACK)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    def stop_when_orphaned() -> None:
        if os.getppid() != parent:
            tornado.ioloop.IOLoop.current().stop()

    tornado.ioloop.PeriodicCallback(stop_when_orphaned, 500).start()
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
