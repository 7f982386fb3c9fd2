"""Winter's normal-cadence gait averages as a realism reference, and gait features to compare.

The data (``pinid/data/winter_normal.csv``, MIT licence beside it) are D. A. Winter's averages
from *Biomechanics and Motor Control of Human Gait* (normal cadence), as distributed with
mechmotum/gait-closed-loop-id. What the file holds, read from the file itself:

* three header lines: gait cycle duration 1.1396 s and walking speed 1.325 (the file writes
  the unit as "s."; it is m/s), then the column names and a units row;
* 51 samples, 0 to 100 % of the gait cycle in 2 % steps, from heel strike to the next heel
  strike of the same leg (the 0 % and 100 % rows differ slightly: knee 3.97° and 2.21°);
* columns: sample, % gait cycle, two empty, hip, knee and ankle angles (deg), horizontal and
  vertical ground reaction force (N/kg), hip, knee and ankle moments (N m/kg);
* signs: hip flexion positive (19° at heel strike, −11° at 52 % before toe-off), knee flexion
  positive (swing peak 64.9° at 72 %), ankle **dorsiflexion** positive (−19.8° at 66 %, just
  after toe-off, is the push-off plantarflexion; +9.6° at 44 % is the late-stance
  dorsiflexion), horizontal force positive forward (negative, braking, in early stance);
* the vertical force falls through 0.05 body weights (0.49 N/kg) at 61.5 % (toe-off).

:func:`winter_normal` returns the angles in pinid's convention (:mod:`pinid.conventions`: hip
flexion, knee flexion and ankle plantarflexion positive; the ankle column is negated), in
degrees. The moments are not loaded.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .conventions import GRAVITY_MPS2
from .errors import InputError
from .events import CONTACT_THRESHOLD_BW

WINTER_SPEED_MPS = 1.325
"""Walking speed of Winter's normal-cadence data (m/s)."""
WINTER_CYCLE_S = 1.1396
"""Gait cycle duration of Winter's normal-cadence data (s)."""
WINTER_FILE = "winter_normal.csv"
JOINTS: tuple[str, ...] = ("hip", "knee", "ankle")


@dataclass(frozen=True)
class ReferenceGait:
    """One gait cycle from heel strike: percent (n,), angles (3 × n: hip, knee, ankle; deg,
    pinid's signs), vertical ground reaction force (n,, N/kg), speed (m/s), cycle (s)."""

    percent: np.ndarray
    angles_deg: np.ndarray
    vertical_grf_n_per_kg: np.ndarray
    speed_mps: float
    cycle_s: float

    def at(self, percent: np.ndarray | float) -> np.ndarray:
        """Angles (3 × m, deg) at ``percent`` of the cycle, wrapped into 0–100 (linear)."""
        p = np.mod(np.asarray(percent, float), 100.0)
        return np.vstack([np.interp(p, self.percent, row) for row in self.angles_deg])

    @property
    def stance_percent(self) -> float:
        """Toe-off (% of the cycle): where the vertical force falls below pinid.events'
        contact threshold."""
        load = self.vertical_grf_n_per_kg / GRAVITY_MPS2 - CONTACT_THRESHOLD_BW
        k = int(np.nonzero((load[:-1] > 0) & (load[1:] <= 0))[0][0])
        return float(self.percent[k] + (self.percent[k + 1] - self.percent[k])
                     * load[k] / (load[k] - load[k + 1]))


def _rows(text: str) -> list[list[str]]:
    return [row for row in csv.reader(io.StringIO(text))]


def winter_normal() -> ReferenceGait:
    """Winter's normal-cadence averages (see the module docstring for the file's layout)."""
    text = resources.files("pinid").joinpath("data", WINTER_FILE).read_text(encoding="utf-8-sig")
    rows = _rows(text)
    cycle_s, speed_mps = float(rows[1][2]), float(rows[2][2])
    names = [cell.strip() for cell in rows[4]]
    data = np.array([[float(cell or "nan") for cell in row] for row in rows[6:]
                     if row and row[0].strip()])
    column = {name: i for i, name in enumerate(names) if name}
    percent = data[:, column["%gait cycle"]]
    sign = {"hip": 1.0, "knee": 1.0, "ankle": -1.0}  # the file's ankle: dorsiflexion positive
    angles = np.vstack([sign[j] * data[:, column[f"{j} angle"]] for j in JOINTS])
    return ReferenceGait(percent, angles, data[:, column["vertical GRF"]], speed_mps, cycle_s)


