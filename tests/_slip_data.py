"""Small shared SLIP datasets for the tests (built once per test session)."""

import functools

from pinid.slip.synth import SynthConfig, synthesize


@functools.cache
def small_data(subjects=3, steps=200, seed=3):
    return synthesize(SynthConfig(subjects=subjects, steps=steps, seed=seed), workers=2)


@functools.cache
def small_study():
    from pinid.slip.pipeline import run_study

    return run_study(small_data(), n_bootstrap=200, workers=2)
