"""Gradient descent with the Armijo rule (the paper's Algorithm 1, eq. (24))."""

from __future__ import annotations

from typing import Any, ClassVar

from .base import _Method
from .line_search import _armijo


class _GradientDescent(_Method):
    name = "gradient_descent"
    options: ClassVar[dict[str, Any]] = {
        "armijo_beta": 0.5,
        "armijo_sigma": 1e-4,
        "initial_step": 1.0,
        "max_backtracks": 60,
    }

    def validate(self) -> None:
        if not 0.0 < self.armijo_beta < 1.0:
            raise ValueError(f"minimize: armijo_beta must lie in (0, 1), got {self.armijo_beta}")
        if not 0.0 < self.armijo_sigma < 1.0:
            raise ValueError(f"minimize: armijo_sigma must lie in (0, 1), got {self.armijo_sigma}")
        if not self.initial_step > 0.0:
            raise ValueError(f"minimize: initial_step must be positive, got {self.initial_step}")
        if int(self.max_backtracks) < 0:
            raise ValueError("minimize: max_backtracks must be non-negative")

    def step(self, x, f, g, gnorm):
        self.predicted_decrease = self.initial_step * gnorm**2
        if self.ev.cost_noise is not None and self.predicted_decrease <= self.ev.rounding_floor(f):
            # as for the Wolfe methods' models: a first trial step that can gain no more
            # than the rounding floor of a problem that knows its noise is not tried
            step = self._newton_floor_step(x, f, g)
            self.model_at_floor = step is None
            return step
        step = _armijo(
            self.ev,
            x,
            f,
            g,
            gnorm,
            self.initial_step,
            self.armijo_beta,
            self.armijo_sigma,
            int(self.max_backtracks),
        )
        # Where Armijo finds no decrease the cost is at its rounding floor (or the gradient
        # is wrong): a problem with a Newton decrement is polished by preconditioned steps
        # that shrink it, since the paper's descent alone cannot resolve the point further.
        return step if step is not None else self._newton_floor_step(x, f, g)
