"""Model-based relative-entropy stochastic search (MORE, Abdolmaleki et al. 2015).

Each iteration fits a quadratic surrogate ``R(theta) ~ theta^T A theta + a^T theta + c``
to the latest samples by (ridge) regression and moves the Gaussian search distribution
to the maximiser of the surrogate's expectation under two bounds:

    KL(pi || q) <= epsilon,    H(pi) >= beta,    beta = gamma (H(q) - H_0) + H_0,

q the current distribution. The solution is Gaussian in closed form. Everything is done
in the coordinates z = L^-1 (theta - mu) that make q = N(0, I) (L L^T = Sigma): with
Lagrange multipliers eta (KL) and omega (entropy),

    F = (eta I - 2 A)^-1,   mu_z = F a,   Sigma_z = (eta + omega) F.

For a given eta the entropy bound gives omega in closed form (H grows with
``log(eta + omega)``), and eta is the smallest value whose KL is at most epsilon
(bisection on log eta: the KL falls as eta grows), which is where the dual is minimal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robolearn.policy_search import distribution as dist
from robolearn.policy_search.method import MethodConfig, SearchMethod, param
from robolearn.policy_search.registry import register

__all__ = ["MORE", "MOREConfig", "fit_quadratic", "more_step"]

_LOG_2PIE = math.log(2.0 * math.pi) + 1.0


@dataclass(frozen=True)
class MOREConfig(MethodConfig):
    """MORE: quadratic surrogate, KL and entropy bounds, closed-form Gaussian update."""

    epsilon: float = param(2.0, "KL bound per iteration, KL(new || old)", check="positive")
    gamma: float = param(0.99, "entropy bound beta = gamma (H(old) - H_0) + H_0 (1: the "
                         "entropy may not fall)", check="unit")
    entropy_floor: float = param(-75.0, "H_0 of the entropy bound (nats)", check="finite")
    surrogate: str = param("full", "quadratic term of the surrogate: full or diagonal",
                           check="choice", choices=("full", "diagonal"))
    reuse: int = param(4, "iterations of samples the surrogate is fitted to (the newest)",
                       check="count")
    ridge: float = param(1e-6, "ridge penalty of the regression (standardised features and "
                         "returns)", check="non_negative")

    def min_samples(self) -> tuple[int, str]:
        return 2, "method more"

    def label(self) -> str:
        return f"MORE, KL<={self.epsilon:g}, gamma={self.gamma:g}"


def _features(z: np.ndarray, surrogate: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Regression features [1, z, quadratic terms] and the index pairs of the quadratic terms."""
    n, d = z.shape
    if surrogate == "diagonal":
        i = j = np.arange(d)
    else:
        i, j = np.triu_indices(d)
    return np.hstack([np.ones((n, 1)), z, z[:, i] * z[:, j]]), i, j


