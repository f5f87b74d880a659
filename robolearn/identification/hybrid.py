"""Rigid-body model plus Gaussian-process residuals: :class:`HybridGP` (scikit-learn GPs).

The "RBD model as mean function" variant of Nguyen-Tuong & Peters, "Using model
knowledge for learning inverse dynamics" (ICRA 2010). Hyper-parameters come from an
exact GP on a random subset (default 300 samples); prediction is the sparse
subset-of-regressors / DTC mean over all training data with 500 inducing inputs, so
10k training samples fit in seconds.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from sklearn.base import clone

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.identification.base import EstimatorBase, check_U
from robolearn.identification.least_squares import OLS, WLS, RigidBodyEstimator
from robolearn.identification.metrics import nmse
from robolearn.identification.physical import PhysicalLS
from robolearn.progress import progress

__all__ = ["GP_MAX_ITER", "RBD_ESTIMATORS", "HybridGP"]

#: The parametric part of a :class:`HybridGP`, by name (the rigid-body estimators).
RBD_ESTIMATORS = {"ols": OLS, "wls": WLS, "physical": PhysicalLS}


#: L-BFGS-B iterations of the GP marginal-likelihood fit: bounds the fit time (uncapped fits
#: took 7-55 s on 10k pend2d/Spinbot samples; capped ones 5-15 s with held-out nMSE within
#: ~5% of the uncapped fits in our runs).
GP_MAX_ITER = 60


def _lbfgs_capped(obj_func, initial_theta, bounds):
    import scipy.optimize

    res = scipy.optimize.minimize(obj_func, initial_theta, method="L-BFGS-B", jac=True,
                                  bounds=bounds, options={"maxiter": GP_MAX_ITER})
    return res.x, res.fun


class HybridGP(EstimatorBase):
    """Rigid-body model plus a per-joint Gaussian-process residual.

    The residual ``u - u_rbd`` of each joint is modelled by a GP with an ARD
    squared-exponential kernel on the standardised inputs ``[q, dq, ddq]``
    (Nguyen-Tuong & Peters 2010, "RBD as mean function"). To stay usable on
    10k+ training samples it is a *sparse approximation*:

    1. kernel hyper-parameters by scikit-learn's exact GP marginal likelihood on a
       random subset of ``n_subset`` samples (``O(n_subset^3)``);
    2. with those hyper-parameters, the subset-of-regressors / DTC predictive mean
       on *all* training samples with ``n_inducing`` inducing inputs drawn from the
       training inputs: ``mu(x) = k_m(x) (s^2 K_mm + K_mN K_Nm)^-1 K_mN r``
       (Quinonero-Candela & Rasmussen 2005), ``O(N n_inducing^2)``.

    ``n_inducing=0`` keeps the exact GP of step 1 (subset of data only).

    Parameters
    ----------
    model, armature, viscous, coulomb, offsets, seed
        As for :class:`OLS` (``seed`` also draws the GP subsets).
    rbd : {"ols", "wls", "physical"} or an unfitted OLS, WLS or PhysicalLS
        The parametric part, fitted on all training data: by name, built with this
        estimator's ``model``, ``armature``, ``viscous``, ``coulomb``, ``offsets`` and ``seed``; as an
        estimator, a clone of it (its own model and columns), whose parameters
        ``get_params(deep=True)`` shows and ``set_params(rbd__name=...)`` sets.
    n_subset : int
        Samples for the hyper-parameter fit of each joint's GP.
    n_inducing : int
        Inducing inputs of the sparse predictor (0: exact GP on the subset).
    n_restarts : int
        Extra random restarts of the GP marginal-likelihood optimiser.

    Attributes
    ----------
    rbd_ : fitted parametric estimator
    gps_ : list of GaussianProcessRegressor, one per joint (hyper-parameters)
    inducing_ : ndarray (n_inducing, 3n) standardised inducing inputs (if sparse)
    weights_ : list of ndarray (n_inducing,) sparse predictor weights per joint
    x_mean_, x_scale_ : input standardisation
    """

    def __init__(self, model="spinbot", *, armature: bool | None = None, viscous: bool | None = None,
                 coulomb: bool | None = None, offsets: bool = False, seed: int = 0,
                 rbd: str | RigidBodyEstimator = "ols", n_subset: int = 300, n_inducing: int = 500,
                 n_restarts: int = 0) -> None:
        self.model, self.armature, self.viscous, self.coulomb = model, armature, viscous, coulomb
        self.offsets, self.seed, self.rbd = offsets, seed, rbd
        self.n_subset, self.n_inducing, self.n_restarts = n_subset, n_inducing, n_restarts

    def fit(self, X: np.ndarray, U: np.ndarray) -> HybridGP:
        if isinstance(self.rbd, str):
            if self.rbd not in RBD_ESTIMATORS:
                raise ParameterError("rbd", f"unknown {self.rbd!r} (choose from {sorted(RBD_ESTIMATORS)})")
            rbd = RBD_ESTIMATORS[self.rbd](
                self.model, armature=self.armature, viscous=self.viscous, coulomb=self.coulomb,
                offsets=self.offsets, seed=self.seed,
            )
        elif isinstance(self.rbd, RigidBodyEstimator):
            rbd = clone(self.rbd)
        else:
            raise ParameterError("rbd", f"must be one of {sorted(RBD_ESTIMATORS)} or a rigid-body "
                                        f"estimator (OLS, WLS, PhysicalLS), got {self.rbd!r}")
        validate.integer("n_subset", self.n_subset, minimum=2)
        validate.integer("n_inducing", self.n_inducing, minimum=0)
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        self.rbd_ = rbd = rbd.fit(X, U)
        X = np.asarray(X, dtype=float)
        U = check_U(U, X.shape[0], rbd.regressor_.n_joints)
        resid = U - rbd.predict(X)
        rng = np.random.default_rng(self.seed)
        N = X.shape[0]
        idx = rng.choice(N, size=min(int(self.n_subset), N), replace=False)
        self.x_mean_ = X.mean(axis=0)
        scale = X.std(axis=0)
        self.x_scale_ = np.where(scale > 0, scale, 1.0)
        Z_all = (X - self.x_mean_) / self.x_scale_
        Z = Z_all[idx]
        d = X.shape[1]
        m = min(int(self.n_inducing), N)
        self.inducing_ = Z_all[rng.choice(N, size=m, replace=False)] if m else None
        self._offsets: list[tuple[Any, Any]] = []
        self.gps_, self.weights_ = [], []
        for j in progress(range(U.shape[1]), desc="GP residual per joint"):
            kernel = ConstantKernel(1.0, (1e-4, 1e4)) * RBF(
                np.ones(d), (1e-2, 1e3)
            ) + WhiteKernel(1e-2, (1e-8, 1e1))
            gp = GaussianProcessRegressor(
                kernel, normalize_y=True, n_restarts_optimizer=int(self.n_restarts),
                random_state=int(rng.integers(2**31 - 1)), optimizer=_lbfgs_capped,
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # bound-hitting hyper-parameters are fine here
                gp.fit(Z, resid[idx, j])
            self.gps_.append(gp)
            if m:
                self.weights_.append(self._sparse_weights(gp, Z_all, resid[:, j]))
        self.n_features_in_ = X.shape[1]
        self.nmse_ = nmse(U, self.predict(X))
        return self

    def _sparse_weights(self, gp, Z: np.ndarray, r: np.ndarray):
        """DTC weights ``(s^2 K_mm + K_mN K_Nm)^-1 K_mN r`` in the GP's normalised units."""
        signal, noise = gp.kernel_.k1, gp.kernel_.k2.noise_level
        mean, std = float(r.mean()), float(r.std()) or 1.0
        y = (r - mean) / std
        Kmm = signal(self.inducing_)
        A = noise * Kmm
        b = np.zeros(Kmm.shape[0])
        for start in range(0, Z.shape[0], 4096):  # K_mN K_Nm in blocks (memory)
            Kmn = signal(self.inducing_, Z[start : start + 4096])
            A += Kmn @ Kmn.T
            b += Kmn @ y[start : start + 4096]
        self._offsets.append((mean, std))
        # A is PSD but can be ill-conditioned (tiny learned noise, close inducing inputs):
        # a symmetric eigen-solve that drops the numerically null directions
        import scipy.linalg

        w, V = scipy.linalg.eigh(A)
        keep = w > 1e-12 * w.max()
        return V[:, keep] @ ((V[:, keep].T @ b) / w[keep])

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Joint forces (N, n): the rigid-body prediction plus each joint's GP residual."""
        self.check_fitted()
        X = np.asarray(X, dtype=float)
        out = self.rbd_.predict(X)
        Z = (X - self.x_mean_) / self.x_scale_
        for j, gp in enumerate(self.gps_):
            if self.inducing_ is None:
                out[:, j] += gp.predict(Z)
            else:
                mean, std = self._offsets[j]
                out[:, j] += mean + std * (gp.kernel_.k1(Z, self.inducing_) @ self.weights_[j])
        return out


