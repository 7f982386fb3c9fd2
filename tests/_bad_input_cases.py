"""Tables of bad inputs for tests/test_bad_input.py: fields × bad values, generated.

Each case is ``(id, mutation, field)``: the mutation turns a valid file into a bad one and
``field`` is the text the one-line error must contain (the field or the file it names).
"""

from __future__ import annotations

import json
import math

import numpy as np

from pinid.anthropometry import Participant
from pinid.gains import GAIN_NAMES
from pinid.trial import COORDINATE_COLUMNS, EVENT_KINDS, REQUIRED_COLUMNS, GaitEvents, Trial

DELETE = object()
"""Mutation value: remove the key."""

SAMPLES = 51  # 1 s at 50 Hz
EVENTS = {"r": ([0.05, 0.85], [0.45, 0.95]), "l": ([0.5, 0.95], [0.1, 0.9])}


def valid_trial_data() -> dict:
    """A valid synthetic-looking trial (1 s at 50 Hz) with every truth part pinid reads."""
    from pinid.contact import ContactParameters
    from pinid.swing_path import default_swing_path

    t = np.round(np.linspace(0.0, 1.0, SAMPLES), 6)
    w = 2 * np.pi / 1.1
    q = np.zeros((SAMPLES, 9))
    q[:, 0], q[:, 1], q[:, 2] = 0.02 * np.sin(w * t), 0.9 + 0.02 * np.cos(2 * w * t), 0.05
    for base, phase in ((3, 0.0), (6, np.pi)):
        q[:, base] = 0.35 * np.sin(w * t + phase)
        q[:, base + 1] = 0.5 + 0.4 * np.sin(w * t + phase + 1.2)
        q[:, base + 2] = 0.15 * np.sin(w * t + phase)
    q = np.round(q, 4)  # short numbers: the files are written and parsed for every case
    events = {s: GaitEvents(np.array(hs), np.array(to)) for s, (hs, to) in EVENTS.items()}
    truth = {"gains": {"P1": 0.7, "P2": 0.85, "Kp_hip": 1200.0, "Kd_hip": 150.0,
                       "Kp_knee": 800.0, "Kd_knee": 120.0},
             "noise_deg": 0.5, "seed": 1, "swing_path": default_swing_path().to_dict(),
             "q": q, "v": np.zeros((SAMPLES, 9)), "tau": np.zeros((SAMPLES, 6)),
             "grf": {"time_s": t, "forces": np.zeros((SAMPLES, 8))},
             "contact": ContactParameters().to_dict(), "kind": "test"}
    belt = np.round(1.2 + 0.1 * np.sin(2 * np.pi * t), 4)
    trial = Trial(Participant(1.72, 64.5, "F1", "female"), t, belt, q, events,
                  truth=truth, name="valid")
    return json.loads(json.dumps(trial.to_dict()))


def mutate(data: dict, path: tuple, value) -> dict:
    """A copy of ``data`` with ``value`` at ``path`` (keys and indices; DELETE removes)."""
    data = json.loads(_text(data))  # a deep copy, faster than copy.deepcopy
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is DELETE:
        del node[path[-1]]
    elif callable(value):
        node[path[-1]] = value(node[path[-1]])
    else:
        node[path[-1]] = value
    return data


_LAST: list = [None, ""]


def _text(data: dict) -> str:
    """``data`` as JSON, kept for the (unchanging) valid data every case starts from."""
    if _LAST[0] is not data:
        _LAST[:] = [data, json.dumps(data)]
    return _LAST[1]


def _set(path: tuple, value):
    return lambda data: mutate(data, path, value)


NAN, INF = math.nan, math.inf


def _column_cases():
    element = [("string", "1.0"), ("true", True), ("null", None), ("nested", [0.5]),
               ("nan", NAN), ("inf", INF), ("minus-inf", -INF)]
    whole = [("scalar", 1.0), ("object", {}), ("string", "abc"), ("missing", DELETE),
             ("empty", [])]
    for column in REQUIRED_COLUMNS:
        for name, value in element:
            yield f"{column}-{name}", _set(("columns", column, 3), value), column
        for name, value in whole:
            yield f"{column}-whole-{name}", _set(("columns", column), value), column
        if column != "time_s":
            yield f"{column}-short", _set(("columns", column), lambda v: v[:-1]), column
    every_column_empty = {name: [] for name in REQUIRED_COLUMNS}
    yield "columns-all-empty", _set(("columns",), every_column_empty), "columns: are all empty"
    yield "time-too-short", _set(("columns",), lambda c: {n: v[:2] for n, v in c.items()}), \
        "columns.time_s: has 2 samples"


