"""Write a :class:`~pinid.study.spec.Study` as a commented TOML file (tomli-w per section)."""

from __future__ import annotations

from pathlib import Path

from .spec import Study

HEADER = """\
# pinid study file (gait paper, sections 3 and S4–S5). Run it with
#   pinid study run {file} --out DIR      then      pinid study report DIR -o REPORT/
# Edit freely: a rerun recomputes only what a change affects.
"""
COMMENTS = {
    "study": "# seed: seeds each start's random initial gains and states; starts: per trial "
             "and period",
    "solver": "# the NLP backend and its options (e.g. max_iter, tol)",
    "identification": "# swing_path: auto (stored with a synthetic trial, else fitted), stored "
                      "or fit;\n# gain_bounds: the gains' bounds and the range of the random "
                      "starts (default: pinid's);\n# other keys: pinid's identification "
                      "settings (defaults: the measured best)",
    "synthesis": "# synthetic trials: length, joint-angle noise, belt-speed perturbation; "
                 "periodic_gait:\n# continuation (the measured best) or direct (one solve, "
                 "faster); ipopt_expand: IPOPT on one\n# expanded SX graph (about 3.6x "
                 "faster) or, false, on the MX graph",
    "periods": "# identified windows of each trial (s); the first is the main data (Tables "
               "2–5, Figs 2–4),\n# the others the S5 cross-check (period 2 contains period 1, "
               "period 3 lies apart)",
    "participants": "# participants: sex, height (m), mass (kg)",
    "trials": "# one entry per participant and speed: a synthetic trial's seed and TRUE gains, "
              "or file = \"trial.json\"",
}


def study_toml(study: Study, relative_to: Path | None = None, file_name: str = "study.toml"
               ) -> str:
    """The study file's text: one commented block per section."""
    import tomli_w

    data = study.to_dict(relative_to)
    blocks = [HEADER.format(file=file_name)]
    # Top-level keys must precede every [table] of a TOML file: the periods go first.
    order = ["periods"] + [k for k in data if k != "periods"]
    for section, value in ((k, data[k]) for k in order):
        if section == "identification" and not value["gain_bounds"]:
            value = {k: v for k, v in value.items() if k != "gain_bounds"}
        blocks.append(COMMENTS[section] + "\n" + tomli_w.dumps({section: value}).rstrip())
    return "\n\n".join(blocks) + "\n"


def write_study(study: Study, path: str | Path) -> Path:
    """Write ``study`` to ``path`` atomically (trial files relative to its folder)."""
    from . import pipeline

    path = Path(path)
    text = study_toml(study, path.resolve().parent, path.name)
    return pipeline.write_text_atomic(path, text)
