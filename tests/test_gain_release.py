"""The release of the gains held on a bound: the Formulation's released bounds, which gains
are released, and the re-posed NLP (same structure, wider gain bounds, started at the
solution)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from pinid.closed_loop import GAIN_SCALES
from pinid.errors import InputError
from pinid.gains import GAIN_NAMES, PAPER_GAIN_BOUNDS, WIDE_GAIN_BOUNDS
from pinid.identification import Formulation
from pinid.identification.start import releasable, released_gains


def test_formulation_releases_to_the_wide_bounds():
    assert Formulation().gain_bounds == PAPER_GAIN_BOUNDS
    assert Formulation().released_gain_bounds == WIDE_GAIN_BOUNDS  # the default releases
    formulation = Formulation(released_gain_bounds=dict(WIDE_GAIN_BOUNDS))
    assert formulation.released_gain_bounds == WIDE_GAIN_BOUNDS
    assert formulation.final_gain_bounds == WIDE_GAIN_BOUNDS
    paper = Formulation.paper()
    assert paper.released_gain_bounds is None and paper.final_gain_bounds == PAPER_GAIN_BOUNDS
    again = Formulation.from_dict(formulation.to_dict())
    assert again == formulation
    assert Formulation.from_dict(paper.to_dict()).released_gain_bounds is None


def test_released_bounds_never_narrow_the_gain_bounds():
    formulation = Formulation(gain_bounds={"Kp_hip": (200.0, 8000.0)},
                              released_gain_bounds={"Kp_hip": (10.0, 6000.0)})
    assert formulation.released_gain_bounds["Kp_hip"] == (10.0, 8000.0)
    # a gain the released bounds do not name keeps the default bounds: it is not released
    assert formulation.released_gain_bounds["Kd_knee"] == PAPER_GAIN_BOUNDS["Kd_knee"]
    with pytest.raises(InputError, match="released_gain_bounds"):
        Formulation(released_gain_bounds={"Kp_ankle": (1.0, 10.0)})
    with pytest.raises(InputError, match=r"released_gain_bounds\.Kd_hip"):
        Formulation(released_gain_bounds={"Kd_hip": (50.0, 5.0)})


def test_only_gains_held_on_a_side_the_release_widens_are_released():
    bounds, wide = PAPER_GAIN_BOUNDS, WIDE_GAIN_BOUNDS
    interior = {"P1": 0.7, "P2": 0.85, "Kp_hip": 1500.0, "Kd_hip": 150.0, "Kp_knee": 1000.0,
                "Kd_knee": 120.0}
    assert releasable(interior, bounds, wide) == []
    held = interior | {"Kd_knee": 100.0, "Kp_knee": 501.0, "Kp_hip": 5000.0, "P1": -5.0}
    # lower PD ends widen; the upper PD ends and P1's bounds do not
    assert releasable(held, bounds, wide) == ["Kp_knee", "Kd_knee"]
    assert releasable(held, bounds, None) == []
    assert releasable(held, wide, wide) == []


@dataclass(frozen=True)
class _NLP:
    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray


SCALES = GAIN_SCALES


@dataclass(frozen=True)
class _Variables:
    """The gains at raw indices 3–8, scaled as the closed loop's unknowns are."""

    def locate(self, name: str):
        assert name == "gains"
        return np.arange(3, 3 + len(GAIN_NAMES)), SCALES


@dataclass(frozen=True)
class _Problem:
    nlp: _NLP
    variables: _Variables


def test_released_problem_starts_at_the_solution_with_only_the_gain_bounds_widened():
    size = 3 + len(GAIN_NAMES) + 2
    lower = np.full(size, -1.0)
    upper = np.full(size, 1.0)
    lower[3:9] = np.array([PAPER_GAIN_BOUNDS[n][0] for n in GAIN_NAMES]) / SCALES
    upper[3:9] = np.array([PAPER_GAIN_BOUNDS[n][1] for n in GAIN_NAMES]) / SCALES
    problem = _Problem(_NLP(np.zeros(size), lower.copy(), upper.copy()), _Variables())
    solution = np.arange(size, dtype=float)
    wider = released_gains(problem, solution, WIDE_GAIN_BOUNDS)
    np.testing.assert_array_equal(wider.nlp.x0, solution)
    np.testing.assert_allclose(wider.nlp.lbx[3:9] * SCALES,
                               [WIDE_GAIN_BOUNDS[n][0] for n in GAIN_NAMES])
    np.testing.assert_allclose(wider.nlp.ubx[3:9] * SCALES,
                               [WIDE_GAIN_BOUNDS[n][1] for n in GAIN_NAMES])
    outside = np.r_[0:3, 9:size]
    np.testing.assert_array_equal(wider.nlp.lbx[outside], lower[outside])
    np.testing.assert_array_equal(wider.nlp.ubx[outside], upper[outside])
    np.testing.assert_array_equal(problem.nlp.lbx, lower)  # the original is untouched


def test_command_line_release_flag():
    from pinid.cli import build_parser
    from pinid.cli.identify import formulation_from_args

    parser = build_parser()
    default = formulation_from_args(parser.parse_args(["identify", "t.json", "-o", "r"]))
    assert default.released_gain_bounds == Formulation().released_gain_bounds
    released = formulation_from_args(parser.parse_args(["identify", "t.json", "--release",
                                                        "-o", "r"]))
    assert released.released_gain_bounds == WIDE_GAIN_BOUNDS
    kept = formulation_from_args(parser.parse_args(["identify", "t.json", "--no-release",
                                                    "-o", "r"]))
    assert kept.released_gain_bounds is None