def _range_cases():
    time = ("columns", "time_s")
    yield "time-in-ms", _set(time, lambda v: [1000 * x for x in v]), "time_s"
    yield "time-in-minutes", _set(time, lambda v: [x / 60 for x in v]), "time_s"
    yield "time-at-1000-hz", _set(time, lambda v: [x / 20 for x in v]), "time_s"
    yield "time-off-grid", _set((*time, 25), lambda x: x + 0.01), "time_s"
    yield "time-reversed", _set(time, lambda v: v[::-1]), "time_s"
    yield "time-repeated", _set((*time, 5), lambda x: x - 0.02), "time_s"
    yield "time-huge-offset", _set(time, lambda v: [x + 1e300 for x in v]), "time_s"
    for value in (-1.2, -0.01, 3.5, 100.0, 1e300):
        constant = _set(("columns", "belt_speed_mps"), lambda v, x=value: [x] * len(v))
        yield f"belt-{value:g}", constant, "belt_speed_mps"
    for column, values in (("pelvis_x_m", (1e4, -1e4, 1e300)),
                           ("pelvis_z_m", (-0.1, 0.0, 10.0, 1e300))):
        for value in values:
            yield f"{column}-{value:g}", _set(("columns", column, 7), value), column
    for column in COORDINATE_COLUMNS[2:]:
        for value in (100.0, -100.0, 1e300, 60.0, -7.0):
            yield f"{column}-{value:g}", _set(("columns", column, 7), value), column


def _event_cases():
    bad = [("nested", [[0.5]]), ("scalar", 0.5), ("string", "0.5"), ("string-item", ["0.5"]),
           ("true-item", [True]), ("null-item", [None]), ("nan-item", [NAN]),
           ("before-start", [-1.0]), ("after-end", [99.0]), ("object", {}), ("null", None)]
    for side in ("r", "l"):
        for kind_index, kind in enumerate(EVENT_KINDS):
            label = f"events.{side}.{kind}"
            for name, value in bad:
                yield f"{label}-{name}", _set(("events", side, kind), value), label
            valid = EVENTS[side][kind_index]
            yield f"{label}-unsorted", _set(("events", side, kind), valid[::-1]), label
            yield f"{label}-repeated", _set(("events", side, kind), [valid[0], *valid]), label
            yield f"{label}-missing", _set(("events", side, kind), DELETE), f"events.{side}"
        strikes, offs = EVENTS[side]
        yield f"{side}-strike-equals-toe-off", _set(("events", side, "toe_off_s"),
                                                    [strikes[0], offs[1]]), f"events.{side}"
        yield f"{side}-two-strikes", _set(("events", side, "heel_strike_s"),
                                          sorted([*strikes, offs[0] + 0.05])), f"events.{side}"
        yield f"{side}-two-toe-offs", _set(("events", side, "toe_off_s"),
                                           sorted([*offs, strikes[0] + 0.05])), f"events.{side}"
        yield f"{side}-no-events", _set(("events", side), {"heel_strike_s": [],
                                                           "toe_off_s": []}), f"events.{side}"
        yield f"{side}-extra-key", _set(("events", side, "mid_stance_s"), [1.0]), f"events.{side}"
        yield f"{side}-list", _set(("events", side), [[0.1], [0.2]]), f"events.{side}"
        yield f"{side}-missing", _set(("events", side), DELETE), f"events.{side}"
    empty = {"heel_strike_s": [], "toe_off_s": []}
    yield "events-all-empty", _set(("events",), {"r": empty, "l": empty}), "events.r"
    yield "events-missing", _set(("events",), DELETE), "events"
    yield "events-list", _set(("events",), []), "events"
    yield "events-extra-leg", _set(("events", "x"), {"heel_strike_s": [], "toe_off_s": []}), \
        "events.x"


