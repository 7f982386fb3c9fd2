"""backends.fatrop: FATROP on stage-wise NLPs, a clear failure on the others."""

import numpy as np
import pytest

from backends import Status, get_backend
from backends import problems as P
from pinid.errors import InputError
from pinid.identification import identification_backend
from pinid.synthetic import closed_loop_backend


def test_stagewise_cartpole_reaches_the_ipopt_optimum_of_the_implicit_form():
    nodes = 200
    reference = get_backend("ipopt").solve(P.cartpole_swingup(nodes).nlp)
    result = get_backend("fatrop").solve(P.cartpole_swingup_stagewise(nodes).nlp)
    assert reference.converged and result.status is Status.CONVERGED, result.message
    assert result.objective == pytest.approx(reference.objective, rel=1e-6)
    states = np.concatenate([result.x[:-4].reshape(nodes - 1, 9)[:, :4].ravel(), result.x[-4:]])
    implicit = np.concatenate([reference.x[:-4].reshape(nodes - 1, 5)[:, :4].ravel(),
                               reference.x[-4:]])
    np.testing.assert_allclose(states, implicit, atol=1e-5)


def test_an_nlp_that_is_not_stagewise_fails_with_the_reason_and_no_flood(capfd):
    result = get_backend("fatrop").solve(P.cartpole_swingup(300).nlp)
    assert result.status is Status.FAILED
    assert "not stage-wise" in result.message and "previous interval" in result.message
    assert len(capfd.readouterr().err.splitlines()) < 5


@pytest.mark.parametrize("make", [identification_backend, closed_loop_backend])
def test_pinid_refuses_fatrop_for_its_closed_loops(make):
    with pytest.raises(InputError, match="stage-wise") as error:
        make("fatrop")
    assert error.value.field == "backend"
