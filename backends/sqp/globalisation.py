"""Globalisation: the l1 merit function phi = f + nu ||viol(g)||_1 with the Byrd-Nocedal-
Waltz penalty update, backtracking line searches (with a second-order correction), the
box trust region and the regularisation update after a step."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .model import Model
from .options import GlobalisationOptions, HessianOptions
from .termination import violation

__all__ = ["Filter", "merit_penalty", "LineSearch", "merit_line_search", "restoration_line_search",
           "drop_box", "update_trust_radius", "update_regularisation"]


def merit_penalty(glob: GlobalisationOptions, model: Model, nu: float, f: float, sub,
                  g_bounds, d, jd, y_g):
    """Penalty nu large enough for the QP step d to descend (Byrd-Nocedal-Waltz), and the
    merit's directional derivative and value at the iterate: (nu, dphi < 0, phi0).
    ``sub``: the Subproblem solved; ``g_bounds``: (lbg, ubg)."""
    lbg, ubg = g_bounds
    n = model.n
    lin1 = float(violation(sub.g + jd, lbg, ubg).sum())
    sub.ensure_p()
    P = sp.csc_matrix((sub.Px, model.layout.P_indices, model.layout.P_indptr), shape=(n, n))
    dPd = float(d @ (P @ d) + d @ (sp.triu(P, 1) @ d))
    if sub.mu_used:  # curvature of H itself, without the (solution-neutral) augmentation
        dPd -= sub.mu_used * (float(jd[model.eq_rows] @ jd[model.eq_rows])
                              + float(d[sub.dset] @ d[sub.dset]))
    dPd = max(dPd, 0.0)
    gd = float(sub.gf @ d)
    nu = max(nu, 1.1 * float(np.abs(y_g).max(initial=0.0)))
    red = sub.viol1 - lin1
    if red > 0:
        nu = max(nu, (gd + 0.5 * dPd) / (0.9 * red))
    nu = min(nu, glob.nu_max)
    dphi = gd - nu * red
    phi0 = f + nu * sub.viol1
    if dphi >= 0:
        dphi = -1e-12 * max(1.0, abs(phi0))
    return nu, dphi, phi0


@dataclass
class LineSearch:
    """Outcome of the merit line search; ``soc``: the accepted second-order correction
    (its QPResult and the constraint correction used), else None."""

    accepted: bool
    alpha: float
    x: np.ndarray
    soc: tuple | None = None


def merit_line_search(glob: GlobalisationOptions, model: Model, box, g_bounds, x, d,
                      nu: float, phi0: float, dphi: float,
                      second_order: Callable | None) -> LineSearch:
    """Backtracking on phi = f + nu ||viol(g)||_1 from x along d (x stays in ``box``
    (lbx, ubx)); after a rejected full step, ``second_order(g(x+d))`` (if given) returns
    (QPResult, correction) of a corrected step, tried once."""
    lbx, ubx = box
    lbg, ubg = g_bounds
    n = model.n
    small = float(np.abs(d).max(initial=0.0)) <= 1e-14 * (1 + np.abs(x).max(initial=0))
    # IPOPT-like relaxation, scaled by the rounding noise of f and ||viol||_1 (sums of
    # ~n terms), so that Newton steps near the solution are not refused for noise
    roundoff = 10.0 * np.finfo(float).eps * max(1.0, abs(phi0)) * np.sqrt(max(n, 1))
    alpha = 1.0
    xt = x
    while alpha >= glob.alpha_min:
        xt = np.clip(x + alpha * d, lbx, ubx)
        ft, gt = model.fg(xt)
        if np.isfinite(ft) and np.isfinite(gt).all():
            phit = ft + nu * float(violation(gt, lbg, ubg).sum())
            if phit <= phi0 + glob.armijo * alpha * dphi + roundoff or small:
                return LineSearch(True, alpha, xt)
            if alpha == 1.0 and second_order is not None:
                qs, corr = second_order(gt)
                if qs.ok:
                    xs = np.clip(x + qs.d, lbx, ubx)
                    fs, gs = model.fg(xs)
                    if np.isfinite(fs) and np.isfinite(gs).all():
                        phis = fs + nu * float(violation(gs, lbg, ubg).sum())
                        if phis <= phi0 + glob.armijo * dphi + roundoff:
                            return LineSearch(True, alpha, xs, (qs, corr))
        alpha *= glob.backtrack
    return LineSearch(False, alpha, xt)


def restoration_line_search(glob: GlobalisationOptions, model: Model, box, g_bounds, x,
                            d_r, pred: float, dist2: float) -> LineSearch:
    """Backtracking on 1/2 ||viol(g)||^2 (value 1/2 dist2 at x, predicted decrease pred)."""
    lbx, ubx = box
    lbg, ubg = g_bounds
    alpha = 1.0
    xt = x
    while alpha >= glob.alpha_min:
        xt = np.clip(x + alpha * d_r, lbx, ubx)
        _, gt = model.fg(xt)
        if np.isfinite(gt).all():
            vt = violation(gt, lbg, ubg)
            if 0.5 * float(vt @ vt) <= 0.5 * dist2 - glob.armijo * alpha * pred:
                return LineSearch(True, alpha, xt)
        alpha *= glob.backtrack
    return LineSearch(False, alpha, xt)


def drop_box(y_x, box_lo, box_up):
    """Bound multipliers without those of trust-region faces (no bound of the NLP)."""
    y_x = y_x.copy()
    y_x[(box_up & (y_x > 0)) | (box_lo & (y_x < 0))] = 0.0
    return y_x


def update_trust_radius(glob: GlobalisationOptions, radius: float | None, x, xt,
                        alpha: float) -> float | None:
    """The accepted step length after a short step, doubled after a full step that
    reached the box."""
    if radius is None:
        return None
    dmax = float(np.abs(xt - x).max(initial=0.0))
    if alpha >= 1.0:
        if dmax >= 0.5 * radius:
            radius = min(glob.trust_radius_max, 2.0 * radius)
    elif alpha < 1.0:
        radius = max(glob.trust_radius_min, dmax)
    return radius


def update_regularisation(hess: HessianOptions, fin, hnz, alpha: float,
                          soc_used: bool) -> None:
    """Finsler regularisation delta (``fin.delta``): shrink after full steps, grow after
    short ones."""
    sc = max(1.0, float(np.abs(hnz).max(initial=0.0)))
    if alpha >= 1.0 and not (soc_used and hess.soc_keeps_delta):
        fin.delta = fin.delta / hess.delta_decrease
        if fin.delta < hess.delta_min * sc:
            fin.delta = 0.0
    elif alpha < 1.0 and hess.delta_on_short_step:
        fin.delta = max(hess.delta_increase * fin.delta, hess.delta_first * sc)


class Filter:
    """The filter of Waechter & Biegler's line search: (theta, f) pairs that trial points
    must not be dominated by, theta = ||viol(g)||_1.  One per solve."""

    def __init__(self, glob: GlobalisationOptions, theta0: float):
        self.glob = glob
        scale = max(1.0, theta0)
        self.theta_max = glob.filter_theta_max * scale
        self.theta_min = glob.filter_theta_min * scale
        self.entries: list[tuple[float, float]] = []

    def acceptable(self, theta: float, f: float) -> bool:
        """Not dominated by a filter entry and below theta_max."""
        if theta > self.theta_max:
            return False
        return all(theta < t or f < fj for t, fj in self.entries)

    def add(self, theta: float, f: float) -> None:
        """Add the margin-shifted pair of the current iterate; drop entries it dominates."""
        g = self.glob
        t, fj = (1.0 - g.filter_gamma_theta) * theta, f - g.filter_gamma_f * theta
        self.entries = [(a, b) for a, b in self.entries if not (a >= t and b >= fj)]
        self.entries.append((t, fj))

    def search(self, model: Model, box, g_bounds, x, d, f: float, theta: float, gd: float,
               second_order: Callable | None) -> tuple[LineSearch, bool]:
        """Backtracking from x along d (f, theta and grad f'd at x); ``second_order(g(x+d))``
        gives (QPResult, correction) of a corrected step, tried once after a rejected full
        step that did not reduce theta.  Returns (outcome, f-type step)."""
        glob = self.glob
        lbx, ubx = box
        lbg, ubg = g_bounds
        noise = 10.0 * np.finfo(float).eps * max(1.0, abs(f)) * np.sqrt(max(model.n, 1))
        switching_base = theta <= self.theta_min and gd < 0

        def accept(alpha, ft, thetat):
            if not (np.isfinite(ft) and np.isfinite(thetat)):
                return None
            if not self.acceptable(thetat, ft):
                return None
            f_type = switching_base and alpha * (-gd) ** glob.filter_s_f > \
                theta ** glob.filter_s_theta
            if f_type:
                if ft <= f + glob.armijo * alpha * gd + noise:
                    return True
                return None
            if thetat <= (1.0 - glob.filter_gamma_theta) * theta or \
                    ft <= f - glob.filter_gamma_f * theta + noise:
                return False
            return None

        def trial(step):
            """(point, f, g, theta) at x + step, clipped into the box."""
            xt = np.clip(x + step, lbx, ubx)
            ft, gt = model.fg(xt)
            thetat = float(violation(gt, lbg, ubg).sum()) if np.isfinite(gt).all() else np.inf
            return xt, ft, gt, thetat

        alpha = 1.0
        xt = x
        while alpha >= glob.alpha_min:
            xt, ft, gt, thetat = trial(alpha * d)
            kind = accept(alpha, ft, thetat)
            if kind is not None:
                return LineSearch(True, alpha, xt), kind
            if alpha == 1.0 and second_order is not None and thetat >= theta:
                qs, corr = second_order(gt)
                if qs.ok:
                    xs, fs, _, thetas = trial(qs.d)
                    kind = accept(1.0, fs, thetas)
                    if kind is not None:
                        return LineSearch(True, 1.0, xs, (qs, corr)), kind
            alpha *= glob.backtrack
        return LineSearch(False, alpha, xt), False
