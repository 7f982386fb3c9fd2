"""sqp-osqp options, grouped by what they steer; each group a small frozen dataclass.

:class:`SqpOptions` holds the groups; :meth:`SqpOptions.from_flat` builds it from the flat
keywords of ``SqpOsqpBackend(max_iter=..., hessian=..., ...)`` (every option name is
unique across the groups).  Tolerances follow IPOPT's meaning; lengths/steps are in the
NLP's own units (the optimisation variables are not scaled).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

__all__ = ["TerminationOptions", "HessianOptions", "GlobalisationOptions",
           "InfeasibilityOptions", "QPOptions", "BarrierOptions", "SqpOptions"]

_HESSIANS = ("exact", "gauss-newton", "auto", "gn-exact")
_CONVEXIFY = ("finsler", "abs", "clip", "none")

def _coerce(obj) -> None:
    """Cast each float/int/bool field of a frozen dataclass to its declared type (the flat
    interface accepts e.g. ``max_iter=1e3``); ``float | None`` fields keep None."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        kind = {"float": float, "int": int, "bool": bool}.get(f.type)
        if f.type == "float | None" and value is not None:
            kind = float
        if kind is not None:
            object.__setattr__(obj, f.name, kind(value))


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}, "
                         f"got {value!r}")


@dataclass(frozen=True)
class TerminationOptions:
    """When the SQP stops (errors as in IPOPT: the overall one scaled by the multipliers)."""

    tol: float = 1e-8  # overall scaled KKT error for convergence
    constr_viol_tol: float = 1e-4  # max unscaled constraint/bound violation (NLP units)
    dual_inf_tol: float = 1.0  # max unscaled stationarity error |grad L|_inf
    compl_inf_tol: float = 1e-4  # max unscaled complementarity |lam * slack|
    max_iter: int = 3000  # SQP iterations (each accepted, rejected or restoration step);
    # IPOPT's limit (a few hundred can end slow final approaches at KKT errors of 1e-6 to
    # 1e-4, short of tol)
    acceptable_tol: float = 1e-6  # scaled KKT error of the "acceptable" level
    acceptable_iter: int = 0  # acceptable iterations in a row that stop as "converged"
    # (0: never; a solve then converges only at tol, as its status says)
    acceptable_constr_viol_tol: float = 1e-2  # violation bound of the acceptable level
    acceptable_dual_inf_tol: float = 1e10  # stationarity bound of the acceptable level
    max_wall_time: float = float("inf")  # seconds; checked at the start of each iteration

    def __post_init__(self):
        _coerce(self)


@dataclass(frozen=True)
class HessianOptions:
    """The QP's Hessian P: which Hessian, and how it is made convex.

    ``hessian``: "exact" (Lagrangian Hessian, convexified), "gauss-newton" (2 J_r'J_r of
    ``nlp.residuals``), "auto" (Gauss-Newton if the NLP has residuals) or "gn-exact"
    (Gauss-Newton until ``gn_switch_iters`` steps in a row are shorter than
    ``gn_switch_alpha``, a Gauss-Newton line search fails or the KKT error is below
    ``gn_switch_kkt``; then the exact Hessian).  ``convexify``: "finsler" (augmented-
    Lagrangian term mu J_E'J_E plus regularisation delta I, same QP solution), "abs" (flip
    negative eigenvalues), "clip" (raise them to a floor) on the connected blocks of the
    Hessian sparsity graph of size <= ``eig_block_max`` (larger blocks: a diagonal shift
    by their smallest eigenvalue), or "none".  mu and delta are relative to max |H|.
    """

    hessian: str = "exact"
    convexify: str = "finsler"
    mu_init: float = 1e-2  # first Finsler weight tried (x max|H|); tried values x10
    mu_max: float = 1e5  # largest Finsler weight (x max|H|)
    delta_init: float = 1e-3  # regularisation delta at the start of a solve (absolute)
    delta_first: float = 1e-4  # first nonzero delta when convexity fails (x max|H|)
    delta_min: float = 1e-8  # delta below this (x max|H|) is set to 0
    delta_inertia_factor: float = 2.0  # delta growth while no mu makes P convex
    delta_decrease: float = 2.0  # delta divided by this after a full step
    delta_increase: float = 4.0  # delta multiplied by this after a short step
    delta_on_short_step: bool = True  # grow delta after short steps
    soc_keeps_delta: bool = False  # a full step via second-order correction keeps delta
    max_delta_trials: int = 20  # delta increases before eigenvalue modification takes over
    eig_floor: float = 1e-8  # relative eigenvalue floor (x max(1, |eig|max of the block))
    eig_block_max: int = 400  # largest Hessian block convexified by eigen-decomposition
    hess_reg: float = 0.0  # constant added to P's diagonal (absolute)
    finsler_active_bounds: bool = True  # variables held on a bound join the augmentation
    gn_switch_alpha: float = 0.1  # "gn-exact": a step shorter than this counts as short
    gn_switch_iters: int = 3  # "gn-exact": short steps in a row that end Gauss-Newton
    gn_switch_kkt: float = 0.0  # "gn-exact": KKT error below which Gauss-Newton ends
    expand: bool = True  # expand MX graphs to SX before differentiating (faster)
    separable: bool = True  # exact Hessian of an NLP with node-separable rows: derivatives
    # node by node (backends.separable, compiled to C for large NLPs), not of the flat graph

    def __post_init__(self):
        _coerce(self)
        _choice("hessian", self.hessian, _HESSIANS)
        _choice("convexify", self.convexify, _CONVEXIFY)


