"""Browser replay: offline HTML rendered in real headless Chromium, live viewer, bad input."""

from __future__ import annotations

import json
import os
import re
import selectors
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import umsgpack

import pinid
from pinid.anthropometry import table1_participant
from pinid.errors import InputError, PinidError
from pinid.replay import (
    GRF_COLUMNS,
    InProcessWindow,
    LiveViewer,
    Motion,
    build_scene,
    load_replay_source,
    meshcat_visualizer,
    model_grf,
    replay_html,
    replay_html_text,
    serve,
    stripe_offset_keys,
)
from pinid.trial import GaitEvents, Trial, save_trial


def main(argv: list[str]) -> int:
    """``pinid replay ARGS``."""
    from pinid.cli import main as pinid_main

    return pinid_main(["replay", *argv])

REPO = Path(__file__).resolve().parent.parent
PINID_HOME = str(Path(pinid.__file__).resolve().parents[1])
"""Where the pinid under test lives (the installed copy, or a source tree that holds the built
bridge): subprocesses import the same one."""
CHROMIUM = shutil.which("chromium") or (
    "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed (apt-get install chromium)")

STRIDE_HZ = 0.9  # gait cycles per second of the synthetic motion


def synthetic_trial(duration_s: float = 2.5, rate_hz: float = 100.0, grf: bool = False) -> Trial:
    """Sinusoidal walking-like joint angles, belt at 1.2 m/s, participant F1."""
    participant = table1_participant("F1")
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz)
    w = 2 * np.pi * STRIDE_HZ
    q = np.zeros((len(t), 9))
    q[:, 1] = 0.86 + 0.02 * np.cos(2 * w * t)
    q[:, 2] = 0.05
    for side, phase in (("r", 0.0), ("l", np.pi)):
        base = 3 if side == "r" else 6
        q[:, base] = 0.35 * np.sin(w * t + phase)
        q[:, base + 1] = 0.45 + 0.4 * np.sin(w * t + phase + 1.2)
        q[:, base + 2] = 0.15 * np.sin(w * t + phase)
    events = {s: GaitEvents(np.array([0.2 * duration_s]), np.array([0.4 * duration_s]))
              for s in ("r", "l")}
    truth = {}
    if grf:
        forces = np.zeros((len(t), len(GRF_COLUMNS)))
        weight = participant.mass_kg * 9.81
        forces[:, 1] = forces[:, 3] = 0.5 * weight  # right heel and toe carry the body
        forces[:, 0] = 0.1 * weight
        truth["grf"] = {"time_s": t.tolist(), "forces": forces.tolist()}
    return Trial(participant, t, np.full(len(t), 1.2), q, events, truth=truth, name="synthetic")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A trial file, a result file (identified = measured with offset hips), their HTMLs."""
    folder = tmp_path_factory.mktemp("replay")
    trial = synthetic_trial()
    save_trial(trial, folder / "trial.json")
    identified = trial.q.copy()
    identified[:, 3] += 0.35  # hips flexed: the ghost (measured) shows beside the model
    identified[:, 6] += 0.35
    result = {
        "format": "pinid-identification-result", "version": 1,
        "trial_file": "trial.json", "participant": trial.participant.to_dict(),
        "best": {"trajectory": {"time_s": trial.time_s[::2].tolist(),
                                "q": identified[::2].tolist()}},
    }
    (folder / "result.json").write_text(json.dumps(result))
    trial_html = replay_html(folder / "trial.json", folder / "trial.html")
    result_html = replay_html(folder / "result.json", folder / "result.html")
    return {"folder": folder, "trial": trial, "trial_html": trial_html,
            "result_html": result_html}


def screenshots(jobs: list[tuple[Path, str, Path]], size=(640, 480)) -> list[np.ndarray]:
    """Render ``html#fragment`` into PNGs with headless Chromium (in parallel); RGB arrays."""
    from PIL import Image

    processes = []
    for html, fragment, png in jobs:
        profile = png.with_suffix(".profile")
        command = [CHROMIUM, "--headless", "--no-sandbox", "--use-gl=swiftshader",
                   "--enable-unsafe-swiftshader", "--disable-gpu",
                   "--disable-background-networking", f"--user-data-dir={profile}",
                   f"--screenshot={png}", f"--window-size={size[0]},{size[1]}",
                   "--virtual-time-budget=3000", f"{html.resolve().as_uri()}#{fragment}"]
        processes.append(subprocess.Popen(command, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.PIPE))
    images = []
    for process, (_, _, png) in zip(processes, jobs, strict=True):
        _, error = process.communicate(timeout=60)
        assert png.exists(), f"chromium wrote no screenshot: {error.decode()[-500:]}"
        images.append(np.asarray(Image.open(png).convert("RGB")).astype(int))
    return images


