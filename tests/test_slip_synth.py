"""Synthetic walkers: truth, stability, data file, linear recovery of K."""

import numpy as np
import pytest
from _slip_data import small_data

from pinid.slip.errors import SlipInputError
from pinid.slip.methods import LinearStepController
from pinid.slip.synth import SynthConfig, SynthData, closed_loop


@pytest.fixture(scope="module")
def data():
    return small_data()


def test_truth_shapes_and_stability(data):
    S = data.n_subjects
    assert data.truth["K"].shape == (S, 2, 5)
    assert data.truth["J"].shape == (S, 3, 5)
    assert data.truth["z_star"].shape == (S, 5)
    # gaits near Table 1, unstable with fixed inputs, stabilised by the true controller
    assert np.all(np.abs(data.truth["z_star"][:, 3] - 28.32) < 15)
    assert np.all(np.abs(data.truth["z_star"][:, 4] - 1.245) < 0.1)
    assert np.all(data.truth["open_loop_radius"] > 1.0)
    assert np.all(data.truth["closed_loop_radius"] < 0.9)
    for s in range(S):
        M = closed_loop(data.truth["A_full"][s], data.truth["B"][s], data.truth["K"][s])
        assert np.max(np.abs(np.linalg.eigvals(M))) == pytest.approx(
            data.truth["closed_loop_radius"][s], rel=1e-9)


def test_held_out_fraction_and_spreads(data):
    for s in range(data.n_subjects):
        m = data.subject == s
        assert data.test[m].mean() == pytest.approx(0.10, abs=0.01)
        sd = data.z_minus[m].std(axis=0)
        # within-subject spreads of the order of the paper's (xdot ~ 0.03, ydot ~ 0.01)
        assert 0.005 < sd[0] < 0.05 and 0.003 < sd[2] < 0.04
        assert 0.003 < sd[4] < 0.05  # alpha spans about ±0.02 rad
    assert 0.8 < data.l0.min() and data.l0.max() < 1.1


def test_linear_method_recovers_true_K_within_5_percent(data):
    for s in range(data.n_subjects):
        Qm, Um, Qp, Up = data.subject_data(s, "train")
        est = LinearStepController().fit(Qm, Um, Qp, Up)
        Kt = data.truth["K"][s]
        rel = np.linalg.norm(est.K_ - Kt) / np.linalg.norm(Kt)
        assert rel < 0.05, (s, rel)


def test_save_load_roundtrip(data, tmp_path):
    p = data.save(tmp_path / "d.npz")
    d2 = SynthData.load(p)
    np.testing.assert_array_equal(d2.z_minus, data.z_minus)
    np.testing.assert_array_equal(d2.test, data.test)
    np.testing.assert_array_equal(d2.truth["K"], data.truth["K"])
    assert d2.meta["config"]["steps"] == 200
    assert not list(tmp_path.glob("*.tmp*"))


def test_load_rejects_bad_files(tmp_path):
    with pytest.raises(SlipInputError, match="data file"):
        SynthData.load(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(SlipInputError, match="data file"):
        SynthData.load(bad)
    np.savez(tmp_path / "partial.npz", subject=np.zeros(3))
    with pytest.raises(SlipInputError, match="missing"):
        SynthData.load(tmp_path / "partial.npz")


@pytest.mark.parametrize("kw,field", [({"subjects": 0}, "subjects"), ({"steps": 5}, "steps"),
                                      ({"test_fraction": 0.9}, "test_fraction")])
def test_config_validation(kw, field):
    with pytest.raises(SlipInputError) as ei:
        SynthConfig(**kw).validate()
    assert ei.value.field == field
