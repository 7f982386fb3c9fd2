"""The QP Hessian P from the NLP's Hessian H: convex by construction, by a Finsler
(augmented-Lagrangian) term on the equalities plus regularisation, or by eigenvalue
modification; and the multipliers of the un-augmented QP."""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .model import Model
from .options import HessianOptions

__all__ = ["finsler_values", "psd_checker", "eigen_convexify", "finsler_convexify",
           "fixed_hessian_values", "unaugment"]


def finsler_values(model: Model, hnz, jtjnz, mu: float, delta: float,
                   dset=None) -> np.ndarray:
    """P = H + delta I + mu (J_E'J_E + sum_{i in dset} e_i e_i'): same QP solution on the
    equality-feasible set (with q shifted), convex iff the reduced Hessian is.  dset:
    fixed variables and variables on an active bound (default: fixed only)."""
    lay = model.layout
    dset = model.fixed if dset is None else dset
    Px = np.zeros(lay.nnz_p)
    Px[lay.h_all_pos] += hnz
    if mu and jtjnz is not None:
        Px[lay.jtj_pos] += mu * jtjnz
    if mu and dset.size:
        Px[lay.P_diag_pos[dset]] += mu
    if delta:
        Px[lay.P_diag_pos] += delta
    return Px


def psd_checker(model: Model, x, lam_g, dset=None):
    """Closure testing H(x, lam_g) + delta I + mu (J_E'J_E + dset) > 0 by the inertia of
    a sparse LDL' (CasADi 'ldl'); arguments are converted to DM once."""
    xd, pd, ld = ca.DM(x), ca.DM(model.p_value), ca.DM(lam_g)
    ind = np.zeros(model.n)
    ind[model.fixed if dset is None else dset] = 1.0
    L = model.ldl

    def check(mu: float, delta: float) -> bool:
        Pd = model.fun_pfull(xd, pd, ld, mu, delta, ca.DM(mu * ind))
        try:
            L.nfact(Pd)
            return int(L.neig(Pd)) == 0 and int(L.rank(Pd)) == model.n
        except Exception:  # noqa: BLE001 - factorisation breakdown: not convex
            return False

    return check


def _min_eig(model: Model, hnz, cv) -> float:
    """Smallest eigenvalue of the H block on variables cv (sparse Lanczos, dense if small)."""
    n = model.n
    H = sp.csc_matrix((hnz, model.H_indices, model.H_indptr), shape=(n, n))
    H = (H + sp.triu(H, 1).T).tocsc()[cv][:, cv]
    try:
        if cv.size <= 2000:
            return float(np.linalg.eigvalsh(H.toarray())[0])
        from scipy.sparse.linalg import eigsh

        return float(eigsh(H, k=1, which="SA", return_eigenvectors=False, tol=1e-6)[0])
    except Exception:  # noqa: BLE001 - fall back to a Gershgorin bound
        d = H.diagonal()
        off = np.asarray(abs(H).sum(axis=1)).ravel() - np.abs(d)
        return float((d - off).min())


def eigen_convexify(model: Model, hnz: np.ndarray, mode: str, floor_rel: float, reg: float):
    """P values (upper CSC, fixed pattern) from H values by eigenvalue modification
    ("abs", "clip"; "none" copies); returns (Px, n_modified)."""
    lay = model.layout
    Px = np.zeros(lay.nnz_p)
    n_mod = 0
    hext = np.append(hnz, 0.0)
    for _V, iu, ju, gather, ppos in lay.eig_groups:
        B = hext[gather]
        if mode == "none":
            Px[ppos] = B[:, iu, ju]
            continue
        w, Q = np.linalg.eigh(B)
        scale = np.maximum(np.abs(w).max(axis=1, keepdims=True), 1.0)
        floor = floor_rel * scale
        neg = w < -floor if mode != "clip" else w < floor
        if neg.any():
            n_mod += int(neg.sum())
            if mode == "abs":
                w = np.where(neg, np.maximum(-w, floor), w)
            else:  # clip
                w = np.where(neg, floor, w)
            B = (Q * w[:, None, :]) @ np.swapaxes(Q, 1, 2)
        Px[ppos] = B[:, iu, ju]
    if lay.h_shift_idx.size:
        Px[lay.h_shift_pos] = hnz[lay.h_shift_idx]
        if model.hessian != "gauss-newton":
            for cv, _hidx in lay.shift_components:
                lam_min = _min_eig(model, hnz, cv)
                if lam_min < 0:
                    n_mod += 1
                    Px[lay.P_diag_pos[cv]] += -lam_min + floor_rel * max(1.0, -lam_min)
    if reg:
        Px[lay.P_diag_pos] += reg
    return Px, n_mod


