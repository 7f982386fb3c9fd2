"""SLIP model and periodic gaits: the issue's reference numbers."""

import math

import numpy as np
import pytest

from pinid.slip.errors import SlipInputError
from pinid.slip.gait import jacobians, reference_gait, table1_gait
from pinid.slip.model import SlipUnits, energy, step


@pytest.fixture(scope="module")
def ref():
    return reference_gait()


def test_reference_fixed_point(ref):
    # k = 14 kN/m, alpha = 69 deg, m = 80 kg, l0 = 1 m, E = 816 J
    assert ref.Q[0] == pytest.approx(0.3502, abs=1e-3)
    assert ref.Q[1] == pytest.approx(0.9708, abs=1e-3)
    assert abs(ref.Q[2]) < 1e-3
    assert ref.residual < 1e-9


def test_reference_eigenvalues(ref):
    mags = np.sort(np.abs(ref.eigenvalues))
    # one neutral eigenvalue from energy conservation, the others |lambda| ~ 0.978
    assert mags[-1] == pytest.approx(1.0, abs=1e-4)
    assert ref.spectral_radius == pytest.approx(0.978, abs=1e-2)
    assert ref.stable


def test_reference_energy_in_si(ref):
    u = SlipUnits(m=80.0, l0=1.0, g=9.81)
    assert float(u.energy_si(ref.E)) == pytest.approx(816.0, rel=1e-9)
    assert float(u.stiffness_si(ref.U[0])) == pytest.approx(14000.0, rel=1e-12)
    assert float(u.velocity_si(ref.Q[0])) == pytest.approx(0.3502 * math.sqrt(9.81), abs=5e-3)


def test_table1_gait_exists_but_unstable():
    g = table1_gait()
    assert g.U == pytest.approx([28.32, 1.245])
    assert g.residual < 1e-9
    assert g.Q[0] == pytest.approx(0.321, abs=1e-9)
    assert 0.9 < g.Q[1] < 1.0
    assert not g.stable
    assert g.spectral_radius > 1.05


def test_energy_conserved_over_a_step(ref):
    k, a = ref.U
    Q0 = ref.Q + np.array([0.01, -0.002, 0.003])
    r = step(Q0, k, 1.1 * k, a + 0.01)
    assert r.ok
    # the new leg is unloaded at touchdown, so changing its stiffness keeps the energy
    assert energy(r.Q, 1.1 * k) == pytest.approx(energy(Q0, k), abs=1e-8)


def test_jacobian_alpha_minus_column_zero_and_B_nonzero(ref):
    A, B = jacobians(ref.z)
    assert A.shape == (3, 5) and B.shape == (3, 2)
    assert np.all(A[:, 4] == 0)
    assert np.linalg.norm(B) > 0.1


@pytest.mark.parametrize(
    "Q,k1,k2,a,reason",
    [
        ([-0.1, 0.97, 0.0], 17.8, 17.8, 1.2, "reversal"),
        ([0.35, 0.90, 0.0], 17.8, 17.8, 1.4, "touchdown_impossible"),
        ([0.35, 1.01, 0.0], 17.8, 17.8, 1.2, "flight"),
        ([0.02, 0.97, 0.0], 17.8, 17.8, 1.2, "leading_liftoff"),
        ([1.5, 0.97, 0.0], 17.8, 17.8, 1.2, "flight"),
    ],
)
def test_falls_are_reported_not_raised(Q, k1, k2, a, reason):
    r = step(Q, k1, k2, a)
    assert not r.ok and r.Q is None
    assert r.fall == reason


@pytest.mark.parametrize(
    "args,field",
    [
        (([0.3, 0.9], 10, 10, 1.2), "Q"),
        (([0.3, np.nan, 0.0], 10, 10, 1.2), "Q"),
        (([0.3, 0.9, 0.0], -1, 10, 1.2), "k_stance"),
        (([0.3, 0.9, 0.0], 10, 0, 1.2), "k_next"),
        (([0.3, 0.9, 0.0], 10, 10, 2.0), "alpha"),
    ],
)
def test_bad_input_raises_typed_error(args, field):
    with pytest.raises(SlipInputError) as ei:
        step(*args)
    assert ei.value.field == field
    assert "expected" in str(ei.value)