def red_pixels(image: np.ndarray) -> int:
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int(np.sum((r > 150) & (r - g > 80) & (r - b > 80)))


def blue_pixels(image: np.ndarray) -> int:
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int(np.sum((b > 150) & (b - r > 80) & (b - g > 40)))


def amber_pixels(image: np.ndarray) -> int:
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int(np.sum((r > 200) & (g > 120) & (g < 225) & (r - b > 90) & (g - b > 40)))


def green_pixels(image: np.ndarray) -> int:
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int(np.sum((g > 100) & (g - r > 50) & (g - b > 40)))


def test_html_is_self_contained(files):
    for key in ("trial_html", "result_html"):
        html = files[key].read_text(encoding="utf-8")
        assert "MeshCat.Viewer" in html and "handle_command_bytearray" in html
        # Any http(s) URL must be an XML namespace name inside the inlined JS, never a fetch.
        urls = set(re.findall(r"https?://[^\s\"'()<>]+", html))
        assert urls <= {"http://www.w3.org/1999/xhtml"}, urls
        assert not re.search(r"(src|href)\s*=\s*[\"']?\s*(https?:)?//", html)
        assert not re.search(r"fetch\(\s*[\"'](?!data:)", html)
        assert not re.search(r"url\(\s*[\"']?https?:", html)
        assert "<script src" not in html
    leftovers = [p for p in files["folder"].iterdir() if p.name.endswith(".tmp")]
    assert leftovers == []


@needs_chromium
def test_chromium_renders_walker_and_motion(files, tmp_path):
    half_cycle = 0.5 / STRIDE_HZ
    early, late = screenshots([(files["trial_html"], "t=0.30", tmp_path / "early.png"),
                               (files["trial_html"], f"t={0.30 + half_cycle:.3f}",
                                tmp_path / "late.png")])
    for image in (early, late):
        assert red_pixels(image) > 1500, red_pixels(image)  # right leg
        assert blue_pixels(image) > 800, blue_pixels(image)  # left leg
        assert amber_pixels(image) < 50  # a trial has no ghost
    changed = np.any(np.abs(early - late) > 40, axis=-1)
    assert changed.mean() > 0.01, changed.mean()  # the walker moved (legs swapped)


@needs_chromium
def test_chromium_shows_ghost_for_result(files, tmp_path):
    result, trial = screenshots([(files["result_html"], "t=0.3", tmp_path / "result.png"),
                                 (files["trial_html"], "t=0.3", tmp_path / "trial.png")])
    assert red_pixels(result) > 1500 and blue_pixels(result) > 500
    assert amber_pixels(result) > 1500, amber_pixels(result)
    assert amber_pixels(trial) < 50


@needs_chromium
def test_chromium_shows_grf_arrows(tmp_path):
    save_trial(synthetic_trial(duration_s=1.0, grf=True), tmp_path / "grf.json")
    html, info = replay_html_text(tmp_path / "grf.json")
    assert info.grf == "trial truth.grf"
    (tmp_path / "grf.html").write_text(html)
    (image,) = screenshots([(tmp_path / "grf.html", "t=0.5", tmp_path / "grf.png")])
    assert green_pixels(image) > 300, green_pixels(image)


def test_scene_info_and_speed(files):
    _, info = replay_html_text(files["folder"] / "trial.json", speed=0.5)
    assert info.speed == 0.5 and info.fps == 50.0 and info.grf is None and not info.ghost
    assert info.frames == 126  # 2.5 s at 50 frames per second
    source = load_replay_source(files["folder"] / "result.json")
    assert source.kind == "result" and source.ghost is not None
    assert source.grf.origin == "contact model on the identified motion"
    assert len(source.motion.time_s) == 126  # the identified trajectory, every other sample