def _mu_ladder(opts: HessianOptions, mu_last: float, scale: float, has_aug: bool) -> list:
    """Finsler weights to try, smallest first: the last one used, then x10 up to mu_max."""
    if not has_aug:
        return [0.0]
    mu_hi = opts.mu_max * scale
    mu = max(mu_last, opts.mu_init * scale) if mu_last > 0 else 0.0
    mus = [mu]
    mu = max(mu, opts.mu_init * scale)
    while mu * 10.0 <= mu_hi:
        mu *= 10.0
        mus.append(mu)
    if mus[-1] < mu_hi:
        mus.append(mu_hi)
    return mus


def finsler_convexify(opts: HessianOptions, model: Model, x, lam_g, hnz, st, dset=None):
    """P = H + delta I + mu (J_E'J_E + fixed) made PSD with the smallest tried mu; the
    regularisation delta (inertia-correction style) grows until that succeeds.  ``st``
    (attributes mu, delta) carries both between iterations.
    Returns (Px or None, mu, delta, n_factorisations)."""
    jtjnz = model.jtj(x) if model.fun_jtj is not None else None
    dset = model.fixed if dset is None else dset
    has_aug = jtjnz is not None or dset.size > 0
    scale = max(1.0, float(np.abs(hnz).max(initial=0.0)))
    eps = opts.eig_floor * scale
    delta = st.delta
    n_fact = 0
    check = psd_checker(model, x, lam_g, dset)
    for _ in range(opts.max_delta_trials):
        for mu in _mu_ladder(opts, st.mu, scale, has_aug):
            n_fact += 1
            if check(mu, delta + opts.hess_reg + eps):
                st.mu, st.delta = mu, delta
                Px = finsler_values(model, hnz, jtjnz, mu, delta + opts.hess_reg, dset)
                return Px, mu, delta, n_fact
        delta = max(opts.delta_first * scale, opts.delta_inertia_factor * delta)
    return None, 0.0, delta, n_fact


def fixed_hessian_values(model: Model, hnz, gauss_newton: bool, diagonal: float | None):
    """P values of H itself (exact or Gauss-Newton pattern) plus ``diagonal`` I (None:
    nothing added)."""
    lay = model.layout
    Px = np.zeros(lay.nnz_p)
    Px[lay.gn_pos if gauss_newton else lay.h_all_pos] = hnz
    if diagonal is not None:
        Px[lay.P_diag_pos] += diagonal
    return Px


def unaugment(model: Model, qres, jd, rhs, mu, dset=None):
    """Multipliers of the un-augmented QP: with P = H + mu J_E'J_E (+ mu on fixed and
    active-bound variables, whose step target is 0) and q shifted,
    H d + grad f + J'(y + mu (J_E d - b_E)) + (y_x + mu d_D) = 0 exactly."""
    y_g, y_x = qres.y_g, qres.y_x
    dset = model.fixed if dset is None else dset
    if mu:
        y_g = y_g.copy()
        y_x = y_x.copy()
        e = model.eq_rows
        y_g[e] += mu * (jd[e] - rhs[e])
        y_x[dset] += mu * qres.d[dset]
    return y_g, y_x
