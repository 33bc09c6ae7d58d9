"""The fault measure as a cost on v̇ (issue 14 §1; ``docs/math.md`` § "Acceleration level: the fault term").

For one term f = scale · kᵀWk (2) over m hinge/slide joints (k = g, a or θ̂ of
``ftqp.measures.general``, Dk its m × nv Jacobian in qvel coordinates) let y = W½k, so f = scale ‖y‖²,
ẏ = W½Dk v and ÿ = W½Dk v̇ + W½Ḋk v. The term asks y to follow the critically damped law

    ÿ_ref = −K_d ẏ − K_p y          (y → 0 exponentially, so f → 0)

as a soft acceleration task with Jacobian W½Dk:  ½ w scale ‖W½Dk v̇ − ÿ_ref‖²  (the Ḋk v term is
dropped: it is quadratic in v and not available from the measure kernels). Expanding f along the
step, f(t + τ) ≈ scale ‖y + τ ẏ + ½τ² ÿ‖², and asking it to vanish at a horizon τ gives the same
law with K_p = 2/τ², K_d = 2/τ: the PD form is the second-order expansion of f with its horizon
made a gain. ``type: minimum_norm`` is the same QP without this term; f is still reported.
"""

from __future__ import annotations

import numpy as np

from ftqp.errors import InputError


def sqrt_psd(W: np.ndarray) -> np.ndarray:
    """The symmetric square root W½ of a positive semidefinite W."""
    W = np.asarray(W, dtype=float)
    lam, V = np.linalg.eigh(0.5 * (W + W.T))
    if lam.size and lam[0] < -1e-9 * max(1.0, float(np.max(np.abs(lam)))):
        raise InputError(f"W must be positive semidefinite (eigenvalue {lam[0]:.3g})")
    return (V * np.sqrt(np.clip(lam, 0.0, None))) @ V.T


class FaultTerm:
    """One measure term: its GeneralModel (own MjData), W½ and the PD gains (see the module text)."""

    def __init__(self, wb, term, kp: float, kd: float):
        from ftqp.measures.general import GeneralModel

        self.term = term
        self.gm = GeneralModel(wb.model, None if term.joints is None else list(term.joints))
        self.out = self.gm.empty()
        if term.W.shape != (self.gm.m, self.gm.m):
            raise InputError(f"W of the {term.kind} term must be {self.gm.m}×{self.gm.m} (its joints)")
        self.set_weights(term.W)
        self.kp, self.kd = float(kp), float(kd)
        self.J = np.zeros((self.gm.m, wb.nv))
        self.r = np.zeros(self.gm.m)

    def set_weights(self, W: np.ndarray) -> None:
        """The term's weight matrix W (m × m, symmetric PSD) and its square root W½."""
        self.W = np.array(W, dtype=float)
        self.Wh = sqrt_psd(self.W)

    def drop_joint(self, name: str) -> None:
        """A failed joint leaves the measure: its row and column of W zeroed (as at velocity level)."""
        if name in self.gm.names:
            i = self.gm.names.index(name)
            W = self.W.copy()
            W[i, :] = 0.0
            W[:, i] = 0.0
            self.set_weights(W)

    def compute(self, q: np.ndarray, v: np.ndarray) -> float:
        """f of this term at q; J = W½Dk and r = ÿ_ref for the cost."""
        self.gm.compute(np.ascontiguousarray(q, dtype=float), self.out)
        k, dk = self.out.measure(self.term.kind)
        y = self.Wh @ k
        np.matmul(self.Wh, dk, out=self.J)
        yd = self.J @ v
        self.r[:] = -self.kd * yd - self.kp * y
        return float(self.term.scale * (k @ self.W @ k))


__all__ = ["FaultTerm", "sqrt_psd"]
