"""pinid's own SQP with OSQP subproblems (backend name ``"sqp-osqp"``).

QP at iterate x with multipliers lam (CasADi sign convention, L = f + lam_g'g + lam_x'x):

    min_d  1/2 d'P d + q'd   s.t.  lbg - g <= J d <= ubg - g,   lbx - x <= d <= ubx - x

* Hessian (:mod:`.convexify`): exact Lagrangian Hessian H(x, lam_g), made convex *without
  changing the QP solution* by a Finsler/augmented-Lagrangian term on the equality
  constraints, P = H + delta I + mu (J_E'J_E + sum_fixed e_i e_i'), q = grad f - mu J_E' b_E.
  mu is the smallest tried value for which a sparse LDL' (CasADi "ldl") shows P positive
  definite; delta is an inertia-correcting regularisation that grows when no mu <= mu_max
  works and shrinks after full steps.  Fallbacks/options: eigenvalue modification
  ("abs"/"clip") on the connected blocks of the Hessian sparsity graph, or Gauss-Newton
  (nlp.residuals).
* QP (:mod:`.qp`): one persistent ``osqp.OSQP`` per QP kind per solve; P (upper-triangular
  CSC) and A = [J; E] (E selects bounded variables) have fixed sparsity patterns with
  structural zeros kept, so every ``update(Px=..., Ax=...)`` has the same lengths.  Primal
  and dual warm starts, accuracy tightened with the KKT error, polishing near the end.
* Direct KKT acceleration (:mod:`.kkt`): the QP restricted to a guessed active set
  (bounds and inequality rows) is solved by one sparse LDU of its KKT matrix with
  IPOPT-style inertia correction (P = H + delta I, convex on the active constraints' null
  space, delta >= ``direct_delta_min``); the answer is taken only if the QP's KKT
  conditions hold (every bound and inequality, multiplier signs), else OSQP solves the QP
  as above.  Its active set is corrected by primal-dual active-set steps (Hintermueller,
  Ito & Kunisch 2003), one change at a time (Murty's least-index rule) once they cycle;
  a step that hits more than 5 % of the bounds at once restarts with delta x10
  (``direct_damped_restarts``).  A corrected active set a few indices from the last
  factorised one is solved through that factorisation and a small Schur complement, its
  inertia by Haynsworth's additivity (Bartlett & Biegler's QPSchur, 2006;
  ``direct_update_max_solves``).
* Globalisation (:mod:`.globalisation`): the filter line search of Waechter & Biegler
  (2005, 2006) on (||viol(g)||_1, f), with the violation kept below max(1, its value at
  x0) and a second-order correction; the l1 merit line search (Byrd-Nocedal-Waltz penalty
  update) where no step length passes the filter, or alone with ``line_search="merit"``.
  Infeasible linearisations (:mod:`.restoration`):
  composite step (Gauss-Newton normal step, optimality QP with bounds relaxed by its
  residual; Byrd-Omojokun, as in Nocedal & Wright 2006, sec. 18.5), Levenberg-Marquardt
  restoration, local-infeasibility detection.  The relaxed QP is feasible by construction
  and goes to the direct solve first (active set guessed from the normal step); on NLPs
  whose rows are all equalities so does the normal step (a bound-constrained least-squares
  problem, its KKT matrix quasi-definite), and after a failed direct solve at an infeasible
  point the composite step comes before OSQP.  A step from a failed QP is never taken.
* Interior first phase (:mod:`.barrier`, :class:`BarrierOptions`): from a start that
  violates the constraints, SQP solves of the log-barrier problems
  min f - mu sum(log(x - lbx) + log(ubx - x)) for mu = 0.1, 0.02, 0.0028 (IPOPT's mu
  schedule), each to a barrier KKT error of mu (IPOPT: 10 mu) or 60 iterations, every
  step keeping 1 % of the distance to each bound (fraction to the boundary); then the SQP
  proper.  The barrier keeps the iterates off the bounds while they become feasible, as
  IPOPT's do: from starts far from feasible, an SQP without it can end in other local
  minima than IPOPT's; with it, its iterates follow a path closer to IPOPT's.
  ``barrier_mu_init=0`` turns it off.
* Termination (:mod:`.termination`): IPOPT-like scaled KKT error <= tol with
  constr_viol_tol, dual_inf_tol, compl_inf_tol is the only "converged" by default; an
  acceptable-level stop (acceptable_tol for acceptable_iter iterations, as in IPOPT) only
  when asked for (``acceptable_iter > 0``), reported as converged with a message saying so.
  Iteration and wall-time limits end as ``iteration_limit``, local infeasibility as
  ``infeasible``, a line search that finds no step as ``failed``.

Modules: :mod:`.options` (grouped options), :mod:`.model` (CasADi functions),
:mod:`.sparsity` (fixed patterns), :mod:`.subproblem` (the QP of an iterate),
:mod:`.qpresult` (a QP's answer, from :mod:`.qp` or :mod:`.kkt`),
:mod:`.loop` (the main loop), :mod:`.barrier` (the interior phase), :mod:`.backend`
(:class:`SqpOsqpBackend`).
"""

from .backend import SqpOsqpBackend
from .options import (
    BarrierOptions,
    GlobalisationOptions,
    HessianOptions,
    InfeasibilityOptions,
    QPOptions,
    SqpOptions,
    TerminationOptions,
)

__all__ = ["SqpOsqpBackend", "SqpOptions", "TerminationOptions", "HessianOptions",
           "GlobalisationOptions", "InfeasibilityOptions", "QPOptions", "BarrierOptions"]
