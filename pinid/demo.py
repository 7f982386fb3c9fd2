"""``pinid demo``: what the project can do, end to end, on a synthetic participant."""

from __future__ import annotations

from pathlib import Path

from .anthropometry import table1_participant
from .urdf import write_urdf


def run_demo(out_dir: Path) -> dict:
    """Run the demo into ``out_dir`` and print what it does; returns a summary dict."""
    out_dir.mkdir(parents=True, exist_ok=True)
    participant = table1_participant("F1")
    print(f"Participant {participant.name}: {participant.height_m:.2f} m, "
          f"{participant.mass_kg:.1f} kg, leg length {participant.leg_length_m:.3f} m")
    print(f"{'segment':8s} {'mass kg':>8s} {'length m':>9s} {'COM x,z m':>16s} "
          f"{'I_pitch kg m2':>14s}")
    for segment in participant.segments().values():
        com = f"{segment.com_m[0]:+.3f},{segment.com_m[1]:+.3f}"
        print(f"{segment.name:8s} {segment.mass_kg:8.3f} {segment.length_m:9.3f} {com:>16s} "
              f"{segment.pitch_inertia_kgm2:14.4f}")
    urdf_path = write_urdf(participant, out_dir / f"{participant.name}.urdf")
    print(f"URDF: {urdf_path}")
    return {"urdf": str(urdf_path)}