def fit_quadratic(z: np.ndarray, r: np.ndarray, *, surrogate: str = "full",
                  ridge: float = 1e-6) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares fit ``r ~ z^T A z + a^T z + c``; returns (A symmetric, a, c).

    The penalty ``ridge`` acts on every coefficient but the constant; with 0 and at
    least as many samples as coefficients the fit interpolates an exact quadratic.
    """
    phi, i, j = _features(z, surrogate)
    k = phi.shape[1]
    reg = np.full(k, float(ridge))
    reg[0] = 0.0
    gram, rhs = phi.T @ phi + np.diag(reg) * len(r), phi.T @ r
    try:
        coef = np.linalg.solve(gram, rhs)
    except np.linalg.LinAlgError:  # too few samples and no ridge: the least-norm fit
        coef = np.linalg.lstsq(gram, rhs, rcond=None)[0]
    d = z.shape[1]
    quad = coef[1 + d:]
    a_mat = np.zeros((d, d))
    a_mat[i, j] += 0.5 * quad
    a_mat[j, i] += 0.5 * quad
    return a_mat, coef[1:1 + d], float(coef[0])


def _state(eta: float, lam: np.ndarray, av: np.ndarray, beta_z: float
           ) -> tuple[float, np.ndarray, float, float]:
    """(eta + omega, the mean in the eigenbasis of A, KL, entropy) of the MORE solution."""
    d = lam.size
    f = 1.0 / (eta - 2.0 * lam)  # eigenvalues of F
    log_f = float(np.sum(np.log(f)))
    # entropy of (eta + omega) F: d/2 log(2 pi e) + 1/2 (d log s + sum log f) >= beta_z
    s = max(eta, math.exp((2.0 * beta_z - d * _LOG_2PIE - log_f) / d))
    m = f * av
    kl = 0.5 * (s * np.sum(f) + m @ m - d - d * math.log(s) - log_f)
    ent = 0.5 * (d * _LOG_2PIE + d * math.log(s) + log_f)
    return s, m, float(kl), float(ent)


def more_step(a_mat: np.ndarray, a_vec: np.ndarray, epsilon: float, entropy_loss: float
              ) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The MORE update from q = N(0, I) for the surrogate (A, a) in whitened coordinates.

    ``entropy_loss`` is H(q) - beta, what the new entropy may lose. Returns the new mean,
    covariance, eta and omega. KL(new || q) <= epsilon and H(new) >= H(q) - entropy_loss
    hold to rounding.
    """
    d = a_vec.size
    lam, vecs = np.linalg.eigh(0.5 * (a_mat + a_mat.T))
    av = vecs.T @ a_vec
    beta_z = 0.5 * d * _LOG_2PIE - entropy_loss
    eta_min = max(0.0, 2.0 * float(lam.max()))
    lo = eta_min * (1.0 + 1e-12) + 1e-12
    if _state(lo, lam, av, beta_z)[2] <= epsilon:
        eta = lo
    else:
        hi = max(1.0, 2.0 * lo)
        while _state(hi, lam, av, beta_z)[2] > epsilon:
            hi *= 4.0
        lo_l, hi_l = math.log(lo), math.log(hi)
        for _ in range(200):
            mid = 0.5 * (lo_l + hi_l)
            if _state(math.exp(mid), lam, av, beta_z)[2] > epsilon:
                lo_l = mid
            else:
                hi_l = mid
            if hi_l - lo_l < 1e-13:
                break
        eta = math.exp(hi_l)
    s, m, _, _ = _state(eta, lam, av, beta_z)
    f = 1.0 / (eta - 2.0 * lam)
    return vecs @ m, (vecs * (s * f)) @ vecs.T, eta, s - eta


@register
class MORE(SearchMethod):
    """MORE with a full-covariance Gaussian (see the module docstring).

    The surrogate is fitted in the whitened coordinates of the current distribution to
    the samples of the last ``reuse`` iterations, with the returns standardised (MORE's
    update does not depend on an affine change of the returns; the regression's ridge
    penalty is then scale-free). ``surrogate full`` has 1 + D + D(D+1)/2 coefficients
    (66 in 10 dimensions: 4 iterations of 25 samples), ``diagonal`` 1 + 2 D.
    """

    name = "more"
    rank = 60
    Config = MOREConfig
    config: MOREConfig

    def _distribution(self, mu0, sigma0, seed) -> dist.FullGaussian:
        return dist.FullGaussian(mu0, sigma0, seed)

    def _setup(self) -> None:
        self._buffer: list[tuple[np.ndarray, np.ndarray]] = []
        self.last_eta = math.nan
        self.last_omega = math.nan

    def _update(self, thetas: np.ndarray, returns: np.ndarray) -> None:
        c, d = self.config, self.dist
        ok = np.isfinite(returns)
        self._buffer = [*self._buffer, (thetas[ok], returns[ok])][-c.reuse:]
        th = np.vstack([t for t, _ in self._buffer])
        r = np.concatenate([x for _, x in self._buffer])
        if r.size < 2 or not np.std(r) > 0:
            return
        chol = dist.cov_factor(d.cov)
        z = np.linalg.lstsq(chol, (th - d.mu).T, rcond=None)[0].T
        y = (r - r.mean()) / r.std()
        a_mat, a_vec, _ = fit_quadratic(z, y, surrogate=c.surrogate, ridge=c.ridge)
        h_old = dist.entropy_full(d.cov) if np.all(np.linalg.eigvalsh(d.cov) > 0) else -math.inf
        loss = (1.0 - c.gamma) * (h_old - c.entropy_floor) if math.isfinite(h_old) else 0.0
        mz, cz, self.last_eta, self.last_omega = more_step(a_mat, a_vec, c.epsilon, max(loss, 0.0))
        d.mu = d.mu + chol @ mz
        cov = chol @ cz @ chol.T
        d.cov = 0.5 * (cov + cov.T)