def test_belt_stripes_never_slide_back():
    frames = np.arange(200.0)
    s = np.cumsum(np.full(200, 1.2 / 50))  # 1.2 m/s at 50 frames per second
    keys = stripe_offset_keys(frames, s, 0.25)
    times = np.array([k[0] for k in keys])
    offsets = np.array([k[1] for k in keys])
    assert np.all(np.diff(times) >= 0)
    steps = np.diff(offsets)
    jumps = np.diff(times) == 0
    assert np.all(steps[~jumps] < 0)  # the belt surface moves toward −x
    assert np.allclose(steps[jumps], 0.25)  # wraps happen at one instant
    assert np.all((offsets <= 0) & (offsets >= -0.25))


def test_bad_input_gives_one_line_error(tmp_path, capsys):
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "something-else"}))
    not_json = tmp_path / "notes.txt"
    not_json.write_text("hello")
    save_trial(synthetic_trial(duration_s=0.5), tmp_path / "trial.json")
    bad_body = tmp_path / "bad_body.json"
    bad_body.write_text(json.dumps({
        "format": "pinid-identification-result", "version": 1, "trial_file": "trial.json",
        "participant": {"name": "X", "height_m": 9.0, "mass_kg": 70.0},
        "best": {"trajectory": {"time_s": [0, 1], "q": [[0] * 9] * 2}}}))
    cases = {other: "neither a pinid trial nor", not_json: "not a JSON file",
             bad_body: "height_m", tmp_path / "absent.json": "does not exist"}
    for path, text in cases.items():
        assert main([str(path), "--html", str(tmp_path / "out.html")]) == 2
        error = capsys.readouterr().err
        assert error.startswith("pinid: error: ") and text in error, error
        assert error.count("\n") == 1, error
    assert not (tmp_path / "out.html").exists()
    with pytest.raises(PinidError, match="height_m"):
        load_replay_source(bad_body)
    assert main([str(tmp_path / "trial.json"), "--speed", "0"]) == 2
    assert "speed" in capsys.readouterr().err


def test_cli_default_writes_html_next_to_input(tmp_path, capsys):
    save_trial(synthetic_trial(duration_s=0.5), tmp_path / "walk.json")
    assert main([str(tmp_path / "walk.json")]) == 0
    assert (tmp_path / "walk.replay.html").exists()
    assert "arrows omitted" in capsys.readouterr().out


def _children_gone(pids: list[int]) -> bool:
    import psutil

    return all(not psutil.pid_exists(p) or psutil.Process(p).status() == psutil.STATUS_ZOMBIE
               for p in pids)


def test_live_viewer_serves_on_localhost_and_exits_cleanly(files):
    psutil = pytest.importorskip("psutil")
    lines: list[str] = []
    viewer = serve(files["folder"] / "trial.json", block=False, print_fn=lines.append)
    try:
        assert viewer.url.startswith("http://127.0.0.1:")
        assert any(viewer.url in line for line in lines)
        server = psutil.Process(viewer.process.pid)
        assert server.pid in [c.pid for c in psutil.Process().children(recursive=True)]
        listening = [c for c in server.net_connections(kind="inet")
                     if c.status == psutil.CONN_LISTEN]
        assert len(listening) >= 2  # ZeroMQ and the web server
        assert all(c.laddr.ip == "127.0.0.1" for c in listening), listening
        with urllib.request.urlopen(viewer.url, timeout=10) as response:
            assert b"meshcat" in response.read().lower()
        scene = viewer.visualizer.static_html()
        assert len(scene) > 100_000
    finally:
        viewer.close()
    assert viewer.process.poll() is not None
    assert psutil.Process().children(recursive=True) == []


@pytest.mark.parametrize("stop", ["ctrl-c", "sigterm"])
def test_live_viewer_cli_stops_cleanly(files, stop):
    """Ctrl-C (SIGINT to the whole process group, as a terminal does) or SIGTERM."""
    psutil = pytest.importorskip("psutil")
    command = [sys.executable, "-P", "-u", "-m", "pinid.cli", "replay",
               str(files["folder"] / "trial.json"), "--serve"]
    env = {"PYTHONPATH": PINID_HOME, "PATH": "/usr/bin:/bin", "PYTHONWARNINGS": "ignore"}
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               env=env, text=True, start_new_session=True)
    try:
        line, deadline = "", time.monotonic() + 30
        with selectors.DefaultSelector() as selector:
            selector.register(process.stdout, selectors.EVENT_READ)
            while "open http://" not in line:
                assert time.monotonic() < deadline, "no URL printed within 30 s"
                if selector.select(timeout=1.0):
                    line = process.stdout.readline()
                    assert line or process.poll() is None, process.stderr.read()
        url = re.search(r"http://\S+", line).group(0)
        assert url.startswith("http://127.0.0.1:")
        children = [c.pid for c in psutil.Process(process.pid).children(recursive=True)]
        assert children, "the live viewer started no server process"
        if stop == "ctrl-c":
            os.killpg(process.pid, signal.SIGINT)
        else:
            process.send_signal(signal.SIGTERM)
        try:
            code = process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            out, err = process.communicate()
            pytest.fail(f"still running 20 s after {stop}; stdout {out!r}; stderr {err[-3000:]!r}")
        assert code == 0, process.stderr.read()
        assert "Viewer stopped." in process.stdout.read()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert _children_gone(children)


