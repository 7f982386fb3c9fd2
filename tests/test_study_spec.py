"""The study file: the Table-1 cohort, writing and reading it back, validation, keys."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from pinid.errors import InputError
from pinid.study import load_study, study_from_dict, study_toml, table1_study, write_study
from pinid.study.cohort import paper_periods
from pinid.study.plan import make_plan, start_seed
from pinid.study.spec import Period


def test_the_table1_cohort_has_nine_participants_at_three_speeds_and_s5_periods():
    study = table1_study()
    assert [p for p in study.participants] == ["F1", "F2", "F3", "F4", "M1", "M2", "M3",
                                               "M4", "M5"]
    assert study.participants["M5"].mass_kg == 92.0 and study.participants["F2"].sex == "female"
    assert sorted({t.speed_mps for t in study.trials}) == [0.8, 1.2, 1.6]
    assert len(study.trials) == 27 and study.start_count == 27 * 3 * 10
    assert study.periods == (Period(0, 10), Period(0, 20), Period(20, 30))
    assert study.duration_s == 30.0


def test_true_gains_follow_the_paper_trends_and_stay_inside_the_bounds():
    study = table1_study()
    by_speed = {v: [t.gains for t in study.trials if t.speed_mps == v] for v in (0.8, 1.2, 1.6)}
    mean = {v: {g: sum(x[g] for x in gains) / len(gains) for g in ("P1", "P2")}
            for v, gains in by_speed.items()}
    assert mean[1.2]["P1"] == pytest.approx(0.7, abs=0.03)
    assert mean[1.2]["P2"] == pytest.approx(0.85, abs=0.04)
    assert mean[0.8]["P1"] < mean[1.2]["P1"] < mean[1.6]["P1"]  # rises slightly
    assert mean[1.6]["P1"] - mean[0.8]["P1"] < 0.15
    assert mean[0.8]["P2"] > mean[1.2]["P2"] > mean[1.6]["P2"]  # falls
    bounds = {"Kp_hip": (500, 5000), "Kd_hip": (100, 1000), "Kp_knee": (500, 5000),
              "Kd_knee": (100, 1000)}
    for trial in study.trials:
        for gain, (low, high) in bounds.items():
            assert low < trial.gains[gain] < high
    assert table1_study() == study  # reproducible
    assert table1_study(seed=2) != study


def test_a_written_study_reads_back_equal_and_is_commented(tmp_path):
    study = table1_study(participants=["F1", "M5"], speeds_mps=[1.2], starts=3)
    path = write_study(study, tmp_path / "study.toml")
    text = path.read_text()
    assert text.startswith("# pinid study file") and "TRUE gains" in text
    assert load_study(path) == study
    assert tomllib.loads(text)["trials"][1]["gains"]["P1"] == study.trials[1].gains["P1"]


def test_an_edited_truth_is_used(tmp_path):
    study = table1_study(participants=["F1"], speeds_mps=[1.2])
    text = study_toml(study).replace(f"P1 = {study.trials[0].gains['P1']}", "P1 = 0.612")
    (tmp_path / "s.toml").write_text(text)
    assert load_study(tmp_path / "s.toml").trials[0].gains["P1"] == 0.612


def _data(**changes):
    data = tomllib.loads(study_toml(table1_study(participants=["F1"], speeds_mps=[1.2])))
    for dotted, value in changes.items():
        *path, last = dotted.split("__")
        node = data
        for key in path:
            node = node[int(key)] if key.isdigit() else node[key]
        if value is None:
            del node[last]
        else:
            node[last] = value
    return data


@pytest.mark.parametrize(("changes", "field"), [
    ({"study__starts": 0}, "study.starts"),
    ({"study__seed": -1}, "study.seed"),
    ({"study__colour": "red"}, "study.colour"),
    ({"participants__F1__height_m": 3.1}, "participants.F1.height_m"),
    ({"participants__F1__sex": "x"}, "participants.F1.sex"),
    ({"trials__0__participant": "Z9"}, "trials[0].participant"),
    ({"trials__0__speed_mps": 4.0}, "trials[0].speed_mps"),
    ({"trials__0__gains__P2": None}, "trials[0].gains.P2"),
    ({"trials__0__gains__P1": "high"}, "trials[0].gains.P1"),
    ({"trials__0__gains__P1": 0.0}, "trials[0].gains.P1"),
    ({"trials__0__gains__P2": -5.0}, "trials[0].gains.P2"),
    ({"trials__0__gains__Kp_hip": 6000.0}, "trials[0].gains.Kp_hip"),
    ({"trials__0__gains__Kd_knee": -1.0}, "trials[0].gains.Kd_knee"),
    ({"trials__0__file": "nowhere.json"}, "trials[0].gains"),
    ({"synthesis__duration_s": 0.5}, "synthesis.duration_s"),
    ({"synthesis__periodic_gait": "guess"}, "synthesis.periodic_gait"),
    ({"periods": [{"start_s": 0.0, "end_s": 40.0}]}, "periods[0].end_s"),
    ({"periods": [{"start_s": 5.0, "end_s": 5.5}]}, "periods[0].end_s"),
    ({"periods": []}, "periods"),
    ({"identification__homotopy": "yes"}, "identification.homotopy"),
    ({"identification__knots": 5}, "identification.knots"),
    ({"identification__gain_bounds": {"P1": [1.0, 0.5]}}, "identification.gain_bounds.P1"),
    ({"solver__backend": 3}, "solver.backend"),
    ({"trials": []}, "trials"),
])
def test_bad_study_files_name_the_key(changes, field):
    with pytest.raises(InputError) as error:
        study_from_dict(_data(**changes))
    assert error.value.field == field


def test_a_repeated_trial_and_a_missing_file_are_named(tmp_path):
    data = _data()
    data["trials"].append(dict(data["trials"][0]))
    with pytest.raises(InputError, match="repeats F1_1.2"):
        study_from_dict(data)
    data = _data()
    data["trials"] = [{"participant": "S1", "speed_mps": 1.2, "file": "missing.json"}]
    with pytest.raises(InputError) as error:
        study_from_dict(data, tmp_path)
    assert error.value.field == "trials[0].file"


def test_a_study_of_trial_files_keys_the_file_content(tmp_path):
    from _study_data import fabricated_trial

    from pinid.trial import save_trial

    save_trial(fabricated_trial(), tmp_path / "walk.json")
    data = _data()
    data["trials"] = [{"participant": "S1", "speed_mps": 1.2, "file": "walk.json"}]
    data["periods"] = [{"start_s": 0.0, "end_s": 6.0}]
    study = study_from_dict(data, tmp_path)
    assert study.trials[0].file == (tmp_path / "walk.json").resolve()
    first = make_plan(study)
    assert first.trials["S1_1.2"].periodic_key is None and not first.periodic
    save_trial(fabricated_trial(seed=1), tmp_path / "walk.json")
    assert make_plan(study).trials["S1_1.2"].key != first.trials["S1_1.2"].key


def test_keys_change_with_what_determines_the_result_and_only_that():
    study = table1_study(participants=["F1", "M5"], speeds_mps=[0.8, 1.2], starts=2)
    plan = make_plan(study)
    assert len(plan.starts) == 24 and len({s.key for s in plan.starts}) == 24
    assert len(plan.periodic) == 4
    renamed = make_plan(dataclasses.replace(study, name="other"))
    assert renamed.starts == plan.starts  # a name changes no result
    solver = make_plan(dataclasses.replace(study, backend_options={"max_iter": 50}))
    assert solver.trials == plan.trials  # the trials are synthesized the same way
    assert not {s.key for s in solver.starts} & {s.key for s in plan.starts}
    noise = make_plan(dataclasses.replace(study, noise_deg=1.0))
    assert noise.periodic.keys() == plan.periodic.keys()
    assert all(noise.trials[t].key != plan.trials[t].key for t in plan.trials)
    assert start_seed(1, "F1_0.8", 0) == plan.starts[0].seed
    assert start_seed(1, "F1_0.8", 0) != start_seed(1, "F1_1.2", 0)
    # every period of a trial starts from the same seeds
    seeds = {(s.trial_id, s.period_index): [] for s in plan.starts}
    for s in plan.starts:
        seeds[(s.trial_id, s.period_index)].append(s.seed)
    assert seeds[("F1_0.8", 0)] == seeds[("F1_0.8", 2)]
    assert paper_periods(2.0) == (Period(0, 2), Period(0, 4), Period(4, 6))


def test_the_cli_writes_a_study_and_names_bad_input_in_one_line(tmp_path, capsys):
    from pinid.cli import main

    assert main(["study", "init", "--participants", "F1", "--speeds", "1.2", "--no-periods",
                 "--starts", "3", "-o", str(tmp_path / "s.toml")]) == 0
    assert "1 trials × 1 periods × 3 starts = 3 starts" in capsys.readouterr().out
    assert load_study(tmp_path / "s.toml").starts == 3
    assert main(["study", "init", "--participants", "X1", "-o", str(tmp_path / "x.toml")]) == 2
    assert "participants: 'X1' is not in Table 1" in capsys.readouterr().err
    assert main(["study", "run", str(tmp_path / "none.toml"), "--out", str(tmp_path)]) == 2
    assert "none.toml does not exist" in capsys.readouterr().err
    assert main(["study", "report", str(tmp_path), "-o", str(tmp_path / "r")]) == 2
    assert "holds no study results" in capsys.readouterr().err


def test_the_study_package_and_its_cli_import_no_dask_matplotlib_or_pandas():
    import subprocess
    import sys

    # (pinid.cli as a whole imports pandas through the SLIP pipeline's libraries)
    code = ("import sys, argparse, pinid.study, pinid.cli.study; "
            "pinid.cli.study.add_parser(argparse.ArgumentParser().add_subparsers()); "
            "print(sorted(m for m in ('dask', 'distributed', 'matplotlib', 'pandas') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
