"""Scaled parameters of the reward, and their derivatives.

Per class c (dimension d): ``log w_c``; ``log sigma_i`` (i < d), the diagonal of the Cholesky
factor L of the covariance ``R_c = L L^T``; and the off-diagonals relative to their row's
diagonal, ``L_ij = rho_ij sigma_i`` (i > j). Shared: ``log q_i``, the diagonal of Q. Every
theta gives positive-definite Q and R_c, and each coordinate has a natural unit scale (a step of
1 multiplies a weight or a width by e), which is what the optimisers need.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.model.types import ClassParams


@dataclass(frozen=True)
class ParamLayout:
    """Where each parameter sits in theta.

    Parameters
    ----------
    dim: d. classes: class names fitted, in order. learn_q: whether diag(Q) is part of theta.
    """

    dim: int
    classes: tuple[str, ...]
    learn_q: bool = False

    @property
    def per_class(self) -> int:
        d = self.dim
        return 1 + d + d * (d - 1) // 2

    @property
    def size(self) -> int:
        return len(self.classes) * self.per_class + (self.dim if self.learn_q else 0)

    def class_slice(self, name: str) -> slice:
        i = self.classes.index(name)
        return slice(i * self.per_class, (i + 1) * self.per_class)

    def q_slice(self) -> slice:
        start = len(self.classes) * self.per_class
        return slice(start, start + (self.dim if self.learn_q else 0))

    # -- packing ---------------------------------------------------------------------------
    def class_theta(self, params: ClassParams) -> np.ndarray:
        """theta block (per_class,) of one class from its weight and covariance."""
        d = self.dim
        L = np.linalg.cholesky(params.covariance)
        diag = np.diag(L)
        rho = [L[i, j] / diag[i] for i in range(d) for j in range(i)]
        return np.array([np.log(abs(params.weight)), *np.log(diag), *rho])

    def class_params(self, block: np.ndarray, sign: float = 1.0) -> ClassParams:
        L = self.cholesky(block)
        return ClassParams(sign * float(np.exp(block[0])), L @ L.T)

    def cholesky(self, block: np.ndarray) -> np.ndarray:
        d = self.dim
        sigma = np.exp(block[1 : 1 + d])
        L = np.diag(sigma)
        k = 1 + d
        for i in range(d):
            for j in range(i):
                L[i, j] = block[k] * sigma[i]
                k += 1
        return L

    def pack(self, classes: dict[str, ClassParams], q_diag: np.ndarray | None = None) -> np.ndarray:
        theta = np.zeros(self.size)
        for name in self.classes:
            theta[self.class_slice(name)] = self.class_theta(classes[name])
        if self.learn_q:
            assert q_diag is not None
            theta[self.q_slice()] = np.log(q_diag)
        return theta

    def unpack(self, theta: np.ndarray, signs: dict[str, float] | None = None) -> dict[str, ClassParams]:
        signs = signs or {}
        return {n: self.class_params(theta[self.class_slice(n)], signs.get(n, 1.0)) for n in self.classes}

    def q_diag(self, theta: np.ndarray, default: np.ndarray) -> np.ndarray:
        return np.exp(theta[self.q_slice()]) if self.learn_q else np.asarray(default, float)

    # -- derivatives -----------------------------------------------------------------------
    def class_derivatives(self, theta: np.ndarray, name: str, sign: float = 1.0):
        """d w / d theta (P,) and d P / d theta (d, d, P) for one class (P = R^-1)."""
        d = self.dim
        sl = self.class_slice(name)
        block = theta[sl]
        L = self.cholesky(block)
        R = L @ L.T
        Pm = np.linalg.inv(R)
        dW = np.zeros(self.size)
        dW[sl.start] = sign * np.exp(block[0])
        dP = np.zeros((d, d, self.size))
        sigma = np.exp(block[1 : 1 + d])
        # d L / d (log sigma_i): row i of L scales with sigma_i
        for i in range(d):
            dL = np.zeros((d, d))
            dL[i, : i + 1] = L[i, : i + 1]
            dR = dL @ L.T + L @ dL.T
            dP[:, :, sl.start + 1 + i] = -Pm @ dR @ Pm
        k = 1 + d
        for i in range(d):
            for j in range(i):
                dL = np.zeros((d, d))
                dL[i, j] = sigma[i]
                dR = dL @ L.T + L @ dL.T
                dP[:, :, sl.start + k] = -Pm @ dR @ Pm
                k += 1
        return dW, dP

    def q_derivatives(self, theta: np.ndarray) -> np.ndarray:
        """d Q / d theta (d, d, P) for a diagonal Q = diag(exp(theta_q))."""
        d = self.dim
        dQ = np.zeros((d, d, self.size))
        if self.learn_q:
            q = np.exp(theta[self.q_slice()])
            for i in range(d):
                dQ[i, i, self.q_slice().start + i] = q[i]
        return dQ
