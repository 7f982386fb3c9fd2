"""Cost of RNEA per node: CasADi Function (single and mapped) and generated C vs numeric pin.rnea.

Usage: python bench/dynamics.py [URDF] [--nodes 501] [--no-codegen]

Without URDF the 9-DoF planar biped of tests/test_bridge.py is used. Every number is measured in
this run on the same model and states; ratios are relative to numeric ``pin.rnea`` per node
(called from Python, so it includes the binding overhead). CasADi inputs are converted to DM once.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from pinid import bridge


def _default_urdf() -> str:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from test_bridge import planar_robot_urdf

    return planar_robot_urdf()


def _per_call(fn, repeat: int, rounds: int = 5) -> float:
    """Best over ``rounds`` of the mean wall time of ``repeat`` calls of ``fn`` (s)."""
    best = float("inf")
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = min(best, (time.perf_counter() - start) / repeat)
    return best


def _compile(f: ca.Function, workdir: Path) -> ca.Function | None:
    """``f`` as CasADi-generated C compiled with gcc -O2, loaded back with ca.external."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None
    c_file = workdir / f"{f.name()}.c"
    so_file = workdir / f"{f.name()}.so"
    cg = ca.CodeGenerator(c_file.name, {"with_header": False})
    cg.add(f)
    cwd = os.getcwd()
    try:
        os.chdir(workdir)
        cg.generate()
    finally:
        os.chdir(cwd)
    subprocess.run([cc, "-O2", "-fPIC", "-shared", str(c_file), "-o", str(so_file)], check=True)
    return ca.external(f.name(), str(so_file))


def _gait_model(urdf):
    """The pinid GaitModel of ``urdf`` if it is a pinid gait-model URDF, else None."""
    if urdf is None:
        return None
    try:
        from pinid.model import GaitModel

        return GaitModel.from_urdf(urdf)
    except Exception:  # noqa: BLE001 - any other URDF: benchmark RNEA only
        return None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("urdf", nargs="?", help="URDF file (default: the test biped)")
    parser.add_argument("--nodes", type=int, default=501, help="nodes of the mapped call")
    parser.add_argument("--no-codegen", action="store_true", help="skip the generated-C variant")
    args = parser.parse_args(argv)

    urdf = args.urdf or _default_urdf()
    start = time.perf_counter()
    fns = bridge.build_functions(urdf, [])
    t_build = time.perf_counter() - start
    xml = urdf if args.urdf is None else Path(urdf).read_text()
    model = pin.buildModelFromXML(xml)
    data = model.createData()
    n = args.nodes

    rng = np.random.default_rng(0)
    q = rng.uniform(-1.0, 1.0, (n, model.nq))
    v = rng.normal(0.0, 1.0, (n, model.nv))
    a = rng.normal(0.0, 1.0, (n, model.nv))
    # CasADi inputs converted to DM once, so that the timings are of evaluation, not conversion
    qT, vT, aT = (ca.DM(x.T) for x in (q, v, a))
    q0, v0, a0 = (ca.DM(x[0]) for x in (q, v, a))

    rnea = fns.rnea
    rnea_map = rnea.map(n)
    print(f"model {fns.name!r}: nq={fns.nq} nv={fns.nv}; built all Functions in {t_build:.3f} s")
    print(f"rnea Function: {rnea.n_instructions()} instructions, {rnea.n_nodes()} nodes")

    # numeric Pinocchio, one node per call (loop over the same n states)
    def numeric():
        for i in range(n):
            pin.rnea(model, data, q[i], v[i], a[i])

    t_pin = _per_call(numeric, 3) / n
    t_single = _per_call(lambda: rnea(q0, v0, a0), 2000)
    t_map = _per_call(lambda: rnea_map(qT, vT, aT), 20) / n
    # agreement of the mapped call with numeric pinocchio
    tau = np.asarray(rnea_map(qT, vT, aT)).T
    ref = np.array([pin.rnea(model, data, q[i], v[i], a[i]) for i in range(n)])
    err = float(np.max(np.abs(tau - ref)) / (1.0 + np.max(np.abs(ref))))

    rows = [
        ("pin.rnea (numeric, per call)", t_pin),
        ("CasADi Function, single call", t_single),
        (f"CasADi Function, map({n}), per node", t_map),
    ]
    # The full collocation residual of a pinid gait model: RNEA + heel/toe contact (Σ Jᵀ F).
    gait_model = _gait_model(args.urdf)
    if gait_model is not None:
        residual = gait_model.residual
        residual_map = residual.map(n)
        tauT, beltT = np.zeros((6, n)), np.full((1, n), 1.2)
        rows.append(("GaitModel.residual (RNEA + contact), single",
                     _per_call(lambda: residual(q0, v0, a0, tauT[:, 0], 1.2), 2000)))
        rows.append((f"GaitModel.residual map({n}), per node",
                     _per_call(lambda: residual_map(qT, vT, aT, tauT, beltT), 20) / n))
    if not args.no_codegen:
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            compiled = _compile(rnea_map, Path(tmp))
            t_cc = time.perf_counter() - start
            if compiled is not None:
                compiled_single = _compile(rnea, Path(tmp))
                t_c_map = _per_call(lambda: compiled(qT, vT, aT), 50) / n
                t_c_single = _per_call(lambda: compiled_single(q0, v0, a0), 2000)
                tau_c = np.asarray(compiled(qT, vT, aT)).T
                err = max(err, float(np.max(np.abs(tau_c - ref)) / (1.0 + np.max(np.abs(ref)))))
                rows.append(("generated C -O2, single call", t_c_single))
                rows.append((f"generated C -O2, map({n}), per node", t_c_map))
                print(f"generated and compiled C of rnea map({n}) in {t_cc:.2f} s")
    print(f"max relative difference to pin.rnea: {err:.1e}")
    print(f"{'variant':42s} {'us/node':>10s} {'ratio to pin.rnea':>18s}")
    for name, t in rows:
        print(f"{name:42s} {t * 1e6:10.2f} {t / t_pin:18.2f}")


if __name__ == "__main__":
    main()