@dataclass(frozen=True)
class GlobalisationOptions:
    """Line search and trust region.

    ``line_search="filter"``: the filter line search of Waechter & Biegler (Math. Program.
    106, 2006, sec. 2.3; SIAM J. Optim. 16, 2005, for SQP), without a barrier term: a trial
    point is accepted if no earlier (theta, f) pair dominates it and it reduces theta or f
    by a margin; near feasibility, where the step decreases f enough (switching condition),
    it must satisfy Armijo's condition on f instead.  A rejected full step is corrected once
    (second-order correction).  When no step length passes, the l1 merit line search
    phi = f + nu ||viol(g)||_1 (Byrd-Nocedal-Waltz penalty) is tried from the same step.
    ``"merit"``: the l1 merit line search only.  Optional box trust region.
    """

    line_search: str = "filter"  # "filter" (Waechter-Biegler filter on (theta, f), the
    # l1 merit as fallback) or "merit" (l1 merit only)
    filter_gamma_theta: float = 1e-5  # filter margin on the violation theta = ||viol(g)||_1
    filter_gamma_f: float = 1e-8  # filter margin on f (x theta)
    filter_theta_max: float = 1.0  # largest violation accepted (x max(1, theta at x0));
    # IPOPT's 1e4 lets the first step from a feasible start with zero multipliers move far
    # from it and end at a large violation
    filter_theta_min: float = 1e-4  # below this violation (x max(1, theta at x0)) a step
    # that decreases f must satisfy Armijo's condition on f (an "f-type" step)
    filter_s_theta: float = 1.1  # switching-condition exponent on theta
    filter_s_f: float = 2.3  # switching-condition exponent on the decrease of f
    nu0: float = 1.0  # initial merit penalty
    nu_max: float = 1e10  # largest merit penalty
    armijo: float = 1e-4  # sufficient-decrease fraction of the directional derivative
    backtrack: float = 0.5  # step-length factor per backtracking step
    alpha_min: float = 1e-10  # smallest step length tried
    soc: bool = True  # second-order correction after a rejected full step
    dual_step: str = "damped"  # "damped": multipliers move by alpha too; "full": by 1
    trust_radius: float | None = None  # box |d_i| <= radius on bounded variables; None: off
    trust_radius_min: float = 1e-6  # smallest trust radius (NLP units)
    trust_radius_max: float = 1e3  # largest trust radius (NLP units)

    def __post_init__(self):
        _coerce(self)
        _choice("dual_step", self.dual_step, ("damped", "full"))
        _choice("line_search", self.line_search, ("filter", "merit"))


@dataclass(frozen=True)
class InfeasibilityOptions:
    """Infeasible linearisations: composite step, restoration, local infeasibility."""

    infeasible_qp: str = "relaxed"  # optimality QP: bounds "relaxed" by the normal
    # step's residual, or "elastic" (l2 penalty on slacks)
    normal_prox: float = 1e-8  # proximal weight of the Gauss-Newton normal step
    composite_min_ratio: float = 0.1  # fraction of the violation the normal step must
    # remove (linearised) for an optimality step; below it: restoration
    elastic_weight: float = 1e3  # "elastic": slack weight (x max(1, nu))
    restoration_prox: float = 1e-2  # initial Levenberg-Marquardt weight of restoration
    restoration_stationary_tol: float = 1e-6  # relative linearised decrease below which
    # the point is declared locally infeasible
    infeasible_stall_iters: int = 5  # restoration steps without decrease before giving up

    def __post_init__(self):
        _coerce(self)
        _choice("infeasible_qp", self.infeasible_qp, ("relaxed", "elastic"))


