"""A parametric model of what an electromagnetic tracker measures, and its fit to paired samples.

The device measures the 3×3 matrix ``M`` (receiver coil i × transmitter dipole j) and reports
the ideal-dipole pose that explains it (:mod:`arreg.calib.physics.ideal_solver`). The model
predicts ``M`` at a TRUE receiver2transmitter pose ``(p, R)`` (transmitter frame, metres):

.. math:: M(θ; p, R) = C R^T \\left(\\left(T(p) + k\\,T(p - s)\\,D\\right) G + B_0 + \\textstyle\\sum_i p_i B_i\\right)

* ``C`` (9 parameters): the receiver's coil matrix (gains, non-orthogonality, cross-talk,
  the triad's rotation in its housing), acting in the receiver frame — the only part that
  makes the error depend on the receiver's orientation;
* ``G`` (8): the transmitter's coil matrix; its mean diagonal is fixed to 1 because only the
  product of the receiver's and the transmitter's common gains is observable (``C`` takes it);
* a permeable floor plane ``z = depth`` as one image dipole at ``s = (0, 0, 2·depth)`` with
  moment ``k·diag(-1, -1, 1)·G`` (2: ``floor_depth_m``, ``floor_coefficient``), the largest
  low-order distortion of a lab whose transmitter hangs above a metal floor;
* an affine background field ``B_0 + Σ p_i B_i`` (36: ``background_B{0..3}{row}{col}``, column j
  the field while transmitter dipole j is on): what metal farther away (conduits, monitors,
  a cart) adds over the volume, to first order in position.

What the model leaves (other metal, higher-order field shape) depends on position and is
left to a position table (:mod:`arreg.calib.correction.physics`).

Fitting compares the model with what the device reported through the device's own solver,
linearised: at the reported pose the solver's residual is orthogonal to the ideal model's
tangent space, so ``A = (J^T J)^{-1} J^T`` (``J`` the ideal model's Jacobian there) maps a
predicted matrix to the pose step the solver would take from the reported pose — a (3 m,
3 rad) residual per sample, zero when the model explains the reading exactly.
"""
from __future__ import annotations

from dataclasses import dataclass, field as dataclass_field

import numpy as np
from scipy.optimize import least_squares

from arreg.calib.physics.dipole import dipole_tensor
from arreg.calib.physics.ideal_solver import ideal_jacobian

RECEIVER_NAMES = tuple(f"receiver_C{i}{j}" for i in range(3) for j in range(3))
# the transmitter's free entries; G22 = 3 - G00 - G11 (the common gain is C's)
_G_FREE = ((0, 0), (1, 1), (0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1))
TRANSMITTER_NAMES = tuple(f"transmitter_G{i}{j}" for i, j in _G_FREE)
FLOOR_NAMES = ("floor_depth_m", "floor_coefficient")
BACKGROUND_NAMES = tuple(f"background_B{k}{i}{j}" for k in range(4) for i in range(3) for j in range(3))
PARAM_NAMES = RECEIVER_NAMES + TRANSMITTER_NAMES + FLOOR_NAMES + BACKGROUND_NAMES
N_PARAMS = len(PARAM_NAMES)
IMAGE_SIGNS = np.diag([-1.0, -1.0, 1.0])  # a permeable plane's image: tangential moment flipped

# Bounds keep the floor physical: below the transmitter (Z down) and 0 <= k <= 1 (a permeable,
# not a diamagnetic, floor; a negative k also lets the fit fall into a far-away local minimum).
_LOWER = np.r_[np.full(17, -np.inf), 0.3, 0.0, np.full(36, -np.inf)]
_UPPER = np.r_[np.full(17, np.inf), 20.0, 1.0, np.full(36, np.inf)]
_X_SCALE = np.r_[np.full(17, 0.01), 0.5, 0.1, np.full(36, 1e-3)]
# Residual weights: pose errors from noise and from unmodelled field both grow with range, as
# r^4 (position) and r^3 (orientation); scaled to 1 mm and 1 mrad at 1 m.
POSITION_SCALE_M = 1e-3
ROTATION_SCALE_RAD = 1e-3
ROBUST_SCALE = 2.0  # soft-L1 knee, in those units: larger residuals count linearly
_SCOUT_NFEV = 5  # steps from each starting floor depth before the best one is continued


