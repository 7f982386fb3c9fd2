"""The offline replay: one self-contained HTML file, recorded in process.

``replay_html`` writes meshcat's ``static_html()``: meshcat's viewer JavaScript inlined, every
scene command a ``data:`` URL, no network, no server. The scene tree is recorded by meshcat's
own server code running in this process (no subprocess, no port). The HTML also understands a
URL fragment ``#t=SECONDS``: ``replay.html#t=2.5`` starts paused 2.5 s after the start of the
motion (handy for figures; the tests use it to seek).
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

from ..errors import PinidError
from ..io.atomic import write_text_atomic
from .scene import DEFAULT_FPS, SceneInfo, build_scene, import_meshcat, meshcat_visualizer
from .sources import load_replay_source


class _Reply:
    def __init__(self):
        self.last = b""

    def send(self, data: bytes) -> None:
        self.last = data


class InProcessWindow:
    """A meshcat window recording the scene in process with meshcat's own server logic.

    ``Visualizer(window=InProcessWindow())`` accepts every command; ``static_html()`` returns
    exactly what meshcat's ZeroMQ server would (same scene tree, same HTML template, same
    inlined ``main.min.js``), without a subprocess or a port.
    """

    def __init__(self):
        import_meshcat()
        with warnings.catch_warnings():  # tornado and zmq.eventloop may warn on import
            warnings.simplefilter("ignore")
            from meshcat.servers.tree import SceneTree
            from meshcat.servers.zmqserver import ZMQWebSocketBridge

        bridge = ZMQWebSocketBridge.__new__(ZMQWebSocketBridge)
        bridge.tree = SceneTree()
        bridge.websocket_pool = set()
        bridge.zmq_socket = _Reply()
        self._bridge = bridge
        self.web_url = None

    def _handle(self, frames: list[bytes]) -> bytes:
        self._bridge.handle_zmq(frames)
        return self._bridge.zmq_socket.last

    def send(self, command) -> None:
        import umsgpack

        data = command.lower()
        reply = self._handle([data["type"].encode("utf-8"), data["path"].encode("utf-8"),
                              umsgpack.packb(data)])
        if reply != b"ok":
            raise PinidError(f"meshcat rejected a {data['type']} command: {reply!r}")

    def get_scene(self) -> str:
        return self._handle([b"get_scene"]).decode("utf-8")

    def close(self) -> None:
        pass


_SEEK_SCRIPT = """
<script>
/* pinid: open this file with #t=SECONDS to start paused at that time of the motion. */
(function () {
  var match = /(?:^#|[#&])t=([-+0-9.eE]+)/.exec(window.location.hash);
  if (!match) { return; }
  var seconds = parseFloat(match[1]), speed = %(speed)r;
  function seek() {
    var animator = viewer.animator;
    if (!animator.actions.length) { setTimeout(seek, 10); return; }
    animator.pause();
    animator.seek(seconds / speed);
    animator.display_progress(seconds / speed);
  }
  seek();
})();
</script>
"""


def _finish_html(html: str, title: str, speed: float) -> str:
    html = html.replace("<title>MeshCat</title>", f"<title>{_escape(title)}</title>", 1)
    marker = "</body>"
    index = html.rfind(marker)
    if index < 0:
        raise PinidError("meshcat's static HTML has no </body>; cannot finish the replay file")
    return html[:index] + _SEEK_SCRIPT % {"speed": float(speed)} + html[index:]


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def replay_html_text(source: Any, speed: float = 1.0, fps: float = DEFAULT_FPS,
                     trial=None) -> tuple[str, SceneInfo]:
    """The self-contained replay HTML of ``source`` (see :func:`replay_html`) and scene info."""
    source = load_replay_source(source, trial=trial)
    vis = meshcat_visualizer(window=InProcessWindow())
    info = build_scene(vis, source, speed=speed, fps=fps)
    return _finish_html(vis.static_html(), source.title, info.speed), info


def replay_html(source: Any, out_html: str | os.PathLike, speed: float = 1.0,
                fps: float = DEFAULT_FPS, trial=None) -> Path:
    """Write the replay of ``source`` as one HTML file; returns its path.

    ``source``: a trial or result file, a ``Trial``, an ``IdentificationResult`` or a dict
    (see :func:`~pinid.replay.load_replay_source`; ``trial`` gives a result's trial when it
    has no ``trial_file``). ``speed`` scales playback (1 = real time), ``fps`` is the frame
    rate of the animation (per second of motion). The file plays offline in any WebGL
    browser; it is written atomically.
    """
    html, _ = replay_html_text(source, speed=speed, fps=fps, trial=trial)
    return write_text_atomic(out_html, html)


def run_demo_replay(result_or_trial_path: str | os.PathLike, out_html: str | os.PathLike
                    ) -> Path:
    """``pinid demo``'s replay: write the HTML of its identification (or trial); print the path."""
    path = replay_html(result_or_trial_path, out_html)
    print(f"Replay: {path}")
    return path
