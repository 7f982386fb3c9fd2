"""Report: tables' columns, statistics recomputed from the saved per-step errors, falls,
ill-posed subjects, identified.json."""

import csv
import json

import numpy as np
import pytest
from _slip_data import small_data, small_study

from pinid.slip.evaluation import (
    METHODS,
    SubjectResult,
    evaluate_subject,
    scaled_mad_outliers,
    statistics,
)
from pinid.slip.pipeline import run_study
from pinid.slip.report import write_report
from pinid.slip.synth import SynthData


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("slip_report")
    study = small_study()
    paths = write_report(study, out)
    return out, study, paths


def read_csv(p):
    with open(p, newline="") as f:
        return list(csv.DictReader(f))


def test_report_files(report):
    out, _, _ = report
    for name in ["table2_thresholds", "table3_model", "table4_controller", "table5_simulation",
                 "table6_falls", "k_errors", "wilcoxon"]:
        assert (out / f"{name}.csv").is_file() and (out / f"{name}.md").is_file()
    for fig in ["fig3_model_errors.png", "fig4_controller_errors.png",
                "fig5_simulation_errors.png", "fig2_threshold_sweep.png"]:
        assert (out / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*tmp*"))


@pytest.mark.parametrize("stem,names,prefix", [
    ("table3_model", ("xdot", "y", "ydot"), "J"),
    ("table4_controller", ("k", "alpha"), "K"),
    ("table5_simulation", ("xdot", "y", "ydot"), "J"),
])
def test_table_columns(report, stem, names, prefix):
    out, _, _ = report
    rows = read_csv(out / f"{stem}.csv")
    expected = ["system", "n", "removed"]
    for v in names:
        expected += [f"{v}_mean", f"{v}_median_abs", f"{v}_std", f"{v}_rmse", f"{v}_t_p"]
    assert list(rows[0].keys()) == expected
    assert [r["system"] for r in rows] == [prefix + s for s in ("L", "O", "S")]
    md = (out / f"{stem}.md").read_text()
    assert "μ" in md and "|μ|" in md and "σ" in md and "RMSE" in md


@pytest.mark.parametrize("test,stem,names", [
    ("model", "table3_model", ("xdot", "y", "ydot")),
    ("controller", "table4_controller", ("k", "alpha")),
    ("simulation", "table5_simulation", ("xdot", "y", "ydot")),
])
def test_statistics_equal_recomputed_from_saved_errors(report, test, stem, names):
    from scipy import stats

    out, _, _ = report
    table = {r["system"][1]: r for r in read_csv(out / f"{stem}.csv")}
    err = read_csv(out / f"errors_{test}.csv")
    for m, lab in zip(METHODS, "LOS", strict=True):
        rows = [r for r in err if r["method"] == m and r["fall"] == ""]
        E = np.array([[float(r[f"e_{v}"]) for v in names] for r in rows])
        kept = np.array([r["kept"] == "1" for r in rows])
        # the saved outlier flags are the 3-scaled-MAD rule applied to the saved errors
        np.testing.assert_array_equal(kept, ~scaled_mad_outliers(E))
        t = table[lab]
        assert int(t["n"]) == kept.sum() and int(t["removed"]) == (~kept).sum()
        for j, v in enumerate(names):
            e = E[kept, j]
            assert float(t[f"{v}_mean"]) == pytest.approx(e.mean(), rel=1e-12, abs=1e-15)
            assert float(t[f"{v}_median_abs"]) == pytest.approx(np.median(np.abs(e)), rel=1e-12)
            assert float(t[f"{v}_std"]) == pytest.approx(e.std(ddof=1), rel=1e-12)
            assert float(t[f"{v}_rmse"]) == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
            assert float(t[f"{v}_t_p"]) == pytest.approx(stats.ttest_1samp(e, 0).pvalue,
                                                         rel=1e-9)


def test_wilcoxon_rows(report):
    out, _, _ = report
    rows = read_csv(out / "wilcoxon.csv")
    assert {(r["a"], r["b"]) for r in rows} == {("linear", "optimized"), ("linear", "sindy"),
                                                ("optimized", "sindy")}
    assert all(0 <= float(r["p"]) <= 1 for r in rows if r["p"] not in ("", "nan"))


def test_identified_json(report):
    out, study, _ = report
    items = json.loads((out / "identified.json").read_text())
    assert len(items) == small_data().n_subjects
    for it, ke in zip(items, study.k_errors, strict=True):
        assert np.shape(it["truth"]["K"]) == (2, 5) and np.shape(it["truth"]["J"]) == (3, 5)
        for m in METHODS:
            assert it[m]["status"] == "ok"
            assert np.shape(it[m]["K"]) == (2, 5) and np.shape(it[m]["J"]) == (3, 5)
            assert it[m]["K_rel_error"] == pytest.approx(ke[m])
        assert it["linear"]["K_rel_error"] < 0.05
        assert len(it["sindy"]["feature_names_K"]) == np.shape(it["sindy"]["coef_K"])[1]


def test_falls_table_matches_counts(report):
    out, study, _ = report
    rows = read_csv(out / "table6_falls.csv")
    for r, m in zip(rows, METHODS, strict=True):
        counts = [len(s.falls[m]) for s in study.results]
        assert [int(r[str(i + 1)]) for i in range(len(counts))] == counts
        assert int(r["total"]) == sum(counts)


class _Wild:
    """A 'fitted method' whose controller asks for impossible or falling steps."""

    def __init__(self, U):
        self.U = U

    def predict(self, X, U):
        return np.asarray(X, float)

    def predict_control(self, X, U):
        return np.tile(self.U, (np.shape(X)[0], 1))


def test_falls_are_counted_not_crashed_on():
    d = small_data()
    Qm, Um, Qp, Up = d.subject_data(0, "test")
    fitted = {"linear": _Wild([28.0, 1.5]),  # foot far below the hip: touchdown impossible
              "optimized": _Wild([-1.0, 1.2]),  # negative stiffness: invalid input
              "sindy": _Wild([1.0, 0.9])}  # very soft and flat leg
    errors, falls = evaluate_subject(fitted, Qm, Um, Qp, Up)
    n = Qm.shape[0]
    assert len(falls["linear"]) == n and set(falls["linear"]) == {"touchdown_impossible"}
    assert falls["optimized"] == ["invalid_input"] * n
    assert np.all(np.isnan(errors[("simulation", "linear")]))
    res = SubjectResult(subject=0, fitted={}, status={m: "ok" for m in METHODS},
                        errors=errors, falls=falls, test_index=np.arange(n))
    st = statistics([res])
    assert st["falls"]["linear"] == [n]
    sim = [r for r in st["summary"] if r["test"] == "simulation" and r["method"] == "linear"]
    assert sim == []  # nothing left to summarise, and no crash


def test_ill_posed_subject_is_reported(tmp_path):
    d = small_data()
    # subject 1 never changes its touchdown angle: its J, K are not identifiable
    m = d.subject == 1
    zm, zp = d.z_minus.copy(), d.z_plus.copy()
    zm[m, 4] = 1.245
    zp[m, 4] = 1.245
    bad = SynthData(d.subject, zm, zp, d.test, d.l0, d.mass, d.truth, d.meta)
    study = run_study(bad, n_bootstrap=100, workers=2)
    r1 = study.results[1]
    for mth in METHODS:
        assert r1.status[mth].startswith("ill-posed") and "alpha" in r1.status[mth]
        assert study.results[0].status[mth] == "ok"
    paths = write_report(study, tmp_path)
    falls = read_csv(paths["table3_model"].parent / "table6_falls.csv")
    assert all(r["2"] == "ill-posed" for r in falls)
    items = json.loads(paths["identified"].read_text())
    assert items[1]["linear"]["status"].startswith("ill-posed") and "K" not in items[1]["linear"]
    assert items[0]["linear"]["status"] == "ok"
