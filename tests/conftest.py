"""Shared fixtures."""

from __future__ import annotations

import pytest

from pinid import Participant, write_urdf


@pytest.fixture(scope="session")
def reference_participant() -> Participant:
    """The gait2d reference body: 1.80 m, 75 kg."""
    return Participant(height_m=1.80, mass_kg=75.0, name="S1", sex="male")


@pytest.fixture(scope="session")
def reference_urdf(tmp_path_factory, reference_participant) -> str:
    path = tmp_path_factory.mktemp("urdf") / "s1.urdf"
    write_urdf(reference_participant, path)
    return str(path)
