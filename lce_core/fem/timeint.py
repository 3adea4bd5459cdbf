"""Newmark time integration of the displacement (β, γ scheme, Section 6).

Written with arithmetic only, so the same expressions serve UFL (the trial
displacement in the weak form, Δt a Constant) and numpy (the commit of an
accepted step).
"""

from __future__ import annotations


class Newmark:
    def __init__(self, beta: float, gamma: float):
        self.beta, self.gamma = beta, gamma

    def acceleration(self, u, u_n, v_n, a_n, dt):
        """a = (u - u_n - Δt v_n)/(β Δt²) - (1 - 2β)/(2β) a_n."""
        b = self.beta
        return (u - u_n - dt * v_n) / (b * dt**2) - (1.0 - 2.0 * b) / (2.0 * b) * a_n

    def velocity(self, a, v_n, a_n, dt):
        """v = v_n + Δt [(1 - γ) a_n + γ a]."""
        g = self.gamma
        return v_n + dt * ((1.0 - g) * a_n + g * a)
