"""Identification bookkeeping: metrics, best / similar best, result file, errors (fast)."""

import json

import numpy as np
import pytest

from backends import UnknownBackendError, get_backend
from pinid.errors import InputError
from pinid.gains import GAIN_NAMES, Gains
from pinid.identification import IdentificationResult, StartResult, fit_metrics, identify
from pinid.swing_path import default_swing_path


def _start(seed, status, rms, p1=0.7):
    gains = Gains(P1=p1).to_dict()
    return StartResult(seed, status, rms**2, gains, gains, rms, 0.99, 50, 1.0, "msg",
                       q=np.zeros((3, 9)), grf=np.zeros((3, 8)),
                       gain_standard_errors={n: (None if n == "Kd_knee" else 0.01)
                                             for n in GAIN_NAMES},
                       gains_on_bound={"Kd_knee": "lower"})


def test_fit_metrics():
    rng = np.random.default_rng(0)
    measured = np.sin(np.linspace(0, 10, 200))[:, None] * np.ones((1, 6))
    r2, rms, per_joint = fit_metrics(measured, measured)
    assert r2 == 1.0 and rms == 0.0 and set(per_joint) == {"r_hip", "r_knee", "r_ankle",
                                                           "l_hip", "l_knee", "l_ankle"}
    noisy = measured + rng.normal(0, np.radians(1.0), measured.shape)
    r2, rms, _ = fit_metrics(noisy, measured)
    assert rms == pytest.approx(1.0, rel=0.1) and 0.99 < r2 < 1.0


def test_best_excludes_unconverged_and_similar_best_within_5_percent(tmp_path):
    starts = [_start(1, "converged", 0.50, 0.70), _start(2, "iteration_limit", 0.10),
              _start(3, "converged", 0.52, 0.72), _start(4, "converged", 0.60),
              _start(5, "failed", float("nan"))]
    result = IdentificationResult("ipopt", "t", starts, {"gains": Gains().to_dict()},
                                  default_swing_path(), np.linspace(0, 0.04, 3))
    assert result.best.seed == 1  # the iteration-limited start is never counted as converged
    assert [s.seed for s in result.similar_best] == [1, 3]
    std = result.gain_std_percent()
    assert std["P1"] == pytest.approx(100 * np.std([0.70, 0.72], ddof=1) / 0.71)
    data = json.loads(result.save(tmp_path / "r.json").read_text())
    assert set(data["best"]["gains"]) == set(GAIN_NAMES)
    for key in ("r2", "rms_deg", "status", "iterations", "wall_time_s", "trajectory"):
        assert key in data["best"]
    assert data["similar_best"]["count"] == 2 and len(data["starts"]) == 5
    assert {"seed", "status", "objective", "gains", "rms_deg", "iterations",
            "wall_time_s"} <= set(data["starts"][1])
    assert data["best"]["gain_standard_errors"]["P1"] == 0.01
    assert data["best"]["gain_standard_errors"]["Kd_knee"] is None  # on its bound
    assert data["truth"]["gains"]["P1"] == 0.7 and data["format"] == "pinid-identification-result"


def test_no_converged_start_has_no_best():
    result = IdentificationResult("ipopt", "t", [_start(1, "iteration_limit", 0.1)], {},
                                  default_swing_path(), np.zeros(3))
    assert result.best is None and result.to_dict()["best"] is None


def test_unknown_backend_lists_known_ones():
    with pytest.raises(UnknownBackendError, match="ipopt") as info:
        get_backend("snopt")
    assert "sqp-osqp" in str(info.value)


def test_bad_arguments(tmp_path):
    with pytest.raises(InputError, match="starts"):
        identify(None, starts=0)


def test_printed_gains_carry_their_standard_errors(capsys):
    from pinid.identification import format_identification

    result = IdentificationResult("ipopt", "t", [_start(1, "converged", 0.5)],
                                  {"gains": Gains().to_dict()}, default_swing_path(),
                                  np.zeros(3))
    lines = {line.split()[0]: line for line in format_identification(result).splitlines()[1:]}
    assert "± 0.01" in lines["P1"] and "error  +0.00 %" in lines["P1"]
    assert "on lower bound" in lines["Kd_knee"] and "±" not in lines["Kd_knee"]