@dataclass(frozen=True)
class QPOptions:
    """OSQP subproblems and the direct KKT solve.

    The QP accuracy is ``qp_eps_factor`` x KKT error clipped to [``qp_eps_min``,
    ``qp_eps_max``] (OSQP's eps_abs = eps_rel).  ``osqp``: OSQP settings over the
    defaults of :attr:`osqp_settings` (kept as a read-only mapping).  The direct solve
    (``direct_qp``, :class:`backends.sqp.kkt.DirectKKT`) factorises the KKT matrix with
    QDLDL (an unpivoted LDL', its order and symbolic factorisation computed once) and
    corrects the guessed active set up to ``direct_max_tries`` times (twice that once the
    corrections cycle and go one change at a time; ``direct_damped_restarts`` restarts with
    delta x10 after a correction that adds more than 5 % of the variables); a corrected
    active set that ``direct_update_max_solves`` solves with the last factorisation can
    reach is solved through a Schur complement instead of a new factorisation.  The
    composite step's relaxed QP and, for all-equality NLPs, its normal step go there too.
    """

    qp_eps_max: float = 1e-3  # loosest OSQP eps_abs/eps_rel (far from the solution)
    qp_eps_min: float = 1e-6  # tightest OSQP eps_abs/eps_rel
    qp_eps_factor: float = 1e-2  # OSQP eps per unit of the scaled KKT error
    polish_below: float = 1e-2  # OSQP polishing once the KKT error is below this
    qp_max_iter: int = 4000  # OSQP iterations per QP (one retry with 10x)
    osqp: Mapping[str, Any] = field(default_factory=dict)  # OSQP settings (names as OSQP's)
    direct_qp: bool = True  # try the direct KKT solve first
    direct_max_tries: int = 10  # active-set corrections before OSQP takes over
    direct_soc_max_tries: int = 4  # the same for a second-order correction (which starts
    # from the step's active set)
    direct_relaxed_max_tries: int = 20  # the same for the composite step's relaxed QP
    # (feasible by construction, its active set guessed from the normal step)
    direct_delta_min: float = 1e-9  # smallest nonzero inertia correction of the direct solve
    # (absolute); an unpivoted LDL' of a singular Hessian block needs it
    direct_inequalities: bool = True  # the direct solve also for NLPs with inequality rows
    direct_damped_restarts: int = 2  # restarts with delta x10 when an active-set correction
    # adds more than 5 % of the variables at once (DirectKKT.solve)
    direct_update_max_solves: int = 16  # an active set this few solves with the last
    # factorisation away (one per changed bound or row, two if it couples, counted since
    # the factorisation) is solved through a Schur complement instead of a new
    # factorisation (most corrections change a few indices, so this saves many
    # factorisations; ``bench/nlp_backends.py --options`` compares); 0: always factorise

    def __post_init__(self):
        _coerce(self)
        if self.direct_update_max_solves < 0:
            raise ValueError("direct_update_max_solves must be >= 0 (0: no Schur-complement "
                             f"updates), got {self.direct_update_max_solves}")
        object.__setattr__(self, "osqp", MappingProxyType(dict(self.osqp or {})))

    def __reduce__(self):  # (a mappingproxy does not pickle; backends go to workers)
        return QPOptions, tuple(dict(v) if isinstance(v, MappingProxyType) else v
                                for v in (getattr(self, f.name)
                                          for f in dataclasses.fields(self)))

    @property
    def osqp_settings(self) -> dict[str, Any]:
        """Settings of every OSQP setup: pinid's defaults, then the user's ``osqp``."""
        settings = {
            "verbose": False,
            "warm_starting": True,
            "polishing": False,
            "adaptive_rho": True,
            "max_iter": self.qp_max_iter,  # per QP; one retry with 10x
            "eps_prim_inf": 1e-6,
            "eps_dual_inf": 1e-6,
            "polish_refine_iter": 50,
        }
        settings.update(self.osqp)
        return settings


