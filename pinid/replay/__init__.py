"""Browser replay of walking motions with meshcat: offline HTML and a live viewer.

A **trial** replays its measured motion. An **identification result** replays the identified
motion with the measured motion of its trial as a translucent amber ghost in the same scene, so
the fit can be judged by eye. The scene (:mod:`pinid.replay.scene`):

* the participant's URDF visual geometry (boxes, cylinders, spheres; materials ``r`` red-ish,
  ``l`` blue-ish, ``trunk``, ``skin``), placed by Pinocchio's forward kinematics of the
  participant's :class:`~pinid.model.GaitModel`;
* a treadmill belt whose cross stripes move at −v_belt(t) (the integrated recorded belt speed);
* ground reaction force arrows (green) at the heel and toe points, 1 m per body weight (hidden
  below 2 %, capped at 2 body weights), when forces are available (see
  :func:`load_replay_source` for where they come from);
* a side camera looking along +y at the walker (walking direction to the right), light
  background, meshcat's grid and axes hidden;
* a meshcat animation at real time (``speed`` scales playback by scaling the clip's frame rate,
  so with ``speed`` ≠ 1 meshcat's time scrubber reads playback seconds, i.e. motion seconds /
  speed), with meshcat's controls (Open Controls → Animations: play, pause, reset, time
  scrubber, timeScale); the animation loops.

Modules: :mod:`~pinid.replay.sources` (what to replay), :mod:`~pinid.replay.scene` (drawing),
:mod:`~pinid.replay.html` (:func:`replay_html`: one self-contained file, no network) and
:mod:`~pinid.replay.live` (:func:`serve`: meshcat's server on 127.0.0.1). meshcat is imported
only when a scene is drawn, not by ``import pinid.replay``.
"""

from .html import InProcessWindow, replay_html, replay_html_text, run_demo_replay
from .live import LiveViewer, serve
from .scene import (
    DEFAULT_FPS,
    LinkPlacements,
    SceneInfo,
    belt_displacement,
    build_scene,
    meshcat_visualizer,
    stripe_offset_keys,
    urdf_visuals,
)
from .sources import (
    GRF_COLUMNS,
    ForceSeries,
    Motion,
    ReplaySource,
    load_replay_source,
    model_grf,
)

__all__ = [
    "DEFAULT_FPS",
    "GRF_COLUMNS",
    "ForceSeries",
    "InProcessWindow",
    "LinkPlacements",
    "LiveViewer",
    "Motion",
    "ReplaySource",
    "SceneInfo",
    "belt_displacement",
    "build_scene",
    "load_replay_source",
    "meshcat_visualizer",
    "model_grf",
    "replay_html",
    "replay_html_text",
    "run_demo_replay",
    "serve",
    "stripe_offset_keys",
    "urdf_visuals",
]