def test_result_file_round_trips(tmp_path, reference_participant):
    from pinid.identification import Formulation, StartStrategy

    starts = [_start(1, "converged", 0.50, 0.70), _start(2, "failed", float("nan")),
              _start(3, "converged", 0.52, 0.72)]
    result = IdentificationResult(
        "ipopt", "t", starts, {"gains": Gains().to_dict(), "noise_deg": 0.5, "seed": 1},
        default_swing_path(), np.linspace(0, 0.04, 3), "trial.json", reference_participant,
        Formulation(torque_knot_interval=None, gain_bounds={"P1": (-2.0, 2.0)}),
        StartStrategy(fixed_gain_stage=False))
    path = result.save(tmp_path / "r.json")
    loaded = IdentificationResult.load(path)
    assert json.dumps(loaded.to_dict(), indent=1) == path.read_text()
    assert loaded.formulation == result.formulation and loaded.strategy == result.strategy
    assert loaded.participant == reference_participant
    assert loaded.best.seed == 1 and loaded.best.q.shape == (3, 9)
    assert np.isnan(loaded.starts[1].objective)
    with pytest.raises(InputError, match="version"):
        IdentificationResult.from_dict(result.to_dict() | {"version": 99})


def test_settings_validate_and_fill_gain_bounds():
    from pinid.gains import GAIN_BOUNDS
    from pinid.identification import Formulation, StartStrategy

    formulation = Formulation(gain_bounds={"Kp_hip": (600, 4000)})
    assert formulation.gain_bounds == {**GAIN_BOUNDS, "Kp_hip": (600.0, 4000.0)}
    for bad in ({"torque_knot_interval": 0}, {"contact_margin_bw": 0.5}, {"tracked": (3, 3)},
                {"tracked": (9,)}, {"tracking_weight": 0.0}, {"gain_bounds": {"P3": (0, 1)}},
                {"gain_bounds": {"P1": (1.0, -1.0)}}):
        with pytest.raises(InputError, match=next(iter(bad))):
            Formulation(**bad)
    with pytest.raises(InputError, match="stage0_cutoff_hz"):
        StartStrategy(stage0_cutoff_hz=0.0)


def test_synthetic_and_identification_share_the_torque_knots():
    """Synthetic truths lie in the identified model class only if both use the same knots."""
    from pinid.identification import Formulation
    from pinid.synthetic import SyntheticSettings

    assert SyntheticSettings().torque_knot_interval == Formulation().torque_knot_interval
    assert (SyntheticSettings().torque_knots_at_phase_changes
            == Formulation().torque_knots_at_phase_changes)
    with pytest.raises(InputError, match="belt_speed_mps"):
        SyntheticSettings(belt_speed_mps=3.0)


def test_named_residual_noise_selects_rows_by_name():
    import casadi as ca

    from pinid.collocation import LeastSquares, ResidualTerm

    x = ca.SX.sym("x", 5)
    squares = LeastSquares.of([ResidualTerm("prior", 4.0, x[:2]),
                               ResidualTerm("unused", 0.0, x),
                               ResidualTerm("data", 0.25, x[2:])])
    assert squares.rows == {"prior": slice(0, 2), "data": slice(2, 5)}
    assert squares.noise({"data": 2.0}).tolist() == [0.0, 0.0, 1.0, 1.0, 1.0]
    value = ca.Function("f", [x], [squares.f - ca.sumsqr(squares.residuals)])(np.arange(5.0))
    assert float(value) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="repeat"):
        LeastSquares.of([ResidualTerm("a", 1.0, x), ResidualTerm("a", 1.0, x)])


def test_command_line_defaults_come_from_the_settings():
    from pinid.cli import build_parser
    from pinid.identification import Formulation
    from pinid.synthetic import SyntheticSettings

    parser = build_parser()
    identify_args = parser.parse_args(["identify", "t.json", "-o", "r.json"])
    assert identify_args.torque_knots == Formulation().torque_knot_interval
    synth_args = parser.parse_args(["synth", "--participant", "F1", "-o", "t.json"])
    settings = SyntheticSettings()
    assert (synth_args.speed, synth_args.duration, synth_args.seed, synth_args.noise_deg,
            synth_args.belt_std) == (settings.belt_speed_mps, settings.duration_s, settings.seed,
                                     settings.noise_deg, settings.belt_std_mps)
    from pinid.cli.identify import formulation_from_args

    paper = formulation_from_args(parser.parse_args(
        ["identify", "t.json", "--torque-knots", "1", "--no-contact-constraints", "-o", "r"]))
    assert paper.torque_knot_interval == 1 and paper.contact_margin_bw is None
    assert formulation_from_args(identify_args).torque_knots_at_phase_changes
    smooth = formulation_from_args(parser.parse_args(["identify", "t.json", "--no-phase-knots",
                                                      "-o", "r"]))
    assert not smooth.torque_knots_at_phase_changes
    from backends.ipopt import IpoptBackend
    from backends.polish import PolishedBackend
    from pinid.cli.identify import backend_from_args

    assert isinstance(backend_from_args(identify_args), PolishedBackend)  # the default
    full = backend_from_args(parser.parse_args(["identify", "t.json", "--full-solve", "-o", "r"]))
    assert isinstance(full, IpoptBackend) and "acceptable_tol" not in full.ipopt_options
    sqp = backend_from_args(parser.parse_args(["identify", "t.json", "--backend", "sqp-osqp",
                                               "-o", "r"]))
    assert sqp.name == "sqp-osqp" and not isinstance(sqp, PolishedBackend)