@dataclass(frozen=True)
class MeasurementParams:
    """θ: receiver coil matrix ``C`` (3, 3), transmitter coil matrix ``G`` (3, 3, mean diagonal 1),
    floor image depth (m, transmitter frame Z down) and coefficient, background field
    ``background`` (4, 3, 3): ``B_0`` then ``B_x, B_y, B_z`` per metre."""

    receiver_matrix: np.ndarray
    transmitter_matrix: np.ndarray
    floor_depth_m: float
    floor_coefficient: float
    background: np.ndarray = dataclass_field(default_factory=lambda: np.zeros((4, 3, 3)))

    @classmethod
    def ideal(cls, floor_depth_m: float = 2.0) -> "MeasurementParams":
        """Perfect coils, no floor (a floor of coefficient 0 at ``floor_depth_m``), no background."""
        return cls(np.eye(3), np.eye(3), floor_depth_m, 0.0, np.zeros((4, 3, 3)))

    @classmethod
    def from_vector(cls, theta: np.ndarray) -> "MeasurementParams":
        theta = np.asarray(theta, float)
        g = np.zeros((3, 3))
        for v, (i, j) in zip(theta[9:17], _G_FREE):
            g[i, j] = v
        g[2, 2] = 3.0 - g[0, 0] - g[1, 1]
        return cls(theta[:9].reshape(3, 3), g, float(theta[17]), float(theta[18]), theta[19:55].reshape(4, 3, 3))

    def to_vector(self) -> np.ndarray:
        g = self.transmitter_matrix
        return np.r_[np.asarray(self.receiver_matrix, float).reshape(9), [g[i, j] for i, j in _G_FREE],
                     self.floor_depth_m, self.floor_coefficient, np.asarray(self.background, float).reshape(36)]

    def image_moment(self) -> np.ndarray:
        """The floor image's moment matrix (3, 3): column j while transmitter dipole j is on."""
        return self.floor_coefficient * IMAGE_SIGNS @ self.transmitter_matrix

    def image_position_m(self) -> np.ndarray:
        return np.array([0.0, 0.0, 2.0 * self.floor_depth_m])


def field_matrix(params: MeasurementParams, position_m: np.ndarray) -> np.ndarray:
    """Modelled field matrices (N, 3, 3) at positions (N, 3), transmitter frame."""
    p = np.asarray(position_m, float).reshape(-1, 3)
    b = np.asarray(params.background, float)
    return (dipole_tensor(p) @ params.transmitter_matrix + dipole_tensor(p - params.image_position_m()) @ params.image_moment()
            + b[0] + np.einsum("nk,kij->nij", p, b[1:]))