def _participant_cases():
    values = {
        "height_m": ["1.72", True, None, -1e7, 0, 1e300, NAN, 3.0, [1.7]],
        "mass_kg": ["64", False, None, -5, 0, 1e9, NAN, INF],
        "name": ["", "   ", "a\x00b", "F1\n", "x" * 101, 5, None, ["F1"], "\ud800"],
        "sex": ["robot", 1, None, ""],
        "segment_lengths_m": [[], "thigh", 5, {"tail": 0.3}, {"thigh": -0.4},
                              {"thigh": "0.42"}, {"thigh": True}, {"thigh": 5.0},
                              {"thigh": None}],
    }
    for field, bad in values.items():
        for i, value in enumerate(bad):
            yield f"participant.{field}-{i}", _set(("participant", field), value), \
                f"participant.{field}"
    yield "participant-list", _set(("participant",), []), "participant"
    yield "participant-missing", _set(("participant",), DELETE), "participant"
    yield "participant-unknown", _set(("participant", "age"), 30), "participant"


def _top_level_cases():
    for i, value in enumerate(["other", None, 1, DELETE]):
        yield f"format-{i}", _set(("format",), value), "format"
    for i, value in enumerate(["1", 1.0, True, 2, None, DELETE]):
        yield f"version-{i}", _set(("version",), value), "version"
    yield "unknown-field", _set(("extra",), 1), "extra"
    for i, value in enumerate(["", "a\x07b", 7, "x" * 101, None]):
        yield f"name-{i}", _set(("name",), value), "name"
    for i, value in enumerate([DELETE, [], "x"]):
        yield f"columns-{i}", _set(("columns",), value), "columns"


def _truth_cases():
    cases = {
        (): [[], "x", 5, True],
        ("gains",): [[], "P1", {"Zz": 1.0}],
        ("gains", "P1"): ["0.7", True, NAN, 100.0],
        ("gains", "Kp_hip"): [-5.0, 0.0, 1e6, None],
        ("gains", "Kd_knee"): [-1.0, 0.0, 1e5],
        ("swing_path",): [[], "x", {"forward": [1.0]}, {"forward": [1.0], "lift": [0.0, 0.0]},
                          {"forward": [0.5], "lift": [0.0]}, {"forward": [1.0], "lift": [0.5]},
                          {"forward": ["1"], "lift": [0.0]}],
        ("q",): ["x", [[0.0] * 9] * 3, [[0.0] * 8] * SAMPLES, [[[0.0]] * 9] * SAMPLES],
        ("q", 4): ["row", [0.0] * 10, [NAN] * 9],
        ("v",): [[[0.0] * 8] * SAMPLES, {}],
        ("tau",): [[[0.0] * 9] * SAMPLES, [[INF] * 6] * SAMPLES],
        ("grf",): [[], {"time_s": [0.0]}, {"time_s": [0.0], "forces": [[0.0] * 7]},
                   {"time_s": ["0"], "forces": [[0.0] * 8]},
                   {"time_s": [0.0], "forces": [[NAN] * 8]}],
        ("noise_deg",): [-1.0, "0.5", 100.0],
        ("seed",): [-1, 1.5, "1"],
        ("contact",): [[], {"bogus": 1.0}, {"stiffness_npm": -1.0}],
    }
    for path, values in cases.items():
        label = ".".join(["truth", *(str(p) for p in path if isinstance(p, str))])
        for i, value in enumerate(values):
            yield f"{label}-{i}", _set(("truth", *path), value), label


def trial_cases() -> list[tuple[str, object, str]]:
    """Every bad-trial case: (id, mutation of the valid data, field named by the error)."""
    return [*_column_cases(), *_range_cases(), *_event_cases(), *_participant_cases(),
            *_top_level_cases(), *_truth_cases()]


def _nested(levels: int) -> str:
    return "[" * levels + "]" * levels