def test_start_gains_informed_random_and_truth(monkeypatch):
    """The default starts are the informed estimate and copies perturbed around it; random
    leaves the seeded uniform draw to each start; truth needs a trial that stores one."""
    from types import SimpleNamespace

    import pinid.identification.informed as informed
    from pinid.cli.identify import STARTS_FROM as CLI_STARTS_FROM
    from pinid.identification import STARTS_FROM, Formulation, start_gains

    assert CLI_STARTS_FROM == STARTS_FROM
    estimate = Gains(0.8, 0.9, 1200.0, 200.0, 900.0, 150.0)
    monkeypatch.setattr(informed, "informed_gains", lambda *a, **k: SimpleNamespace(
        gains=estimate, summary=lambda: {"gains": estimate.to_dict()}))
    trial = SimpleNamespace(truth={"gains": Gains().to_dict()})
    chosen, summary = start_gains(trial, None, None, 4, 7, "informed", Formulation())
    assert chosen[0] == estimate and summary == {"gains": estimate.to_dict()}
    again, _ = start_gains(trial, None, None, 4, 7, "informed", Formulation())
    assert again == chosen and len({g.Kp_knee for g in chosen}) == 4
    bounds = Formulation().gain_bounds
    for gains in chosen:
        for name, (low, high) in bounds.items():
            assert low <= getattr(gains, name) <= high
        assert (gains.P1, gains.P2) == (estimate.P1, estimate.P2)  # copies vary the PD gains
    assert start_gains(trial, None, None, 3, 1, "random", Formulation()) == (None, None)
    truth, _ = start_gains(trial, None, None, 2, 1, "truth", Formulation())
    assert truth[0] == Gains()
    with pytest.raises(InputError, match="truth"):
        start_gains(SimpleNamespace(truth={}), None, None, 2, 1, "truth", Formulation())
    with pytest.raises(InputError, match="starts_from"):
        start_gains(trial, None, None, 2, 1, "sideways", Formulation())


@pytest.mark.parametrize("raw", [False, True])
def test_stage0_tracks_the_low_passed_or_the_raw_data(monkeypatch, raw):
    from _study_data import fabricated_trial

    from pinid.identification import StartStrategy, start

    trial = fabricated_trial("F1", 2.0, 1.2, seed=1)
    seen = {}

    def staged(trial_, tracked, *args):
        seen["tracked"] = tracked
        return (None, None, None, 0)

    monkeypatch.setattr(start, "initial_guess", lambda *args: (None, None, None))
    monkeypatch.setattr(start, "staged_start", staged)
    monkeypatch.setattr(start, "closed_loop_problem", lambda *args, **kwargs: "problem")
    start.identification_problem(trial, None, None, initial_gains=Gains(),
                                 strategy=StartStrategy(stage0_tracks_raw=raw))
    low_passed = start.lowpass(trial.q, trial.sample_rate_hz, 6.0)
    expected = trial.q if raw else low_passed
    np.testing.assert_allclose(seen["tracked"].q, expected, rtol=0, atol=1e-12)
    assert not np.allclose(trial.q, low_passed, atol=1e-6)  # the two targets differ


def test_unrecovered_gains_tolerances_standard_errors_and_bounds():
    from pinid.gains import unrecovered_gains

    truth = {"P1": 0.7, "P2": 0.85, "Kp_hip": 1200.0, "Kd_hip": 150.0, "Kp_knee": 800.0,
             "Kd_knee": 120.0}
    errors = {"P1": 0.005, "P2": 0.003, "Kp_hip": 200.0, "Kd_hip": 20.0, "Kp_knee": 200.0,
              "Kd_knee": 30.0}
    assert unrecovered_gains(truth, errors, truth) == []
    close = {**truth, "P1": 0.7 * 1.019, "Kp_hip": 1200 + 590.0, "Kd_knee": 120 + 89.0}
    assert unrecovered_gains(close, errors, truth) == []
    far = {**truth, "P2": 0.85 * 1.021, "Kp_hip": 1200 + 610.0}
    assert unrecovered_gains(far, errors, truth) == ["P2", "Kp_hip"]
    # on (or within 1 % of the range of) a bound: not judged; no standard error: missed
    assert unrecovered_gains({**truth, "Kp_knee": 500.0, "Kd_hip": 109.0}, errors, truth) == []
    assert unrecovered_gains(truth, {**errors, "Kd_hip": None}, truth) == ["Kd_hip"]
