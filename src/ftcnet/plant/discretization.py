"""Exact zero-order-hold discretisation and fast propagation of linear dynamics.

:func:`zoh` gives, for ``dx/dt = A x + B u`` with ``u`` held over a step ``h``, the exact
update ``x+ = Ad x + Bd u`` from ``[[Ad, Bd], [0, I]] = expm([[A, B], [0, 0]] h)`` (Van
Loan 1978, "Computing integrals involving the matrix exponential"), with
:func:`expm_small` (Higham's scaling and squaring, as :func:`scipy.linalg.expm`); the
crane caches the matrices per (parameters, step). :func:`propagate` runs many steps of
one such update for a whole input sequence without a Python loop per step:
:class:`ModalPropagator` where ``Ad`` has a well-conditioned eigenvector matrix
(independent first-order recursions in :func:`scipy.signal.lfilter`),
:class:`BlockPropagator` otherwise (a defective ``Ad``, e.g. a frictionless
free-wheeling drum: blocks of ``m`` steps, each one product with a precomputed
block-Toeplitz matrix); :func:`make_propagator` chooses. docs/design.md §7.9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

__all__ = [
    "BlockPropagator",
    "ModalPropagator",
    "Propagator",
    "expm_small",
    "make_propagator",
    "propagate",
    "zoh",
]

#: Largest condition number of the eigenvector matrix the modal propagator accepts.
MAX_MODAL_CONDITION = 1e6


def zoh(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ``(A, B)`` over ``dt_s``.

    Parameters
    ----------
    a : np.ndarray
        ``(n, n)`` state matrix.
    b : np.ndarray
        ``(n, m)`` input matrix.
    dt_s : float
        Step, s.

    Returns
    -------
    ad, bd:
        ``x+ = ad x + bd u``.
    """
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    e = expm_small(aug * dt_s)
    ad, bd = e[:n, :n].copy(), e[:n, n:].copy()
    # a state with a zero row in A and B is constant: keep it exactly (a held drum
    # must not drift by rounding)
    frozen = ~a.any(axis=1) & ~b.any(axis=1)
    if frozen.any():
        ad[frozen] = np.eye(n)[frozen]
        bd[frozen] = 0.0
    return ad, bd


# Higham (2005), "The scaling and squaring method for the matrix exponential
# revisited", SIAM J. Matrix Anal. Appl. 26(4): Pade [13/13] coefficients and theta_13.
_PADE13 = (
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
    40840800.0, 960960.0, 16380.0, 182.0, 1.0,
)
_THETA13 = 5.371920351148152


