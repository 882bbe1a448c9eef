"""Riemannian L-BFGS: the two-loop recursion over transported pairs, with a Wolfe search."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from .base import _WolfeMethod
from .evaluation import Array

# cosine below which an L-BFGS pair counts as lacking positive curvature
_CURVATURE_COSINE = 1e-10


class _LBFGS(_WolfeMethod):
    name = "lbfgs"
    options: ClassVar[dict[str, Any]] = {
        "memory": 10,
        "precondition": True,
        "wolfe_c1": 1e-4,
        "wolfe_c2": 0.9,
        "initial_step_length": 1.0,
        "max_line_search_evaluations": 30,
    }

    def validate(self) -> None:
        super().validate()
        if int(self.memory) < 1:
            raise ValueError(f"minimize: memory must be at least 1, got {self.memory}")
        self.pairs: list[tuple[Array, Array, float]] = []  # (s, y, <s, y>) at the iterate
        self.gamma = math.nan  # scaling of H⁰ = γP (or γ id), from the newest pair
        self.gamma_preconditioned = False

    def _direction(self, x: Array, g: Array) -> Array:
        r"""Two-loop recursion: :math:`\eta = -H_k\operatorname{grad}F`, :math:`H^0 = \gamma P`."""
        q = g.copy()
        coefficients = []
        for s, y, sy in reversed(self.pairs):
            a = self._inner(x, s, q) / sy
            coefficients.append(a)
            q -= a * y
        z = self._precondition(x, q) if self.gamma_preconditioned else None
        r = self.gamma * (q if z is None else z)
        for (s, y, sy), a in zip(self.pairs, reversed(coefficients), strict=True):
            r += (a - self._inner(x, y, r) / sy) * s
        return -r

    def step(self, x, f, g, gnorm):
        self.predicted_decrease = 0.0
        self.model_at_floor = False
        step = None
        scale = math.nan
        if self.pairs:
            eta = self._direction(x, g)
            slope = self._descent_slope(x, g, eta, gnorm)
            if slope is not None:
                step = self._search(x, f, eta, slope, 1.0, model=True, g=g)
                if self.model_at_floor:
                    return None
            if step is None:  # not a descent direction, or the search failed: restart
                scale = self.gamma
                self.pairs.clear()
                self.restarts += 1
        if step is None:
            z = self._precondition(x, g)
            step = self._steepest(x, f, g, gnorm, scale, z)
            if self.model_at_floor:
                return None
            if step is None and z is not None:  # a poor preconditioner: plain gradient
                step = self._steepest(x, f, g, gnorm, scale)
        if step is None:
            return None
        # carry the memory to the new iterate and add the newest pair: every vector in one
        # batched transport (the manifold maps are batched over leading axes)
        keep = self.pairs[max(0, len(self.pairs) + 1 - int(self.memory)) :]
        vectors = [v for s, y, _ in keep for v in (s, y)] + [step.alpha * step.eta, g]
        moved = self._transport(x, step, np.stack(vectors))
        s_all = np.concatenate([moved[0:-2:2], moved[-2:-1]])
        y_all = np.concatenate([moved[1:-2:2], (step.gradient - moved[-1])[None]])
        sy, ss, yy = (
            np.atleast_1d(self.M.inner(step.x, a, b))
            for a, b in ((s_all, y_all), (s_all, s_all), (y_all, y_all))
        )
        self.pairs = [
            (s_all[k], y_all[k], float(sy[k]))
            for k in range(len(s_all))
            if yy[k] > 0.0 and sy[k] > _CURVATURE_COSINE * math.sqrt(max(ss[k] * yy[k], 0.0))
        ]
        if self.pairs:
            # γ = <s, y>/<y, P y> of the newest pair (1 on a quadratic with P = Hess⁻¹)
            _, y, sy = self.pairs[-1]
            py = self._precondition(step.x, y)
            self.gamma_preconditioned = py is not None
            self.gamma = sy / self._inner(step.x, y, y if py is None else py)
        return step
