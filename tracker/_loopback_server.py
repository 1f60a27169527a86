"""meshcat's server (zmq + web), bound to 127.0.0.1 only; run as a script by :mod:`tracker.view`.

meshcat 0.3.2's ``ZMQWebSocketBridge`` opens its zmq socket on 127.0.0.1 but its web server
with tornado's ``app.listen(port)`` — every interface. Here the application's ``listen`` is
given ``address="127.0.0.1"``. The server also ends by itself when the process that started it
is gone (its parent id changes), so it never outlives a killed viewer.

Run by file path (``python -u _loopback_server.py PARENT_PID``), so the child imports
meshcat and tornado only, not tracker. Prints ``zmq_url=...`` and ``web_url=...`` as
meshcat's own server does.
"""

from __future__ import annotations

import contextlib
import os
import sys

LOOPBACK = "127.0.0.1"


def main() -> None:
    import tornado.ioloop
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen

            def listen_on_loopback(port, **kwargs):
                kwargs["address"] = LOOPBACK
                return listen(port, **kwargs)

            app.listen = listen_on_loopback
            return app

    parent = int(sys.argv[1]) if len(sys.argv) > 1 else os.getppid()
    bridge = LoopbackBridge(host=LOOPBACK)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    def stop_when_orphaned():
        if os.getppid() != parent:
            tornado.ioloop.IOLoop.current().stop()

    tornado.ioloop.PeriodicCallback(stop_when_orphaned, 500).start()
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