def predicted_measurement(params: MeasurementParams, position_m: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """``M(θ; p, R)`` (N, 3, 3) at TRUE poses: positions (N, 3), receiver2transmitter rotations (N, 3, 3)."""
    return params.receiver_matrix @ np.swapaxes(rotation, -1, -2) @ field_matrix(params, position_m)


def solver_step_operator(position_m: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At reported poses (N, 3), (N, 3, 3): the ideal matrices ``R^T T(p)`` (N, 9) and the
    operators ``A = (J^T J)^{-1} J^T`` (N, 6, 9) mapping a matrix difference to the solver's
    first-order pose step (3 m, then 3 rad about the receiver's axes)."""
    model, jac = ideal_jacobian(np.asarray(position_m, float), np.asarray(rotation, float))
    jt = np.swapaxes(jac, 1, 2)
    return model.reshape(-1, 9), np.linalg.solve(jt @ jac, jt)


@dataclass
class PairedReadings:
    """What a fit needs from the samples: true and reported receiver2transmitter poses."""

    true_position_m: np.ndarray  # (S, 3)
    true_rotation: np.ndarray  # (S, 3, 3)
    reported_position_m: np.ndarray  # (S, 3)
    reported_rotation: np.ndarray  # (S, 3, 3)

    def __post_init__(self) -> None:
        self.reported_matrix, self.step_operator = solver_step_operator(self.reported_position_m,
                                                                        self.reported_rotation)
        r = np.linalg.norm(self.true_position_m, axis=1)
        self.weights = np.concatenate([np.repeat((1.0 / (POSITION_SCALE_M * r ** 4))[:, None], 3, 1),
                                       np.repeat((1.0 / (ROTATION_SCALE_RAD * r ** 3))[:, None], 3, 1)], axis=1)
        self._rt = np.swapaxes(self.true_rotation, -1, -2)
        self._t = dipole_tensor(self.true_position_m)

    def __len__(self) -> int:
        return len(self.true_position_m)

    def _parts(self, params: MeasurementParams):
        """(C R^T (S, 3, 3), the dipole part T G + T_s K G (S, 3, 3), T_s (S, 3, 3), field (S, 3, 3))."""
        t_s = dipole_tensor(self.true_position_m - params.image_position_m())
        dipoles = self._t @ params.transmitter_matrix + t_s @ params.image_moment()
        b = np.asarray(params.background, float)
        field = dipoles + b[0] + np.einsum("nk,kij->nij", self.true_position_m, b[1:])
        return params.receiver_matrix @ self._rt, dipoles, t_s, field

    def pose_residual(self, params: MeasurementParams) -> np.ndarray:
        """(S, 6): the solver's first-order step from the reported pose towards the model's
        prediction for the true pose (m, rad); 0 where the model explains the reading."""
        crt, _, _, field = self._parts(params)
        predicted = (crt @ field).reshape(-1, 9)
        return np.einsum("nkm,nm->nk", self.step_operator, predicted - self.reported_matrix)

    def pose_jacobian(self, params: MeasurementParams) -> np.ndarray:
        """(S, 6, 55): d pose_residual / dθ, analytic but for the floor's depth (central difference)."""
        crt, dipoles, t_s, field = self._parts(params)
        a = self.step_operator.reshape(-1, 6, 3, 3)  # (n, k, i, j): the element M_ij's column
        n = len(self)
        jac = np.empty((n, 6, N_PARAMS))
        # M_ij = C_ia (R^T F)_aj: dM/dC_ab = δ_ia (R^T F)_bj
        jac[:, :, :9] = np.einsum("nkaj,nbj->nkab", a, self._rt @ field).reshape(n, 6, 9)
        # M = H G with H = C R^T (T + k T_s D): dM_ij/dG_ab = H_ia δ_jb; G22 = 3 - G00 - G11
        h = crt @ (self._t + params.floor_coefficient * t_s @ IMAGE_SIGNS)
        dg = np.einsum("nkib,nia->nkab", a, h)  # (n, 6, 3, 3)
        for col, (i, j) in enumerate(_G_FREE):
            jac[:, :, 9 + col] = dg[:, :, i, j] - (dg[:, :, 2, 2] if i == j else 0.0)
        # the floor's coefficient: M linear in k
        dk = crt @ t_s @ IMAGE_SIGNS @ params.transmitter_matrix
        jac[:, :, 18] = np.einsum("nkij,nij->nk", a, dk)
        step = 1e-5
        for sign in (1.0, -1.0):
            shifted = MeasurementParams(params.receiver_matrix, params.transmitter_matrix,
                                        params.floor_depth_m + sign * step, params.floor_coefficient, params.background)
            part = self.pose_residual(shifted)
            jac[:, :, 17] = part if sign > 0 else (jac[:, :, 17] - part) / (2 * step)
        # background: dM_ij/dB0_ab = (C R^T)_ia δ_jb, and p_k times that for B_k
        db = np.einsum("nkib,nia->nkab", a, crt).reshape(n, 6, 9)
        jac[:, :, 19:28] = db
        for k in range(3):
            jac[:, :, 28 + 9 * k:37 + 9 * k] = db * self.true_position_m[:, k, None, None]
        return jac


@dataclass
class ModelFit:
    """A fitted θ with its approximate covariance and how well it is determined."""

    params: MeasurementParams
    covariance: np.ndarray  # (55, 55), from the robust Jacobian at the solution
    condition: float  # of the column-normalised Jacobian
    weighted_rms: float  # of the weighted residuals at the solution (mm / mrad at 1 m)
    evaluations: int

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    def report(self) -> dict:
        """Each parameter's value and standard deviation, by name, and the fit's figures."""
        return {"params": {n: {"value": float(v), "std": float(s)} for n, v, s in
                           zip(PARAM_NAMES, self.params.to_vector(), self.std)},
                "condition": self.condition, "weighted_rms": self.weighted_rms, "evaluations": self.evaluations}


def fit_measurement_model(data: PairedReadings, initial_depths_m=(1.5, 2.5, 4.0), max_nfev: int = 60,
                          initial: MeasurementParams | None = None, background: bool = True) -> ModelFit:
    """Robust (soft-L1) least squares of θ on the samples' pose residuals.

    The floor's depth enters non-linearly (and is not determined while its coefficient is
    0), so the fit takes a few steps from perfect coils and a weak floor at each of
    ``initial_depths_m`` and continues from the best; ``initial`` (a fit to part of these
    samples, say) starts it there instead. ``background`` False holds the background field at
    zero (its entries then have standard deviation 0 in the covariance).
    """
    free = np.ones(N_PARAMS, bool)
    if not background:
        free[19:] = False
    k = int(free.sum())
    if len(data) * 6 < 4 * k:
        raise ValueError(f"{len(data)} samples cannot determine {k} parameters")
    w = data.weights.reshape(-1)
    template = MeasurementParams.ideal().to_vector()

    def full(x):
        theta = template.copy()
        theta[free] = x
        return MeasurementParams.from_vector(theta)

    def fun(x):
        return data.pose_residual(full(x)).reshape(-1) * w

    def jac(x):
        return data.pose_jacobian(full(x)).reshape(-1, N_PARAMS)[:, free] * w[:, None]

    def run(x0, nfev):
        return least_squares(fun, x0[free], jac=jac, bounds=(_LOWER[free], _UPPER[free]), loss="soft_l1",
                             f_scale=ROBUST_SCALE, x_scale=_X_SCALE[free], max_nfev=nfev, method="trf")

    starts = [MeasurementParams(np.eye(3), np.eye(3), float(depth), 0.1).to_vector() for depth in initial_depths_m]
    if initial is not None:
        starts = [np.clip(initial.to_vector(), _LOWER, _UPPER)]
    if len(starts) > 1:  # a few steps from each start tell which basin the floor is in
        scout = min((run(x0, _SCOUT_NFEV) for x0 in starts), key=lambda r: r.cost)
        starts = [full(scout.x).to_vector()]
    best = run(starts[0], max_nfev)
    jac_free = best.jac
    norms = np.linalg.norm(jac_free, axis=0)
    sv = np.linalg.svd(jac_free / np.where(norms > 0, norms, 1.0), compute_uv=False)
    condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    sigma2 = 2.0 * best.cost / max(len(best.fun) - k, 1)
    cov = np.zeros((N_PARAMS, N_PARAMS))
    try:
        cov[np.ix_(free, free)] = np.linalg.inv(jac_free.T @ jac_free) * sigma2
    except np.linalg.LinAlgError:
        cov[np.ix_(free, free)] = np.inf
    return ModelFit(full(best.x), cov, condition, float(np.sqrt(np.mean(best.fun ** 2))), int(best.nfev))
