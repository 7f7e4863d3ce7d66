"""Independent pure-numpy adaptive Kalman filter, written from thesis eqs. 3.5-3.15.

It shares no code with controllers/akf.py: full 12x12 matrices, Python lists for the window,
eq. 3.15 evaluated with full outer products and full Delta matrices, then Q projected onto its
diagonal with absolute values (the documented choices of the CasADi filter: filtered-state
zeta of eq. 3.12, window primed with N predict-only samples under Q0, predict-only and no
adaptation on invalid samples, Euler angles wrapped to [-pi, pi)). `q_rule` 'recursion' feeds
the rectified Q back into eq. 3.15; 'estimate' carries eq. 3.15 on the unrectified estimate and
rectifies only the Q the filter uses.
"""

from __future__ import annotations

import numpy as np


def wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def myers_tapley(zetas: list[np.ndarray], deltas: list[np.ndarray]) -> np.ndarray:
    """Batch window estimate Q = 1/(N-1) sum (z_j - zbar)(z_j - zbar)^T - (1/N) sum Delta_j.

    Eq. 3.15 is the sliding-window recursion of this estimate (the telescoped form).
    """
    zs = np.array(zetas)
    dev = zs - zs.mean(axis=0)
    n = len(zetas)
    return dev.T @ dev / (n - 1) - sum(deltas) / n


class AkfReference:
    """Step by step: `step(z, valid)` -> (pose, rate, q_diag), like the StepFunction's y."""

    def __init__(self, window, dt, s_diag, q0_diag, p0_diag, q_rule="recursion"):
        self.n = int(window)
        self.feed_back_rectified = q_rule == "recursion"
        self.a = np.eye(12)
        self.a[:6, 6:] = dt * np.eye(6)  # A_{i,i+6} = T (after eq. 3.7)
        self.h = np.hstack([np.eye(6), np.zeros((6, 6))])  # H = [I 0] (eq. 3.8)
        self.s = np.diag(s_diag)
        self.q0 = np.diag(q0_diag)
        self.p0 = np.diag(p0_diag)
        self.started = False
        self.psi = np.zeros(12)
        self.p = np.zeros((12, 12))
        self.q = self.q0.copy()  # the Q eq. 3.7 uses
        self.q_est = self.q0.copy()  # the Q_{k-1} eq. 3.15 adds to
        self.zbar = np.zeros(12)
        self.zetas: list[np.ndarray] = []
        self.deltas: list[np.ndarray] = []

    def step(self, z: np.ndarray, valid: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not self.started:
            if valid:
                self._start(np.asarray(z, float))
        elif valid:
            self._update(np.asarray(z, float))
        else:
            self.psi = self.a @ self.psi
            self.psi[3:6] = wrap(self.psi[3:6])
            self.p = self.a @ self.p @ self.a.T + self.q
        q = np.diag(self.q).copy() if self.started else np.diag(self.q0).copy()
        return self.psi[:6].copy(), self.psi[6:].copy(), q

    def _start(self, z: np.ndarray) -> None:
        self.started = True
        self.psi = np.concatenate([z[:3], wrap(z[3:]), np.zeros(6)])
        self.p = self.p0.copy()
        self.q = self.q0.copy()
        self.q_est = self.q0.copy()
        self.zbar = np.zeros(12)
        # N virtual predict-only samples: zeta = 0, Delta = A P A^T - (A P A^T + Q0) = -Q0.
        self.zetas = [np.zeros(12) for _ in range(self.n)]
        self.deltas = [-self.q0.copy() for _ in range(self.n)]

    def _update(self, z: np.ndarray) -> None:
        a, h, n = self.a, self.h, self.n
        psi_prev, p_prev = self.psi, self.p
        psi_pred = a @ psi_prev  # eq. 3.6
        p_pred = a @ p_prev @ a.T + self.q  # eq. 3.7
        k = p_pred @ h.T @ np.linalg.inv(h @ p_pred @ h.T + self.s)  # eq. 3.9
        innov = z - h @ psi_pred
        innov[3:] = wrap(innov[3:])
        psi = psi_pred + k @ innov  # eq. 3.10
        psi[3:6] = wrap(psi[3:6])
        p = p_pred - k @ h @ p_pred  # eq. 3.11
        zeta = psi - a @ psi_prev  # eq. 3.12 with the filtered state
        zeta[3:6] = wrap(zeta[3:6])
        delta = a @ p_prev @ a.T - p  # eq. 3.13
        z_old, d_old = self.zetas.pop(0), self.deltas.pop(0)
        zbar = self.zbar + (zeta - z_old) / n  # eq. 3.14
        dz, do = zeta - zbar, z_old - zbar
        q = self.q_est + (
            np.outer(dz, dz)
            - np.outer(do, do)
            + (n - 1) / n * (d_old - delta)
            + np.outer(zeta - z_old, zeta - z_old) / n
        ) / (n - 1)  # eq. 3.15
        self.q = np.diag(np.abs(np.diag(q)))
        self.q_est = self.q if self.feed_back_rectified else q
        self.zetas.append(zeta)
        self.deltas.append(delta)
        self.psi, self.p, self.zbar = psi, p, zbar