def mean_stride(time_s: np.ndarray, signals: np.ndarray, heel_strikes_s: np.ndarray,
                percent: np.ndarray) -> tuple[np.ndarray, int]:
    """Mean over the complete strides (heel strike to the next of the same leg) of ``signals``
    (k × n, sampled at ``time_s``), each stride resampled at ``percent`` (0–100): (k × m, the
    number of strides). Raises :class:`InputError` without a complete stride."""
    strikes = np.asarray(heel_strikes_s, float)
    strikes = strikes[(strikes >= time_s[0]) & (strikes <= time_s[-1])]
    if len(strikes) < 2:
        raise InputError("heel_strikes_s", f"{len(strikes)} heel strikes inside the signal",
                         "at least 2 (one complete stride)")
    signals = np.atleast_2d(signals)
    strides = []
    for start, end in zip(strikes[:-1], strikes[1:], strict=True):
        t = start + (end - start) * np.asarray(percent, float) / 100.0
        strides.append(np.vstack([np.interp(t, time_s, row) for row in signals]))
    return np.mean(strides, axis=0), len(strides)


def stance_percent(heel_strikes_s: np.ndarray, toe_offs_s: np.ndarray) -> float:
    """Mean stance duration (% of the stride) over the strides with a toe-off inside."""
    strikes, offs = np.asarray(heel_strikes_s, float), np.asarray(toe_offs_s, float)
    fractions = []
    for start, end in zip(strikes[:-1], strikes[1:], strict=True):
        inside = offs[(offs > start) & (offs < end)]
        if len(inside):
            fractions.append((inside[0] - start) / (end - start))
    if not fractions:
        raise InputError("toe_offs_s", "no toe-off inside a stride", "one per stride")
    return 100.0 * float(np.mean(fractions))


def _peak(percent: np.ndarray, values: np.ndarray, low: float, high: float, sign: float
          ) -> tuple[float, float]:
    """(value, percent) of the largest ``sign`` × value in [low, high] %."""
    inside = (percent >= low) & (percent <= high)
    k = int(np.argmax(sign * values[inside]))
    return float(values[inside][k]), float(percent[inside][k])


def gait_features(percent: np.ndarray, angles_deg: np.ndarray, stance: float,
                  reference: ReferenceGait | None = None) -> dict[str, float]:
    """Realism features of one mean stride from heel strike (angles 3 × n, deg, pinid's
    signs, at ``percent``; toe-off at ``stance`` %).

    Windows: knee stance flexion peak in the first half of stance, mid-stance knee minimum
    from that peak to toe-off, ankle push-off peak from mid-stance to 20 % after toe-off,
    swing from toe-off to 100 %. With ``reference``, also per joint the RMS difference with
    the mean difference removed (deg) and the correlation r, at the reference's samples.
    """
    hip, knee, ankle = angles_deg
    features: dict[str, float] = {"hip_range_deg": float(hip.max() - hip.min())}
    value, at = _peak(percent, knee, stance, 100.0, 1.0)
    features |= {"knee_swing_peak_deg": value, "knee_swing_peak_pct": at}
    value, at = _peak(percent, knee, 0.0, stance / 2, 1.0)
    features |= {"knee_stance_peak_deg": value, "knee_stance_peak_pct": at}
    features["knee_midstance_min_deg"] = _peak(percent, knee, at, stance, -1.0)[0]
    value, at = _peak(percent, ankle, stance / 2, stance + 20.0, 1.0)
    features |= {"ankle_pushoff_deg": value, "ankle_pushoff_pct": at}
    features["swing_ankle_deg"] = _peak(percent, ankle, stance, 100.0, -1.0)[0]
    features["ankle_heel_strike_deg"] = float(np.interp(0.0, percent, ankle))
    features["stance_pct"] = float(stance)
    if reference is not None:
        grid = reference.percent[:-1]  # 0–98 %: the 100 % row repeats heel strike
        ours = np.vstack([np.interp(grid, percent, row) for row in angles_deg])
        theirs = reference.at(grid)
        for j, joint in enumerate(JOINTS):
            difference = ours[j] - theirs[j]
            features[f"{joint}_rms_deg"] = float(np.std(difference))
            features[f"{joint}_r"] = float(np.corrcoef(ours[j], theirs[j])[0, 1])
    return features