_PROBE = """<script>
(function () {
  function probe() {
    var animator = viewer.animator;
    if (!animator.actions.length) { setTimeout(probe, 10); return; }
    animator.pause();
    var path = ["meshcat", "pinid", "treadmill", "stripes"];
    var node = viewer.scene_tree.find(path).object, out = [];
    for (var i = 0; i < %(n)d; i++) {
      animator.seek(i * %(step)r);
      out.push(node.position.x);
    }
    document.title = "PROBE" + JSON.stringify(out);
  }
  probe();
})();
</script>"""


@needs_chromium
def test_chromium_belt_moves_at_belt_speed(files, tmp_path):
    """In the browser, the stripes' offset is −(∫ v_belt dt mod spacing), wraps included."""
    n, step = 40, 0.0537
    html = files["trial_html"].read_text(encoding="utf-8")
    probe = tmp_path / "probe.html"
    probe.write_text(html.replace("</body>", _PROBE % {"n": n, "step": step} + "</body>"))
    command = [CHROMIUM, "--headless", "--no-sandbox", "--use-gl=swiftshader",
               "--enable-unsafe-swiftshader", "--disable-gpu", "--disable-background-networking",
               f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=3000",
               "--dump-dom", probe.resolve().as_uri()]
    dom = subprocess.run(command, capture_output=True, text=True, timeout=60).stdout
    match = re.search(r"PROBE(\[[^\]]*\])", dom)
    assert match, dom[-300:]
    offsets = np.array(json.loads(match.group(1)))
    expected = -np.mod(1.2 * step * np.arange(n), 0.25)
    error = np.abs(offsets - expected)
    error = np.minimum(error, np.abs(error - 0.25))  # at a wrap either limit is right
    assert np.max(error) < 2e-3, np.column_stack([offsets, expected])


def test_result_without_grf_gets_contact_model_forces():
    from pinid.model import GaitModel

    participant = table1_participant("F1")
    q = np.zeros((3, 9))
    q[:, 1] = participant.leg_length_m - 0.004  # feet flat, 4 mm into the belt
    forces = model_grf(GaitModel.from_participant(participant),
                       Motion(np.array([0.0, 0.02, 0.04]), q), np.zeros(3))
    assert np.all(forces[:, 1::2] > 300) and np.all(forces[:, 1::2] < 600)  # K_p · d ≈ 400 N
    assert np.allclose(forces[:, 0::2], 0.0, atol=1e-6)


def test_model_grf_is_the_models_contact_force_at_backward_euler_velocities():
    """Column layout GRF_COLUMNS and v_k = (q_k − q_{k−1}) / Δt, as the collocation has it."""
    from pinid.model import GaitModel

    trial = synthetic_trial(duration_s=0.3)
    q = trial.q.copy()
    q[:, 1] -= 0.03  # the stance foot into the belt, so that every term of the force counts
    model = GaitModel.from_participant(trial.participant)
    belt = np.linspace(1.0, 1.4, len(q))
    forces = model_grf(model, Motion(trial.time_s, q), belt)
    k = 7
    v = (q[k] - q[k - 1]) / (trial.time_s[k] - trial.time_s[k - 1])
    expected = np.array(model.contact_forces(q[k], v, belt[k])).ravel(order="F")
    assert np.max(np.abs(expected)) > 100
    np.testing.assert_allclose(forces[k], expected, rtol=1e-12, atol=1e-9)
    v0 = (q[1] - q[0]) / (trial.time_s[1] - trial.time_s[0])
    np.testing.assert_allclose(
        forces[0], np.array(model.contact_forces(q[0], v0, belt[0])).ravel(order="F"),
        rtol=1e-12, atol=1e-9)


