"""pinid's side of ``bench/peers.py`` (opty's Park 2004 standing-balance identification).

opty itself is a bench dependency only, so its side is not run here; its numbers enter as
references. ``OPTY_STATES`` are opty 1.5.0's simulated states (the example's SymPy model, pydy,
``odeint``) at nodes 50 and 100 of a 101-node, 1-s trial from legacy NumPy seed 0, written by
the bench's opty script (``OPTY_SCRIPT 101 1.0 0``). pinid's URDF model on its prismatic
platform root reproduces them to 3.4e-7 (``odeint``'s tolerance); a 1 % heavier torso moves
them by 9.5e-4, so the 1e-5 tolerance tells the two models apart from a 1 % error in one
parameter.

The identification runs on the same draws with the noise switched off, so only the midpoint
rule's discretisation error separates the identified gains from the truth: at 101 nodes over
1 s (h = 0.01 s) the largest error is 1.4 % (k_10, the weakest gain), the rest are within
0.6 %. With the example's noise the gains of so short a trial are 20-100 % off, which tests
nothing. The whole file runs in a few seconds.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench" / "peers.py"

OPTY_STATES = np.array([
    [-0.01699958198249308, 0.01367649730199525, -0.1667222571641672, 0.181261863080869],
    [-0.00347793699123325, 0.0298550553028228, -0.33139429913581103, 0.6673942496351959],
])
"""opty's θ_a, θ_h (rad), ω_a, ω_h (rad/s) at nodes 50 and 100 (see the module doc)."""


@pytest.fixture(scope="module")
def peers():
    spec = importlib.util.spec_from_file_location("bench_peers", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_peers"] = module
    spec.loader.exec_module(module)
    return module


def test_simulated_states_match_opty(peers):
    data = peers.simulate_data(101, 1.0, seed=0)
    assert np.abs(data.x[[50, 100]] - OPTY_STATES).max() < 1e-5
    # The measured states carry the example's 0.25° noise on top.
    noise = data.x_meas - data.x
    assert 0.8 * peers.MEASUREMENT_NOISE_STD < noise.std() < 1.2 * peers.MEASUREMENT_NOISE_STD


def test_mass_matrix_is_the_two_link_pendulum(peers):
    body = peers.Park2004Body()
    functions = peers.model_functions(body)
    hip = 0.3
    mass = np.array(functions.crba(np.array([0.0, 0.1, hip])))[1:, 1:]
    leg, d_l, d_t = body.leg_length_m, body.leg_com_m, body.torso_com_m
    m_l, m_t, i_l, i_t = (body.leg_mass_kg, body.torso_mass_kg, body.leg_inertia_kgm2,
                          body.torso_inertia_kgm2)
    coupling = i_t + m_t * (d_t**2 + leg * d_t * np.cos(hip))
    ankle = i_l + m_l * d_l**2 + i_t + m_t * (leg**2 + d_t**2 + 2 * leg * d_t * np.cos(hip))
    expected = np.array([[ankle, coupling], [coupling, i_t + m_t * d_t**2]])
    np.testing.assert_allclose(mass, expected, rtol=1e-12)


def test_identification_recovers_the_gains_without_noise(peers):
    data = peers.simulate_data(101, 1.0, seed=0, noise=False)
    result = peers.identify(data, options=peers.IPOPT_OPTIONS)
    assert result["converged"], result["status"]
    error = np.abs(np.array(result["gains"]) / peers.TRUE_GAINS.ravel() - 1)
    assert error.max() < 0.02, error
    assert np.sort(error)[-2] < 0.01, error
    # The example's start: the scaled gains' guess S ∘ K_true lies above their bound of 1.
    assert (data.initial_guess[-8:] > 1).all()


def test_bad_nodes_is_a_one_line_usage_error(peers, capsys):
    with pytest.raises(SystemExit) as exit_info:
        peers.main(["--pinid-only", "--nodes", "2"])
    assert exit_info.value.code == 2
    message = capsys.readouterr().err.strip().splitlines()[-1]
    assert message.endswith("--nodes: 2 is fewer than 3")


def test_pinid_only_run_prints_the_table(peers, tmp_path, capsys):
    target = tmp_path / "result.json"
    code = peers.main(["--pinid-only", "--nodes", "101", "--duration", "1", "--repeat", "1",
                       "--workdir", str(tmp_path), "--json", str(target)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "101 nodes over 1 s" in printed and "IPOPT iterations" in printed
    assert (tmp_path / "park2004_data.npz").is_file()
    stored = json.loads(target.read_text())
    assert stored["opty"] is None and stored["pinid"]["converged"]
    assert stored["pinid"]["unknowns"] == 4 * 101 + 8
    assert stored["pinid"]["constraints"] == 4 * 100