def raw_trial_texts(valid: dict) -> list[tuple[str, bytes]]:
    """Files that are not a trial's JSON at all: (id, bytes); the error names the file."""
    text = json.dumps(valid)
    deep_truth = mutate(valid, ("truth", "notes"), json.loads(_nested(40)))
    return [
        ("not-json", b"{not json"),
        ("empty", b""),
        ("binary", b"\xff\xfe\x00\x01"),
        ("deep-100000", _nested(100_000).encode()),
        ("deep-truth-40", json.dumps(deep_truth).encode()),
        ("duplicate-key", text.replace('"format": "pinid-trial"',
                                       '"format": "pinid-trial", "format": "other"').encode()),
        ("json-list", b"[]"),
        ("json-string", b'"pinid-trial"'),
        ("json-null", b"null"),
        ("truncated", text[: len(text) // 2].encode()),
    ]


GAIN_BAD_VALUES = [NAN, INF, -INF, "1", True, None, 1e7, -1e7]
PD_BAD_VALUES = [0.0, -1.0, -1e-9]


def gains_cases():
    for name in GAIN_NAMES:
        values = GAIN_BAD_VALUES + (PD_BAD_VALUES if name.startswith("K") else [11.0, -11.0])
        for i, value in enumerate(values):
            yield f"{name}-{i}", name, value


def slip_valid_arrays(subjects: int = 2, pairs: int = 40) -> dict:
    """A small valid SLIP data file's arrays (as ``SynthData.save`` writes them)."""
    rng = np.random.default_rng(0)
    n = subjects * pairs
    test = np.zeros(n, bool)
    test[::8] = True
    return {
        "subject": np.repeat(np.arange(subjects), pairs),
        "z_minus": rng.normal(size=(n, 5)), "z_plus": rng.normal(size=(n, 5)), "test": test,
        "l0": np.full(subjects, 0.93), "mass": np.full(subjects, 69.0),
        "meta_json": np.array(json.dumps({"format": "pinid.slip.synth", "version": 1})),
        "truth_K": rng.normal(size=(subjects, 2, 5)), "truth_J": rng.normal(size=(subjects, 3, 5)),
        "truth_z_star": rng.normal(size=(subjects, 5)),
    }


def _with(name, value):
    def change(arrays):
        arrays = dict(arrays)
        if value is DELETE:
            del arrays[name]
        else:
            arrays[name] = value(arrays[name]) if callable(value) else value
        return arrays
    return change


def slip_cases():
    """(id, change of the arrays, field named by the error)."""
    yield from ((f"missing-{k}", _with(k, DELETE), "data file") for k in
                ("subject", "z_minus", "z_plus", "test", "l0", "mass", "meta_json"))
    for k in ("z_minus", "z_plus"):
        for name, value in (("inf", INF), ("nan", NAN), ("minus-inf", -INF)):
            yield f"{k}-{name}", _with(k, lambda a, v=value: np.where(
                np.arange(a.size).reshape(a.shape) == 7, v, a)), k
        yield f"{k}-shape", _with(k, lambda a: a[:, :4]), k
        yield f"{k}-strings", _with(k, lambda a: a.astype(str)), k
    yield "subject-float", _with("subject", lambda a: a + 0.5), "subject"
    yield "subject-float-integral", _with("subject", lambda a: a.astype(float)), "subject"
    yield "subject-negative", _with("subject", lambda a: a - 1), "subject"
    yield "subject-too-large", _with("subject", lambda a: a + 1), "subject"
    yield "subject-bool", _with("subject", lambda a: a > 0), "subject"
    yield "subject-2d", _with("subject", lambda a: a[:, None]), "subject"
    yield "subject-no-train", _with("test", lambda a: np.where(np.arange(a.size) < 40, True, a)), \
        "subject"
    yield "subject-no-test", _with("test", lambda a: np.where(np.arange(a.size) < 40, False, a)), \
        "subject"
    yield "test-int", _with("test", lambda a: a.astype(int)), "test"
    for k, values in (("l0", (-0.9, 0.0, 5.0, NAN, INF)), ("mass", (-69.0, 0.0, 1e6, NAN))):
        for value in values:
            yield f"{k}-{value:g}", _with(k, lambda a, v=value: np.full(a.shape, v)), k
        yield f"{k}-2d", _with(k, lambda a: a[:, None]), k
    for name, text in (("list", "[]"), ("number", "5"), ("string", '"x"'), ("invalid", "{no"),
                       ("deep", _nested(100)), ("other-format", '{"format": "x"}'),
                       ("no-format", "{}")):
        yield f"meta-{name}", _with("meta_json", np.array(text)), "meta_json"
    yield "meta-bytes", _with("meta_json", np.array(b"{}")), "meta_json"
    yield "truth-K-shape", _with("truth_K", lambda a: a[:, :1]), "truth_K"
    yield "truth-K-inf", _with("truth_K", lambda a: a * INF), "truth_K"
    yield "truth-J-missing", _with("truth_J", DELETE), "truth_J"
    yield "empty-set", lambda arrays: {**arrays, **{k: arrays[k][:0] for k in
                                                  ("subject", "z_minus", "z_plus", "test")}}, \
        "data file"
    yield "no-subjects", lambda arrays: {**arrays, "l0": arrays["l0"][:0],
                                         "mass": arrays["mass"][:0]}, "data file"