@dataclass(frozen=True)
class BarrierOptions:
    """An interior first phase (:mod:`backends.sqp.barrier`): before the SQP proper, SQP
    solves of the log-barrier problems min f - mu sum(log(x - lbx) + log(ubx - x)) for a
    falling mu (Fiacco & McCormick's barrier method; mu's schedule, the barrier error
    test and the fraction-to-the-boundary rule as in IPOPT, Waechter & Biegler, Math.
    Program. 106, 2006, sec. 2.1 and 3.1), each to a barrier KKT error of
    ``barrier_tol_factor`` x mu or ``barrier_phase_max_iter`` iterations.  It runs from
    starts that violate the constraints (``barrier_infeasible_start_only``); off with
    ``barrier_mu_init = 0``.
    """

    barrier_mu_init: float = 0.1  # first barrier weight mu (IPOPT's mu_init; 0: no interior
    # phase)
    barrier_mu_final: float = 1e-3  # the interior phase ends once mu falls below this
    barrier_mu_factor: float = 0.2  # mu <- min(factor mu, mu ** power) (IPOPT's kappa_mu)
    barrier_mu_power: float = 1.5  # (IPOPT's theta_mu)
    barrier_tol_factor: float = 1.0  # a phase ends at barrier KKT error <= this x mu
    # (IPOPT's kappa_eps is 10; a looser phase leaves the central path earlier, and on NLPs
    # with several local minima the SQP then more often ends in another one)
    barrier_phase_max_iter: int = 60  # SQP iterations per barrier problem at most (fewer
    # cut phases short and, as a looser tolerance, can lead to another local minimum)
    barrier_infeasible_start_only: bool = True  # skip the phase from a start that meets
    # the constraints (max violation <= constr_viol_tol): the phase is for becoming feasible
    fraction_to_boundary: float = 0.99  # a step keeps this fraction of the distance to
    # each bound (IPOPT's tau_min), so the iterates stay strictly inside

    def __post_init__(self):
        _coerce(self)
        if not self.barrier_mu_init >= 0.0:
            raise ValueError(f"barrier_mu_init must be >= 0, got {self.barrier_mu_init}")
        if not 0.0 < self.barrier_mu_factor < 1.0:
            raise ValueError(f"barrier_mu_factor must be in (0, 1), got "
                             f"{self.barrier_mu_factor}")
        if not 1.0 < self.barrier_mu_power < 2.0:
            raise ValueError(f"barrier_mu_power must be in (1, 2), got "
                             f"{self.barrier_mu_power}")
        if not 0.0 < self.fraction_to_boundary < 1.0:
            raise ValueError(f"fraction_to_boundary must be in (0, 1), got "
                             f"{self.fraction_to_boundary}")
        if self.barrier_phase_max_iter < 1:
            raise ValueError(f"barrier_phase_max_iter must be >= 1, got "
                             f"{self.barrier_phase_max_iter}")

    def schedule(self) -> list[float]:
        """The barrier weights of the interior phase, first to last (empty if off)."""
        mus, mu = [], self.barrier_mu_init
        while mu >= self.barrier_mu_final and mu > 0.0:
            mus.append(mu)
            mu = min(self.barrier_mu_factor * mu, mu ** self.barrier_mu_power)
        return mus


_GROUPS = {"termination": TerminationOptions, "hessian": HessianOptions,
           "globalisation": GlobalisationOptions, "infeasibility": InfeasibilityOptions,
           "qp": QPOptions, "barrier": BarrierOptions}


@dataclass(frozen=True)
class SqpOptions:
    """All sqp-osqp options; ``verbose`` prints a per-iteration log."""

    termination: TerminationOptions = field(default_factory=TerminationOptions)
    hessian: HessianOptions = field(default_factory=HessianOptions)
    globalisation: GlobalisationOptions = field(default_factory=GlobalisationOptions)
    infeasibility: InfeasibilityOptions = field(default_factory=InfeasibilityOptions)
    qp: QPOptions = field(default_factory=QPOptions)
    barrier: BarrierOptions = field(default_factory=BarrierOptions)
    verbose: bool = False

    @classmethod
    def from_flat(cls, **flat) -> SqpOptions:
        """Options from flat keywords (``max_iter=100, hessian="gn-exact"``)."""
        return cls().replace(**flat)

    def replace(self, **flat) -> SqpOptions:
        """A copy with flat keywords changed; TypeError naming an unknown one."""
        changes: dict[str, dict[str, Any]] = {}
        verbose = bool(flat.pop("verbose", self.verbose))
        for name, value in flat.items():
            group = _GROUP_OF.get(name)
            if group is None:
                raise TypeError(f"unknown sqp-osqp option {name!r}")
            changes.setdefault(group, {})[name] = value
        groups = {g: dataclasses.replace(getattr(self, g), **kw) for g, kw in changes.items()}
        return dataclasses.replace(self, verbose=verbose, **groups)


_GROUP_OF = {f.name: group for group, kind in _GROUPS.items()
             for f in dataclasses.fields(kind)}