def expm_small(m: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: scaling and squaring, Pade [13/13].

    Higham's (2005) algorithm with numpy's own linear algebra. Equal to
    :func:`scipy.linalg.expm` to rounding (tests/plant compare them); used instead of it
    because scipy's bundled multithreaded BLAS makes a 5 x 5 exponential take
    milliseconds on a busy 2-core machine, numpy's tens of microseconds.

    Parameters
    ----------
    m : np.ndarray
        ``(k, k)`` matrix.
    """
    norm = float(np.max(np.sum(np.abs(m), axis=0))) if m.size else 0.0
    s = max(0, math.ceil(math.log2(norm / _THETA13))) if norm > _THETA13 else 0
    a = m / (2.0**s)
    b = _PADE13
    ident = np.eye(m.shape[0])
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a4 @ a2
    u_low = b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * ident
    u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2) + u_low)
    v_low = b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * ident
    v = a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2) + v_low
    r = np.linalg.solve(v - u, v + u)
    for _ in range(s):
        r = r @ r
    return r


@dataclass(frozen=True)
class BlockPropagator:
    """Precomputed block matrices of ``x+ = ad x + bv u + c`` for scalar inputs ``u``.

    Attributes
    ----------
    powers : np.ndarray
        ``(m, n, n)``: ``ad^(k+1)`` for ``k = 0..m-1``.
    toeplitz : np.ndarray
        ``(m, m * n)``: row ``j``, column block ``k``: ``ad^(k-j) bv`` if ``j <= k``
        (the state after step ``k`` from the input of step ``j``), else 0.
    constant : np.ndarray
        ``(m, n)``: the state after step ``k`` from the constant term alone.
    """

    powers: np.ndarray
    toeplitz: np.ndarray
    constant: np.ndarray

    @classmethod
    def build(cls, ad: np.ndarray, bv: np.ndarray, c: np.ndarray, m: int) -> BlockPropagator:
        """Precompute for block length ``m``.

        Parameters
        ----------
        ad : np.ndarray
            ``(n, n)``.
        bv : np.ndarray
            ``(n,)`` input column.
        c : np.ndarray
            ``(n,)`` constant term.
        m : int
            Block length, steps.
        """
        n = ad.shape[0]
        powers = np.empty((m, n, n))
        p = np.eye(n)
        # impulse[k] = ad^k bv, const[k] = sum_{i<=k} ad^i c
        impulse = np.empty((m, n))
        const = np.empty((m, n))
        acc = np.zeros(n)
        for k in range(m):
            impulse[k] = p @ bv
            acc = acc + p @ c
            const[k] = acc
            p = ad @ p
            powers[k] = p
        toe = np.zeros((m, m, n))
        for j in range(m):
            toe[j, j:, :] = impulse[: m - j]
        return cls(powers=powers, toeplitz=toe.reshape(m, m * n), constant=const)


@dataclass(frozen=True)
class ModalPropagator:
    """``x+ = ad x + bv u + c`` in the eigenbasis of ``ad`` (``ad = V diag(lam) V^-1``).

    Attributes
    ----------
    lam : np.ndarray
        ``(n,)`` eigenvalues (complex in general).
    vecs : np.ndarray
        ``(n, n)`` eigenvectors ``V``.
    inv : np.ndarray
        ``V^-1``.
    beta, gamma : np.ndarray
        ``V^-1 bv`` and ``V^-1 c``.
    """

    lam: np.ndarray
    vecs: np.ndarray
    inv: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray

    @classmethod
    def build(cls, ad: np.ndarray, bv: np.ndarray, c: np.ndarray) -> ModalPropagator | None:
        """Decompose ``ad``; ``None`` if its eigenvectors are ill-conditioned.

        Parameters
        ----------
        ad : np.ndarray
            The ``(n, n)`` discrete state matrix.
        bv : np.ndarray
            The ``(n,)`` input column.
        c : np.ndarray
            The ``(n,)`` constant term.

        Returns
        -------
        ModalPropagator | None
            The propagator, or None when the eigenvectors' condition number exceeds
            :data:`MAX_MODAL_CONDITION` (or they are not finite).
        """
        lam, vecs = np.linalg.eig(ad)
        if not np.isfinite(vecs).all() or np.linalg.cond(vecs) > MAX_MODAL_CONDITION:
            return None
        if np.all(lam.imag == 0.0) and np.all(vecs.imag == 0.0):  # the usual case: real
            lam, vecs = lam.real.copy(), vecs.real.copy()
        inv = np.linalg.inv(vecs)
        return cls(lam=lam, vecs=vecs, inv=inv, beta=inv @ bv, gamma=inv @ c)

    def run(self, x0: np.ndarray, u: np.ndarray) -> np.ndarray:
        """States after each step, ``(steps, n)``.

        Parameters
        ----------
        x0 : np.ndarray
            The ``(n,)`` state at the start.
        u : np.ndarray
            The ``(steps,)`` input of each step.

        Returns
        -------
        np.ndarray
            The states, real.
        """
        z0 = self.inv @ x0
        modes = np.empty((self.lam.shape[0], u.shape[0]), dtype=self.lam.dtype)
        for j, lam in enumerate(self.lam):
            drive = self.beta[j] * u + self.gamma[j]
            modes[j] = lfilter([1.0], [1.0, -lam], drive, zi=[lam * z0[j]])[0]
        # einsum, not a BLAS product: a 3 x 3 by 3 x N product is slow through GEMM
        return np.real(np.einsum("rj,jk->kr", self.vecs, modes))


Propagator = BlockPropagator | ModalPropagator


def make_propagator(ad: np.ndarray, bv: np.ndarray, c: np.ndarray) -> Propagator:
    """The modal propagator where it is well conditioned, else the block one.

    Parameters
    ----------
    ad, bv, c : np.ndarray
        ``x+ = ad x + bv u + c`` with ``(n, n)``, ``(n,)``, ``(n,)``.
    """
    modal = ModalPropagator.build(ad, bv, c)
    if modal is not None:
        return modal
    return BlockPropagator.build(ad, bv, c, 64)


def propagate(prop: Propagator, x0: np.ndarray, u: np.ndarray) -> np.ndarray:
    """States after each of ``len(u)`` steps of ``x+ = ad x + bv u + c``.

    Parameters
    ----------
    prop : Propagator
        The block matrices (from :meth:`BlockPropagator.build`).
    x0 : np.ndarray
        ``(n,)`` initial state.
    u : np.ndarray
        ``(steps,)`` input of each step.

    Returns
    -------
    np.ndarray
        ``(steps, n)``: row ``k`` is the state after step ``k``.
    """
    x0 = np.asarray(x0, dtype=float)
    u = np.asarray(u, dtype=float)
    if isinstance(prop, ModalPropagator):
        return prop.run(x0, u)
    m, n = prop.constant.shape
    steps = u.shape[0]
    nb = -(-steps // m)
    padded = np.zeros(nb * m)
    padded[:steps] = u
    blocks = padded.reshape(nb, m)
    forced = (blocks @ prop.toeplitz).reshape(nb, m, n) + prop.constant
    # chain the block-initial states
    starts = np.empty((nb, n))
    last = prop.powers[m - 1]
    x = x0
    for i in range(nb):
        starts[i] = x
        x = last @ x + forced[i, m - 1]
    out = np.einsum("kst,bt->bks", prop.powers, starts) + forced
    return out.reshape(nb * m, n)[:steps]
