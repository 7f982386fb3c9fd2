"""The live replay: meshcat's ZeroMQ/web server on 127.0.0.1 as a child process.

meshcat 0.3.2's own server listens on all interfaces for HTTP, so pinid runs it through a small
wrapper, :mod:`pinid._meshcat_server`. :func:`serve` prints the URL and terminates that
process on exit or Ctrl-C (meshcat 0.3.2's ``Visualizer.close()`` raises, so it is not used).
"""

from __future__ import annotations

import atexit
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..errors import PinidError
from .scene import DEFAULT_FPS, build_scene, check_speed, meshcat_visualizer
from .sources import ReplaySource, load_replay_source


class LiveViewer:
    """A meshcat server child process bound to 127.0.0.1 and a visualizer connected to it.

    Use as a context manager or call :meth:`close`; closing terminates the server process (and
    is also registered with ``atexit``).
    """

    def __init__(self, startup_timeout_s: float = 20.0):
        command = [sys.executable, "-u", "-m", "pinid._meshcat_server"]
        env = dict(os.environ)
        package_root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (package_root, env.get("PYTHONPATH", "")) if p)
        env["PYTHONWARNINGS"] = "ignore"
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        stdin=subprocess.DEVNULL, env=env)
        atexit.register(self.close)
        try:
            self.zmq_url, self.url = self._read_urls(startup_timeout_s)
            self.visualizer = meshcat_visualizer(zmq_url=self.zmq_url)
        except BaseException:
            self.close()
            raise

    def _read_urls(self, timeout_s: float) -> tuple[str, str]:
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout_s
        while len(urls) < 2:
            if time.monotonic() > deadline:
                raise PinidError("the meshcat server did not start in time")
            line = self.process.stdout.readline().decode("utf-8", "replace").strip()
            if not line and self.process.poll() is not None:
                error = self.process.stderr.read().decode("utf-8", "replace").strip()
                raise PinidError("the meshcat server exited at start: "
                                 + (error.splitlines()[-1] if error else "no message"))
            for key in ("zmq_url", "web_url"):
                if line.startswith(key + "="):
                    urls[key] = line.split("=", 1)[1]
        return urls["zmq_url"], urls["web_url"]

    def close(self) -> None:
        """Terminate the server process (meshcat 0.3.2's ``Visualizer.close()`` raises)."""
        process = self.process
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        for stream in (process.stdout, process.stderr):
            if stream is not None:
                stream.close()
        atexit.unregister(self.close)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve(source: Any, speed: float = 1.0, fps: float = DEFAULT_FPS, block: bool = True,
          open_browser: bool = False, print_fn: Callable[[str], None] | None = None,
          trial=None) -> LiveViewer | None:
    """Replay ``source`` in the live meshcat viewer on 127.0.0.1 and print its URL.

    ``source`` and ``trial`` as for :func:`~pinid.replay.load_replay_source`. With ``block``
    (the CLI), wait until Ctrl-C or SIGTERM, then shut the server down and return None.
    Without, return the running :class:`LiveViewer`; the caller closes it.
    """
    if print_fn is None:
        def print_fn(text: str) -> None:
            print(text, flush=True)
    source = load_replay_source(source, trial=trial)
    check_speed(speed)
    if not block:
        return _start_viewer(source, speed, fps, open_browser, print_fn)
    # Ctrl-C and SIGTERM set a flag rather than raise: Python prints and swallows a
    # KeyboardInterrupt that lands inside a finalizer (the CLI then ignores that Ctrl-C), a
    # flag cannot be lost. A Ctrl-C during start-up stops right after it.
    stop = threading.Event()
    handled = ((signal.SIGINT, signal.SIGTERM)
               if threading.current_thread() is threading.main_thread() else ())
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.set()) for sig in handled}
    viewer = None
    try:
        viewer = _start_viewer(source, speed, fps, open_browser, print_fn)
        if not stop.is_set():
            print_fn("Press Ctrl-C to stop the viewer.")
        while not stop.wait(0.2):
            if viewer.process.poll() is not None:
                raise PinidError("the meshcat server stopped unexpectedly")
        print_fn("Viewer stopped.")
    except KeyboardInterrupt:  # raised some other way (e.g. by print_fn)
        print_fn("Viewer stopped.")
    finally:
        if viewer is not None:
            viewer.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return None


def _start_viewer(source: ReplaySource, speed, fps, open_browser, print_fn) -> LiveViewer:
    viewer = LiveViewer()
    try:
        info = build_scene(viewer.visualizer, source, speed=speed, fps=fps)
        print_fn(f"Replay ({source.kind}, {info.duration_s:.2f} s): open {viewer.url}")
        if open_browser:
            viewer.visualizer.open()
    except BaseException:
        viewer.close()
        raise
    return viewer
