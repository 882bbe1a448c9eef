"""The driver: :func:`minimize`, one run of one method from a start point to a stop.

It checks the options, evaluates the start, then asks the method for one step at a
time, records each accepted step in the history and asks the stopping test whether
to stop (see :mod:`.stopping`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from numpy.typing import ArrayLike

from .evaluation import Array, ProblemLike, _Evaluator
from .methods import _METHOD_CLASSES, DEFAULT_MAX_ITERATIONS, METHODS
from .stopping import (
    DECREMENT_TOLERANCE,
    FLOOR_TOLERANCE,
    Criteria,
    History,
    SolverResult,
    Stop,
    StoppingTest,
)


def minimize(
    problem: ProblemLike,
    x0: ArrayLike,
    method: str = "lbfgs",
    *,
    max_iterations: int | None = None,
    gradient_tolerance: float | None = None,
    decrement_tolerance: float = DECREMENT_TOLERANCE,
    cost_change_tolerance: float = 1e-15,
    step_tolerance: float = 1e-13,
    max_time: float | None = None,
    callback: Callable[[int, Array, float, float], bool | None] | None = None,
    verbose: bool = False,
    log_every: int = 10,
    **method_options: Any,
) -> SolverResult:
    r"""Minimise a cost on a Riemannian manifold.

    Runs a Riemannian descent method from ``x0``: every iteration steps along a
    direction :math:`\eta_k` in the tangent space by the exponential map,
    :math:`x_{k+1} = \exp_{x_k}(\alpha_k\eta_k)`, until one of the tolerances below
    holds.  Any object with a ``manifold``, ``cost`` and Riemannian ``gradient``
    will do (a :class:`~casteljau.objective.FittingProblem` is one; see the example).

    Parameters
    ----------
    problem : ProblemLike
        Object with ``manifold``, ``cost(x)``, ``gradient(x)`` (Riemannian) and
        optionally ``cost_and_gradient(x)`` (see the module docstring).
    x0 : array_like
        Starting point on ``problem.manifold``.
    method : {"lbfgs", "cg", "gradient_descent"}
        ``"gradient_descent"`` -- the paper's Algorithm 1 with the Armijo rule (24):
        :math:`x_{k+1} = \exp_{x_k}(-s_k\operatorname{grad}F(x_k))`, :math:`s_k = \beta^m\alpha`
        with the smallest :math:`m \ge 0` such that

        .. math:: F(x_k) - F(\exp_{x_k}(-s_k\operatorname{grad}F(x_k)))
                  \ge \sigma s_k \|\operatorname{grad}F(x_k)\|_{x_k}^2 .

        The paper prints :math:`\|\operatorname{grad}F\|` without the square; the square
        is the Armijo rule of Absil–Mahony–Sepulchre (2008), Def. 4.2.2, which the paper
        cites and Manopt implements, and the only version invariant under scaling
        of :math:`F`.  The trial step restarts at :math:`\alpha` every iteration (the
        paper's rule).  Trial points cost one ``cost`` each, the accepted point one
        ``gradient``.  Options: ``armijo_beta`` (:math:`\beta`, 0.5),
        ``armijo_sigma`` (:math:`\sigma`, 1e-4), ``initial_step`` (:math:`\alpha`, 1.0),
        ``max_backtracks`` (60; :math:`\beta^{60} \approx 10^{-18}`).

        ``"lbfgs"`` -- Riemannian L-BFGS: :math:`x_{k+1} = \exp_{x_k}(\alpha_k\eta_k)`,
        :math:`\eta_k = -H_k\operatorname{grad}F(x_k)` by the two-loop recursion over the
        last ``memory`` pairs :math:`s_j = P(\alpha_j\eta_j)`,
        :math:`y_j = \operatorname{grad}F(x_{j+1}) - P\operatorname{grad}F(x_j)`
        (:math:`P` the parallel transport along the step; all pairs are transported
        to the current iterate every iteration), initial scaling
        :math:`H^0 = \gamma\,\mathrm{id}`, :math:`\gamma = \langle s, y\rangle/\langle y, y\rangle`
        of the newest pair; pairs with :math:`\langle s, y\rangle \le 10^{-10}\|s\|\|y\|`
        are dropped.  First trial step :math:`\alpha = 1`.  In the first iteration
        :math:`\eta = -\operatorname{grad}F` with first trial step length
        :math:`\min(\|\operatorname{grad}F\|, \ell_0)`, :math:`\ell_0` =
        ``initial_step_length`` (1.0: one unit of geodesic distance, a sane scale
        on compact manifolds, which neither overshoots wildly for a large gradient
        nor stalls -- the bracketing phase extends a short trial by 2–10× per
        evaluation).  When :math:`\eta` is not a descent direction or its line search
        fails, the memory is cleared and :math:`-\operatorname{grad}F` searched, first trial
        :math:`\alpha = \gamma` of the dropped memory.  Options: ``memory`` (10),
        ``wolfe_c1`` (1e-4), ``wolfe_c2`` (0.9), ``initial_step_length`` (1.0),
        ``max_line_search_evaluations`` (30).

        ``"cg"`` -- Riemannian nonlinear conjugate gradients, Polak–Ribière+:
        :math:`\eta_{k+1} = -g_{k+1} + \beta_{k+1}P\eta_k` with :math:`g = \operatorname{grad}F`,
        :math:`y = g_{k+1} - Pg_k` and
        :math:`\beta_{k+1} = \max\bigl(0, \langle g_{k+1}, y\rangle/\|g_k\|^2\bigr)`;
        ``beta_rule="hager_zhang"`` uses instead
        :math:`\beta = \langle y - 2P\eta_k\|y\|^2/\langle P\eta_k, y\rangle, g_{k+1}\rangle
        /\langle P\eta_k, y\rangle`, bounded below by
        :math:`-1/(\|\eta_k\|\min(0.01, \|g_k\|))` (Hager & Zhang 2005).
        Restarts with :math:`-g` every ``restart_every`` iterations (default: the
        manifold dimension, 50 if unknown), when :math:`\eta` is not a descent
        direction, or when its line search fails.  First trial step
        :math:`\alpha^0 = -\varphi'(0)/(\kappa\|\eta\|^2)`, the minimiser of the quadratic
        model with the curvature :math:`\kappa = \langle s, y\rangle/\langle s, s\rangle`
        measured along the last step :math:`s = P(\alpha_k\eta_k)` (Nocedal–Wright's
        (3.60) when :math:`\kappa \le 0`; the first iteration as for L-BFGS).  Options:
        ``restart_every``, ``beta_rule`` (``"polak_ribiere"``), ``wolfe_c1`` (1e-4),
        ``wolfe_c2`` (0.1 -- Nocedal–Wright's value for CG; 0.9 makes the directions
        far less conjugate: 5–10× more iterations in our tests),
        ``initial_step_length`` (1.0), ``max_line_search_evaluations`` (30).

        L-BFGS and CG share a strong Wolfe line search (bracketing and zoom with
        cubic interpolation, Nocedal–Wright Alg. 3.5/3.6) along
        :math:`\alpha \mapsto \exp_x(\alpha\eta)`.
    max_iterations : int, optional
        Default 5000 for ``"lbfgs"`` and ``"cg"``, 50000 for ``"gradient_descent"``
        (linear convergence: an ill-conditioned fit can need tens of thousands of
        Armijo steps to reach the default tolerances).
    gradient_tolerance : float, optional
        Stop when :math:`\|\operatorname{grad}F(x_k)\| \le` this times
        :math:`\|\operatorname{grad}F(x_0)\|` (relative to the start, so that the test
        does not depend on the units of the cost).  Default 1e-9 for a problem without a
        ``preconditioner``; unused for one with (see ``decrement_tolerance``) unless given.
    decrement_tolerance : float
        For a problem with a ``preconditioner(x, g)`` (an inverse Hessian ``P``, such as
        :class:`~casteljau.objective.FittingProblem`'s flat Hessian): converged when the
        Newton decrement :math:`\tfrac12\langle g, Pg\rangle` (on a quadratic with the
        exact ``P``, :math:`F - F_*`) is at most this times :math:`|F|`, or at most the
        problem's ``decrement_floor()`` (its rounding floor) if larger.  Scale-free: it
        depends neither on the units of the cost nor on the start.  Default 1e-18.  Such a
        problem is reported ``converged`` only when this test holds, whatever stopped
        the solver.
    cost_change_tolerance : float
        Stop when :math:`|F(x_k) - F(x_{k+1})| \le` this :math:`\cdot\max(|F(x_k)|, \text{tiny})`.
        Default 1e-15 (a few units of rounding: the cost no longer changes).
    step_tolerance : float
        Stop when :math:`d(x_k, x_{k+1}) \le` this. Default 1e-13 (the paper uses 1e-15
        for its R³ example).
    max_time : float, optional
        Stop after this many seconds (checked once per iteration).
    callback : callable, optional
        ``callback(iteration, x, cost, gradient_norm)``, called at iteration 0 and
        after every accepted step; returning ``True`` stops with reason ``"callback"``.
    verbose : bool
        Print one line every ``log_every`` iterations and the final reason.
    log_every : int
        See ``verbose``.
    **method_options
        Options of the chosen method, listed above; unknown ones raise ``ValueError``.

    Returns
    -------
    SolverResult
        ``converged`` is ``True`` when one of the three tolerances stopped the
        solver.  A cost change or step length below its tolerance counts only where
        the step promised little (a first-order decrease at the rounding floor) or the
        gradient has fallen to ``STATIONARY_FRACTION`` (1e-3) of the start's;
        otherwise the stop is reported as ``"stalled, not converged: ..."`` (a kink of
        the cost, e.g. at a cut locus, or an inaccurate gradient).  A problem may define
        ``cost_noise(f)``, the absolute rounding noise of a cost value ``f``, which raises
        the floor below; for such a problem a (quasi-)Newton or first Armijo step whose
        predicted decrease is already below the floor is not tried at all (the reason
        then says so), which saves the line-search evaluations that could only measure
        noise; such a cost is taken to be non-negative, and a start whose cost
        is below its noise (zero up to rounding: a sum of squares at its minimum)
        returns at iteration 0.  A line search that finds no decrease at all stops the solver: for a
        wrong gradient (reason ``"line search failed ..."``), or -- the usual case --
        at the rounding floor of the cost, where cost differences are
        rounding noise although the gradient is still above ``gradient_tolerance``.
        The failure counts as converged only in that second case, recognised by a
        predicted first-order decrease :math:`\alpha_0|\varphi'(0)|` of the first trial
        step (maximised over the directions tried; for L-BFGS this is the
        quasi-Newton decrement, about :math:`2(F - F_*)`) of at most
        :math:`\max(\text{cost\_change\_tolerance}, 10^{-9})\,|F(x)|`
        (``FLOOR_TOLERANCE``) or ``cost_noise(f)`` if larger, or by a last accepted step
        that decreased the cost by at most that much with a gradient fallen as above
        (superlinear convergence stalled at the floor, where the
        quasi-Newton model no longer predicts the noise-dominated cost); the reason
        then reads ``"converged to the rounding floor of the cost ..."``.  Costs built from second
        differences of many samples (the paper's N = 1601) carry rounding noise of
        order :math:`10^{-12}|F|`, far above
        :math:`\varepsilon`, and their gradients noise amplified by :math:`1/\Delta s^3`,
        which near the floor can make the quasi-Newton model promise a decrease
        hundreds of times the noise that no step delivers: such fits typically end
        this way, with gradient norms of 1e-4 to 1e-7 and costs correct to about
        1e-10 relative.

    Raises
    ------
    ValueError
        For an unknown ``method`` or method option, a negative tolerance,
        ``max_iterations`` or ``max_time``, ``log_every < 1``, or an ``x0`` the
        problem refuses (a :class:`~casteljau.objective.FittingProblem` refuses one
        of the wrong shape or off the manifold).

    See Also
    --------
    fit : Builds a fitting problem and minimises it.

    Notes
    -----
    Every accepted step satisfies :math:`F(x_{k+1}) \le F(x_k)` (checked on the
    computed values), so ``history["cost"]`` is non-increasing and ``x`` is the
    best point visited among the iterates -- except a step taken at the rounding
    floor of the cost (found by the slope alone, ``history["floor"]`` true), which may
    raise the computed cost by up to its rounding noise.

    The tolerance criteria are tested in the order gradient, cost change, step;
    then the callback, ``max_iterations`` and ``max_time``.  A start whose gradient
    is exactly zero returns at iteration 0.

    Precision: the cost is known to about :math:`\varepsilon|F|`, so near a minimiser
    with Hessian scale :math:`L` points are resolved to about
    :math:`\sqrt{2\varepsilon|F|/L}` only (``1e-8`` for :math:`F \approx 5`,
    :math:`L \approx 15`).  Problems whose gradient cannot reach ``gradient_tolerance``
    stop by the cost-change criterion or a line search at the rounding floor.  The
    cost-change criterion looks at a single step; with gradient descent on an
    ill-conditioned problem one Armijo step can decrease the cost by less than
    ``1e-15`` relative long before the minimiser (the Armijo test only asks for
    :math:`\sigma s\|g\|^2`): set ``cost_change_tolerance=0`` there and rely on the
    gradient and step tolerances.

    The line searches run along :math:`\alpha \mapsto \exp_x(\alpha\eta)`; points where
    the cost raises ``ValueError`` or is not finite count as infinitely expensive
    (the search backtracks), and a last such error is quoted in a failure reason.

    Examples
    --------
    The Riemannian centre of mass of three points on the sphere: the minimiser of
    :math:`f(x) = \tfrac12\sum_i d(x, p_i)^2`, whose gradient is
    :math:`-\sum_i \log_x p_i`; by symmetry it is :math:`(1, 1, 1)/\sqrt3`.

    >>> import numpy as np, casteljau
    >>> S2 = casteljau.Sphere(2)
    >>> points = np.eye(3)
    >>> class CentreOfMass:
    ...     manifold = S2
    ...     def cost(self, x):
    ...         return 0.5 * float(np.sum(S2.dist(x, points) ** 2))
    ...     def gradient(self, x):
    ...         return -np.sum(S2.log(x, points), axis=0)
    >>> result = casteljau.minimize(CentreOfMass(), np.array([1.0, 0.0, 0.0]))
    >>> result.converged
    True
    >>> np.round(result.x * np.sqrt(3), 6)
    array([1., 1., 1.])
    >>> round(result.cost, 6)  # 3/2 · arccos(1/√3)²
    1.368945
    """
    if method not in _METHOD_CLASSES:
        raise ValueError(
            f"minimize: unknown method {method!r}; valid methods: {', '.join(map(repr, METHODS))}"
        )
    if max_iterations is None:
        max_iterations = DEFAULT_MAX_ITERATIONS[method]
    criteria = Criteria(
        max_iterations,
        gradient_tolerance,
        cost_change_tolerance,
        step_tolerance,
        max_time,
        callback,
        decrement_tolerance,
    )
    if int(log_every) < 1:
        raise ValueError(f"minimize: log_every must be at least 1, got {log_every}")
    log_every = int(log_every)

    ev = _Evaluator(problem, max(cost_change_tolerance, FLOOR_TOLERANCE))
    solver = _METHOD_CLASSES[method](ev, **method_options)
    M = ev.manifold

    start = time.perf_counter()
    x, f, g = ev.start(x0)
    gnorm = float(M.norm(x, g))
    history = History(start)
    history.record(0, f, gnorm, math.nan, math.nan)
    if verbose:
        history.log(method)

    test = StoppingTest(criteria, ev, gnorm, start)

    def decrement(x, g):
        return ev.decrement(x, g) if test.by_decrement else None

    k = 0
    stop: Stop | None = test.at_start(x, f, gnorm, decrement(x, g))
    while stop is None:
        step = solver.step(x, f, g, gnorm)
        if step is None:
            stop = test.after_failure(
                f,
                gnorm,
                history.previous_cost,
                solver.predicted_decrease,
                solver.model_at_floor,
                ev.last_error,
                decrement(x, g),
            )
            break
        # the line searches guarantee this (floor steps: up to the cost's rounding noise)
        allowed = f + ev.rounding_floor(f) if step.floor else f
        if not step.cost <= allowed:
            raise RuntimeError("minimize: internal error, a step increased the cost")
        length = step.length(M, x)
        k += 1
        f_old = f
        x, f, g = step.x, step.cost, step.gradient
        gnorm = float(M.norm(x, g))
        history.record(k, f, gnorm, step.alpha, length, step.floor)
        stop = test.after_step(
            k, x, f_old, f, gnorm, length, solver.predicted_decrease, decrement(x, g)
        )
        if verbose and (k % log_every == 0 or stop is not None):
            history.log(method)

    if stop.converged and not (math.isfinite(f) and math.isfinite(gnorm)):
        # no tolerance can vouch for a point whose cost or gradient overflowed
        stop = Stop(
            False,
            f"not converged: the cost {f:.3g} or the gradient norm {gnorm:.3g} is not finite "
            f"(was: {stop.reason})",
        )
    elapsed = time.perf_counter() - start
    if verbose:
        print(
            f"{method}: {'converged' if stop.converged else 'stopped'} after {k} iterations "
            f"({elapsed:.3g} s): {stop.reason}"
        )
    return SolverResult(
        x=x,
        cost=f,
        gradient_norm=gnorm,
        iterations=k,
        converged=stop.converged,
        reason=stop.reason,
        cost_evaluations=ev.cost_evaluations,
        gradient_evaluations=ev.gradient_evaluations,
        time=elapsed,
        method=method,
        history=history.data,
    )