def test_in_process_html_matches_meshcat_server(files):
    """The offline HTML is byte for byte what meshcat's own server returns for the scene."""
    class Tee:
        def __init__(self, *windows):
            self.windows = windows

        def send(self, command):
            for window in self.windows:
                window.send(command)

    source = load_replay_source(files["folder"] / "result.json")
    local = InProcessWindow()
    with LiveViewer() as live:
        tee = Tee(local, live.visualizer.window)
        build_scene(meshcat_visualizer(window=tee), source)
        assert local.get_scene() == live.visualizer.static_html()


def test_speed_scales_the_animation_clock(files):
    window = InProcessWindow()
    vis = meshcat_visualizer(window=window)
    build_scene(vis, load_replay_source(files["trial"]), speed=2.0)
    command = umsgpack.unpackb(window._bridge.tree.animation)
    fps = {a["clip"]["fps"] for a in command["animations"]}
    assert fps == {100.0}  # 50 frames per second of motion played at twice real time
    last = max(k["time"] for a in command["animations"] for t in a["clip"]["tracks"]
               for k in t["keys"])
    assert last / 100.0 == pytest.approx(1.25)  # 2.5 s of motion in 1.25 s


def test_replay_parser_wires_into_the_pinid_cli(tmp_path, capsys):
    """``pinid replay`` is a sub-command of the pinid CLI; errors reach cli.main typed."""
    from pinid import cli

    parser = cli.build_parser()
    save_trial(synthetic_trial(duration_s=0.5), tmp_path / "walk.json")
    args = parser.parse_args(["replay", str(tmp_path / "walk.json"), "--html",
                              str(tmp_path / "walk.html"), "--speed", "0.5"])
    assert args.func(args) == 0 and (tmp_path / "walk.html").exists()
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    args = parser.parse_args(["replay", str(bad)])
    with pytest.raises(InputError, match="neither a pinid trial nor"):
        args.func(args)  # cli.main turns this PinidError into one line and exit code 2


def test_replays_trial_and_result_objects_like_their_files(files):
    """A ``Trial`` and an ``IdentificationResult`` replay as the files they would be saved to."""
    from pinid.identification import IdentificationResult, StartResult

    trial = files["trial"]
    from_object = load_replay_source(trial)
    from_file = load_replay_source(files["folder"] / "trial.json")
    np.testing.assert_array_equal(from_object.motion.q, from_file.motion.q)
    assert from_object.kind == "trial" and from_object.model.urdf_xml == from_file.urdf

    stored = json.loads((files["folder"] / "result.json").read_text())
    time_s = np.array(stored["best"]["trajectory"]["time_s"])
    q = np.array(stored["best"]["trajectory"]["q"])
    grf = model_grf(from_object.model, Motion(time_s, q), np.full(len(time_s), 1.2))
    start = StartResult(seed=0, status="converged", objective=1.0, gains={}, initial_gains={},
                        rms_deg=1.0, r2=0.9, iterations=1, wall_time_s=1.0, message="",
                        q=q, grf=grf)
    result = IdentificationResult(backend="ipopt", trial_name="synthetic", starts=[start],
                                  truth={}, swing_path=None, time_s=time_s,
                                  participant=trial.participant)
    with pytest.raises(InputError, match="trial_file"):
        load_replay_source(result)  # no trial_file and no trial: nothing to draw the ghost from
    source = load_replay_source(result, trial=trial)
    assert source.kind == "result" and source.grf.origin == "result best.grf"
    np.testing.assert_array_equal(source.ghost.q, trial.q)
    np.testing.assert_array_equal(source.motion.q, q)
    # The same result as a file without stored forces: the contact model gives the same ones.
    from_dict = load_replay_source(stored, base_dir=files["folder"])
    np.testing.assert_allclose(from_dict.grf.forces, grf, rtol=1e-12, atol=1e-9)
    html, info = replay_html_text(result, trial=trial)
    assert info.ghost and info.grf == "result best.grf" and "MeshCat.Viewer" in html


def test_import_pinid_replay_does_not_load_meshcat():
    code = ("import sys, pinid.replay; "
            "print(sorted(m for m in ('meshcat', 'zmq', 'tornado') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": PINID_HOME}, check=True).stdout
    assert out.strip() == "[]", out
