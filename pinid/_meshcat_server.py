"""meshcat 0.3.2's ZeroMQ/web server, bound to 127.0.0.1 only (run by :mod:`pinid.replay.live`).

meshcat's own server binds ZeroMQ to 127.0.0.1 but lets tornado listen on every interface for
HTTP/WebSocket. This wrapper passes ``address="127.0.0.1"`` to the web listener and otherwise
runs meshcat's server unchanged; it prints ``zmq_url=...`` and ``web_url=...`` like meshcat.
"""

from __future__ import annotations

import signal
import sys
import warnings

LOCALHOST = "127.0.0.1"


def main() -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LocalBridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen

            def listen_locally(port, **kwargs):
                kwargs["address"] = LOCALHOST
                return listen(port, **kwargs)

            app.listen = listen_locally
            return app

    def stop(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    # Ctrl-C in a terminal reaches the whole process group; the parent decides when to stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    bridge = LocalBridge(host=LOCALHOST)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    sys.stdout.flush()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
