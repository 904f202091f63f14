"""The navigation filter: IMU-driven position and velocity, corrected by vision, GPS, barometer and airspeed.

State (runway frame, z down; 18 elements)::

    x = [p (3), v (3), b_a (3, body), b_baro (1), b_gps (3), w_xy (2), b_att (3)]

* ``p``, ``v``: CG position and inertial velocity, m and m/s;
* ``b_a``: accelerometer bias in body axes, m/s^2;
* ``b_baro``: barometer height offset, m (random walk);
* ``b_gps``: GPS Gauss-Markov bias, m (observable only against vision);
* ``w_xy``: horizontal wind, m/s (random walk; seen through airspeed);
* ``b_att``: the attitude sensor's bias (roll, pitch, yaw), rad: measured =
  true + b_att + white noise.  It rotates the measured specific force, and
  it shifts every fix that rays from the markers to the ground plane (2-3
  markers) by the same ``J_fix b_att`` frame after frame.  As fix noise
  (the fix covariance widened by ``J_fix Sigma_bias J_fix^T``) the filter
  would average that one bias over many fixes as if it were independent
  noise, and grow confident in a position that is metres off; as a state it
  is the same error in every fix, and 4-marker PnP fixes (which do not use
  the attitude) and the accelerometer make it observable.

Why an EKF (filterpy ``ExtendedKalmanFilter``) and not a UKF: attitude is an
input (the AHRS attitude rotates the specific force), not a state, so the
process model is linear in x given the measured attitude, and so are the
vision, GPS and barometer models, the attitude bias entering them to first
order (``J b_att``: the 3-marker fix's lever arm is about 10 % off at a 1 deg
yaw bias).  The nonlinear ones, airspeed ``|v - w|`` and the rollout's
sideways-velocity constraint (bilinear in v and the yaw bias), are smooth
and nearly linear over the filter's uncertainty.  An EKF linearises no worse
than that; a UKF would cost 37 sigma points per 60 Hz step for no accuracy
gained.

Process model, over dt with the last IMU sample held (zero-order hold):

    a = R(phi, theta, psi) (f_meas - b_a) - J b_att + g e_z,   J = d(R f)/d(phi, theta, psi)
    p' = p + v dt + a dt^2 / 2,   v' = v + a dt
    b_a' = b_a + w_ba,  b_baro' = b_baro + w_bb,  b_gps' = phi_g b_gps + w_bg,  w' = w + w_w,
    b_att' = b_att + w_att

(R at the measured angles = R at the true ones + J b_att, to first order), so
``F`` has ``-R dt^2/2``, ``-R dt`` in the accelerometer-bias columns and
``-J dt^2/2``, ``-J dt`` in the attitude-bias columns, and ``B u`` carries
``u = R f_meas + g e_z``.  Process noise: the accelerometer's per-sample noise
and the attitude sensor's white noise enter as an input ``Sigma_u = R Sigma_f R^T +
J Sigma_att J^T`` through ``G = [dt^2/2 I; dt I]``,
plus a continuous white model-error acceleration (filterpy's
``Q_continuous_white_noise``), plus the bias random walks and the exact
Gauss-Markov discretisation ``sigma^2 (1 - phi_g^2)``.

Measurement models: vision fix ``p + J_fix b_att`` (``J_fix``, the fix's
``J_p_attitude_m_per_rad``, zero for PnP, whose body position depends on
the attitude only through the 0.3 m camera lever; R = the fix's covariance, which
holds the pixel noise and the attitude's white noise only); GPS
``p + b_gps``; barometer ``-p_z + b_baro``; airspeed ``|v - (w_x, w_y, 0)|``.

Gating: every update is tried; if its NIS ``y^T S^-1 y`` (filterpy's
``mahalanobis`` squared) exceeds ``chi2.ppf(gate_probability, dof)`` the state
and covariance are restored and a :class:`Rejection` is recorded.  Every
tried update is recorded as an :class:`Innovation` (its NIS).

Late measurements (vision fixes arrive ``latency`` after capture): the filter
keeps, for every control tick of the last ``history_s``, the prior state and
covariance, the transition that produced them and the measurements applied
there.  A measurement whose ``t_s`` is earlier than the filter time is gated
and applied at the epoch of its capture time, and the later epochs are
re-run (their transitions and accepted measurements replayed), so the result
equals that of a filter which had the measurement on time.  A measurement
older than the history is dropped and recorded.  Capture times are matched to
the latest epoch at or before them (exact for captures on control ticks).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2

from guidance.estimator_params import EstimatorParams
from sim.frames import R_body_to_level
from sim.messages import NavEstimate, PoseFix, frozen_array
from sim.sensor_params import SensorParams
from sim.sensors import AirspeedSample, BaroSample, GpsFix, ImuSample, PositionPrior

# State layout.
P_ = slice(0, 3)
V_ = slice(3, 6)
BA_ = slice(6, 9)
BB_ = 9
BG_ = slice(10, 13)
W_ = slice(13, 15)
BT_ = slice(15, 18)
DIM_X = 18
SENSORS = ("vision", "gps", "baro", "airspeed", "ground", "zupt")
_T_TOL_S = 1e-6   # times closer than this are the same tick


class EstimatorError(RuntimeError):
    """The estimator was called out of order; the message says what to do."""


@dataclass(frozen=True, slots=True)
class Innovation:
    """One tried update: its normalised innovation squared and whether the gate let it through."""

    t_s: float            # capture time of the measurement (the epoch it was applied at)
    sensor: str           # "vision", "gps", "baro" or "airspeed"
    nis: float            # y^T S^-1 y
    dof: int              # measurement dimension
    accepted: bool
    delay_s: float        # filter time minus capture time when it was applied


@dataclass(frozen=True, slots=True)
class Rejection:
    """A measurement the filter did not use, for the loop's log."""

    t_s: float            # capture time
    sensor: str
    reason: str           # "gate" (NIS above threshold) or "older_than_history"
    nis: float            # NaN when the measurement was never tried
    threshold: float      # the gate's chi-square threshold for its dimension (NaN for "older_than_history")


@dataclass(frozen=True, slots=True)
class _Measurement:
    sensor: str
    t_s: float
    z: np.ndarray         # (m, 1)
    R: np.ndarray         # (m, m)
    H: np.ndarray | None = None   # (m, DIM_X) of the linear models given at the call ("vision", "ground", "zupt")
    gated: bool = True            # False: always applied (a ZUPT is the one measurement a drifted filter needs)


@dataclass(frozen=True, slots=True)
class _Transition:
    F: np.ndarray
    B: np.ndarray
    u: np.ndarray
    Q: np.ndarray


@dataclass
class _Epoch:
    t_s: float
    transition: _Transition | None        # what took the previous epoch's posterior to this prior
    x_prior: np.ndarray
    P_prior: np.ndarray
    measurements: list[_Measurement] = field(default_factory=list)  # accepted, in the order applied


def _attitude_jacobian(*, roll_rad: float, pitch_rad: float, yaw_rad: float, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R f and J = d(R f)/d(roll, pitch, yaw), by central differences (exact to ~1e-9 here)."""
    h = 1e-6
    angles = np.array([roll_rad, pitch_rad, yaw_rad])
    J = np.empty((3, 3))
    for i in range(3):
        up, dn = angles.copy(), angles.copy()
        up[i] += h
        dn[i] -= h
        J[:, i] = (R_body_to_level(roll_rad=up[0], pitch_rad=up[1], yaw_rad=up[2]) @ f
                   - R_body_to_level(roll_rad=dn[0], pitch_rad=dn[1], yaw_rad=dn[2]) @ f) / (2.0 * h)
    return R_body_to_level(roll_rad=roll_rad, pitch_rad=pitch_rad, yaw_rad=yaw_rad), J


class MarkerNavEstimator:
    """Vision-aided inertial navigation: call :meth:`initialise` once, then :meth:`update` every control tick.

    ``sensors`` are the noise models the filter assumes (the scenario's
    ``[sensors]`` table, the same the sensors are simulated with); ``params``
    the filter's own tuning.
    """

    source = "vision"

    def __init__(self, *, sensors: SensorParams, params: EstimatorParams):
        if params.history_s <= sensors.vision.latency_s:
            raise ValueError(f"estimator history_s {params.history_s} s must exceed sensors.vision.latency_s "
                             f"{sensors.vision.latency_s} s, or every fix would be dropped; raise history_s")
        self.sensors, self.params = sensors, params
        self.ekf = ExtendedKalmanFilter(dim_x=DIM_X, dim_z=3)
        self.gate_threshold = {dof: float(chi2.ppf(params.gate_probability, dof)) for dof in (1, 2, 3)}
        s = sensors
        self._imu_dt_s = 1.0 / s.imu.rate_hz
        # Per-sample accelerometer noise: sigma_d^2 = N^2 / dt  [Kalibr].
        self._accel_var = s.imu.accel_noise_density_mps2_per_rthz ** 2 / self._imu_dt_s
        self._att_var = np.array([s.attitude.roll_pitch_noise_rad, s.attitude.roll_pitch_noise_rad,
                                  s.attitude.yaw_noise_rad]) ** 2
        self._att_bias_var = np.array([s.attitude.roll_pitch_bias_sigma_rad, s.attitude.roll_pitch_bias_sigma_rad,
                                       s.attitude.yaw_bias_sigma_rad]) ** 2
        self._gps_bias_var = np.array([s.gps.bias_horizontal_m, s.gps.bias_horizontal_m, s.gps.bias_vertical_m]) ** 2
        self._R_gps = np.diag([s.gps.noise_horizontal_m, s.gps.noise_horizontal_m, s.gps.noise_vertical_m]) ** 2
        self._R_baro = np.array([[s.baro.noise_m ** 2]])
        self._R_airspeed = np.array([[s.airspeed.noise_mps ** 2]])
        self.t_s: float | None = None
        self._imu: ImuSample | None = None
        self._airspeed: AirspeedSample | None = None
        self._transition_cache: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._weight_on_wheels = False
        self._still_since_s = math.nan   # start of the current stationary stretch of IMU samples
        self._still_accel_mps2 = np.zeros(3)  # specific force at its start
        self._epochs: list[_Epoch] = []
        self.innovations: list[Innovation] = []
        self.rejections: list[Rejection] = []
        self.last_innovations: list[Innovation] = []   # those of the latest update() call

    # ------------------------------------------------------------------------------------------------
    @property
    def initialised(self) -> bool:
        return self.t_s is not None

    @property
    def x(self) -> np.ndarray:
        """The state vector (18,), a copy."""
        return self.ekf.x[:, 0].copy()

    @property
    def P(self) -> np.ndarray:
        """The state covariance (18, 18), a copy."""
        return self.ekf.P.copy()

    def initialise(self, *, prior: PositionPrior, imu: ImuSample, airspeed: AirspeedSample) -> None:
        """Start the filter at ``prior.t_s``.

        A prior from GPS (``source == "gps"``) shares the GPS bias, so its
        position error is correlated with the GPS-bias state.

        Velocity: the airspeed along the nose plus the (unknown, zero-mean)
        wind, ``v = R [V, 0, 0]^T + w``, so the velocity prior carries the
        wind's variance and is correlated with the wind states.
        """
        if abs(imu.t_s - prior.t_s) > _T_TOL_S:
            raise EstimatorError(f"initialise: the IMU sample (t = {imu.t_s} s) must be taken with the prior "
                                 f"(t = {prior.t_s} s); pass samples of the same tick")
        p, s = self.params, self.sensors
        R = R_body_to_level(roll_rad=imu.roll_rad, pitch_rad=imu.pitch_rad, yaw_rad=imu.yaw_runway_rad)
        x = np.zeros((DIM_X, 1))
        x[P_, 0] = prior.p_runway_m
        x[V_, 0] = R @ np.array([airspeed.airspeed_mps, 0.0, 0.0])
        P = np.zeros((DIM_X, DIM_X))
        P[P_, P_] = prior.cov_runway_m2
        wind_var = p.wind_sigma_mps ** 2
        P[V_, V_] = np.eye(3) * p.initial_velocity_sigma_mps ** 2 + np.diag([wind_var, wind_var, 0.0])
        P[W_, W_] = np.eye(2) * wind_var
        P[3:5, W_] = np.eye(2) * wind_var
        P[W_, 3:5] = np.eye(2) * wind_var
        P[BA_, BA_] = np.eye(3) * s.imu.accel_bias_sigma_mps2 ** 2
        P[BT_, BT_] = np.diag(self._att_bias_var)
        P[BB_, BB_] = s.baro.bias_sigma_m ** 2
        P[BG_, BG_] = np.diag(self._gps_bias_var)
        if prior.source == "gps":
            # p0 = p + b_gps + n: the position error is -(b_gps + n), so cov(e_p, e_bgps) = -Sigma_bgps.
            P[P_, BG_] = P[BG_, P_] = -np.diag(self._gps_bias_var)
        self.ekf.x = x
        self.ekf.P = P
        self.t_s = prior.t_s
        self._imu, self._airspeed = imu, airspeed
        self._epochs = [_Epoch(t_s=prior.t_s, transition=None, x_prior=x.copy(), P_prior=P.copy())]

    # ------------------------------------------------------------------------------------------------
    def _transition_constants(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The parts of F, B and Q that depend only on ``dt_s`` (F without the bias blocks, B, Q without the
        attitude-dependent acceleration noise), computed once per step length: every step has the
        control period but the first."""
        cached = self._transition_cache.get(dt_s)
        if cached is not None:
            return cached
        s, p = self.sensors, self.params
        F = np.eye(DIM_X)
        F[P_, V_] = np.eye(3) * dt_s
        phi_g = math.exp(-dt_s / s.gps.bias_time_constant_s)
        F[BG_, BG_] = np.eye(3) * phi_g
        B = np.zeros((DIM_X, 3))
        B[P_] = np.eye(3) * 0.5 * dt_s ** 2
        B[V_] = np.eye(3) * dt_s
        Q = np.zeros((DIM_X, DIM_X))
        if p.accel_model_noise_mps2_per_rthz > 0.0:
            Q[0:6, 0:6] = Q_continuous_white_noise(dim=2, dt=dt_s, spectral_density=p.accel_model_noise_mps2_per_rthz ** 2,
                                                   block_size=3, order_by_dim=False)
        Q[BA_, BA_] = np.eye(3) * s.imu.accel_bias_walk_mps2_per_rts ** 2 * dt_s
        Q[BB_, BB_] = s.baro.bias_walk_m_per_rts ** 2 * dt_s
        # Gauss-Markov, exactly discretised: var(b') = phi^2 var(b) + sigma^2 (1 - phi^2) keeps sigma stationary.
        Q[BG_, BG_] = np.diag(self._gps_bias_var) * (1.0 - phi_g ** 2)
        Q[W_, W_] = np.eye(2) * p.wind_walk_mps_per_rts ** 2 * dt_s
        Q[BT_, BT_] = np.eye(3) * p.attitude_bias_walk_rad_per_rts ** 2 * dt_s
        for array in (F, B, Q):
            array.flags.writeable = False
        if len(self._transition_cache) >= 256:   # step lengths differ in their last bits (t = tick / rate)
            self._transition_cache.clear()
        cached = self._transition_cache[dt_s] = (F, B, Q)
        return cached

    def _transition(self, *, dt_s: float, imu: ImuSample) -> _Transition:
        """F, B, u, Q of the step over ``dt_s`` with ``imu`` held."""
        f = np.asarray(imu.accel_body_mps2)
        R, J = _attitude_jacobian(roll_rad=imu.roll_rad, pitch_rad=imu.pitch_rad, yaw_rad=imu.yaw_runway_rad, f=f)
        F0, B, Q0 = self._transition_constants(dt_s)
        F = F0.copy()
        # p' = p + v dt + R (f - b_a) dt^2/2: the bias enters through the measured rotation.
        F[P_, BA_] = -0.5 * dt_s ** 2 * R
        F[V_, BA_] = -dt_s * R
        # ... and the attitude bias through the rotation's Jacobian: R_meas f = R f + J b_att.
        F[P_, BT_] = -0.5 * dt_s ** 2 * J
        F[V_, BT_] = -dt_s * J
        # u = R f_meas + g e_z: the measured specific force in the runway frame plus gravity.
        u = (R @ f + np.array([0.0, 0.0, self.params.gravity_mps2])).reshape(3, 1)
        # Sigma_u = R Sigma_f R^T + J Sigma_att J^T: accelerometer and attitude white noise seen in a.
        sigma_u = self._accel_var * np.eye(3) + J @ np.diag(self._att_var) @ J.T
        G = B[0:6]
        Q = Q0.copy()
        Q[0:6, 0:6] += G @ sigma_u @ G.T   # (+ the model noise already in Q0: IEEE addition commutes)
        return _Transition(F=F, B=B, u=u, Q=Q)

    def _predict(self, tr: _Transition) -> None:
        ekf = self.ekf
        ekf.F, ekf.B, ekf.Q = tr.F, tr.B, tr.Q
        ekf.predict(u=tr.u)

    # Measurement functions for filterpy (x is the (18, 1) state).
    @staticmethod
    def _H(sensor: str, x: np.ndarray) -> np.ndarray:
        if sensor == "gps":
            H = np.zeros((3, DIM_X))
            H[:, P_] = np.eye(3)
            H[:, BG_] = np.eye(3)
        elif sensor == "baro":
            H = np.zeros((1, DIM_X))
            H[0, 2], H[0, BB_] = -1.0, 1.0
        else:  # airspeed: d|v - w| / dx = (v - w)^T / |v - w| on v, minus that on w_xy
            va = x[V_, 0] - np.array([x[13, 0], x[14, 0], 0.0])
            n = max(float(np.linalg.norm(va)), 1e-3)
            H = np.zeros((1, DIM_X))
            H[0, V_] = va / n
            H[0, W_] = -va[:2] / n
        return H

    @staticmethod
    def _hx(sensor: str, x: np.ndarray) -> np.ndarray:
        if sensor == "airspeed":
            va = x[V_, 0] - np.array([x[13, 0], x[14, 0], 0.0])
            return np.array([[float(np.linalg.norm(va))]])
        return MarkerNavEstimator._H(sensor, x) @ x

    def _apply(self, m: _Measurement, *, gate: bool) -> tuple[bool, float]:
        """Try one update; with ``gate``, undo it if its NIS exceeds the threshold. Returns (accepted, NIS)."""
        ekf = self.ekf
        x0, P0 = ekf.x.copy(), ekf.P.copy()
        if m.H is not None:
            ekf.update(m.z, HJacobian=lambda x: m.H, Hx=lambda x: m.H @ x, R=m.R)
        else:
            ekf.update(m.z, HJacobian=lambda x: self._H(m.sensor, x), Hx=lambda x: self._hx(m.sensor, x), R=m.R)
        nis = ekf.mahalanobis ** 2
        if gate and nis > self.gate_threshold[len(m.z)]:
            ekf.x, ekf.P = x0, P0
            return False, nis
        return True, nis

    def _epoch_index(self, t_s: float) -> int | None:
        """Index of the latest epoch at or before ``t_s``; None if older than the history."""
        times = [e.t_s for e in self._epochs]
        i = bisect.bisect_right(times, t_s + _T_TOL_S) - 1
        return None if i < 0 else i

    def _add(self, m: _Measurement) -> None:
        """Gate and apply ``m`` at the epoch of its capture time, re-running the later epochs."""
        if m.t_s > self.t_s + _T_TOL_S:
            raise EstimatorError(f"{m.sensor} measurement at t = {m.t_s} s is later than the filter time "
                                 f"{self.t_s} s; pass only measurements captured at or before update's t_s")
        i = self._epoch_index(m.t_s)
        threshold = self.gate_threshold[len(m.z)]
        if i is None:
            self.rejections.append(Rejection(t_s=m.t_s, sensor=m.sensor, reason="older_than_history", nis=math.nan,
                                             threshold=math.nan))
            return
        last = len(self._epochs) - 1
        ekf = self.ekf
        x_now, P_now = ekf.x.copy(), ekf.P.copy()
        if i < last:
            e = self._epochs[i]
            ekf.x, ekf.P = e.x_prior.copy(), e.P_prior.copy()
            for old in e.measurements:
                self._apply(old, gate=False)
        accepted, nis = self._apply(m, gate=m.gated)
        rec = Innovation(t_s=m.t_s, sensor=m.sensor, nis=nis, dof=len(m.z), accepted=accepted,
                         delay_s=self.t_s - m.t_s)
        self.innovations.append(rec)
        self.last_innovations.append(rec)
        if not accepted:
            self.rejections.append(Rejection(t_s=m.t_s, sensor=m.sensor, reason="gate", nis=nis, threshold=threshold))
            ekf.x, ekf.P = x_now, P_now
            return
        self._epochs[i].measurements.append(m)
        for e in self._epochs[i + 1:]:
            self._predict(e.transition)
            e.x_prior, e.P_prior = ekf.x.copy(), ekf.P.copy()
            for old in e.measurements:
                self._apply(old, gate=False)

    # ------------------------------------------------------------------------------------------------
    def update(self, *, t_s: float, imu: ImuSample | None = None, gps: GpsFix | None = None,
               baro: BaroSample | None = None, airspeed: AirspeedSample | None = None,
               fixes: tuple[PoseFix, ...] = (), weight_on_wheels: bool) -> NavEstimate:
        """Advance to ``t_s`` and apply the measurements that arrived; call once per control tick.

        Prediction to ``t_s`` uses the IMU sample held from before (zero-order
        hold over the step it starts); ``imu``, taken at ``t_s``, is held for
        the next step and gives the attitude and rates of the estimate.  Every
        other measurement is applied at its own ``t_s`` (at or before
        ``t_s``; vision fixes usually earlier by the camera latency).  Pass
        None for a sensor that delivered nothing: the filter then only predicts.
        """
        if not self.initialised:
            raise EstimatorError("update called before initialise; call initialise(prior=..., imu=..., airspeed=...) "
                                 "on the first tick")
        dt = t_s - self.t_s
        if dt < -_T_TOL_S:
            raise EstimatorError(f"update at t = {t_s} s is before the filter time {self.t_s} s; call it with "
                                 f"increasing times")
        self.last_innovations = []
        if dt > _T_TOL_S:
            tr = self._transition(dt_s=dt, imu=self._imu)
            self._predict(tr)
            self.t_s = t_s
            self._epochs.append(_Epoch(t_s=t_s, transition=tr, x_prior=self.ekf.x.copy(), P_prior=self.ekf.P.copy()))
            while self._epochs and self._epochs[0].t_s < t_s - self.params.history_s - _T_TOL_S:
                self._epochs.pop(0)
        if imu is not None:
            self._imu = imu
        self._weight_on_wheels = weight_on_wheels
        if baro is not None:
            self._add(_Measurement(sensor="baro", t_s=baro.t_s, z=np.array([[baro.height_m]]), R=self._R_baro))
        if airspeed is not None:
            self._airspeed = airspeed
            if airspeed.airspeed_mps >= self.params.airspeed_min_mps:
                self._add(_Measurement(sensor="airspeed", t_s=airspeed.t_s, z=np.array([[airspeed.airspeed_mps]]),
                                       R=self._R_airspeed))
        if gps is not None:
            self._add(_Measurement(sensor="gps", t_s=gps.t_s, z=np.asarray(gps.p_runway_m, float).reshape(3, 1),
                                   R=self._R_gps))
        if weight_on_wheels and imu is not None:
            self._add_ground_constraints(imu)
        for fix in sorted(fixes, key=lambda f: f.t_s):
            # z = p + J_fix b_att: a ground-ray fix moves with the attitude it was computed with
            H = np.zeros((3, DIM_X))
            H[:, P_] = np.eye(3)
            H[:, BT_] = np.asarray(fix.J_p_attitude_m_per_rad, float)
            self._add(_Measurement(sensor="vision", t_s=fix.t_s, z=np.asarray(fix.p_body_runway_m, float).reshape(3, 1),
                                   R=np.asarray(fix.cov_runway_m2, float), H=H))
        return self.estimate()

    def _add_ground_constraints(self, imu: ImuSample) -> None:
        """Pseudo-measurements while the wheels are on the ground.

        Non-holonomic: the velocity across the heading and the vertical velocity are zero,
        ``[-sin psi, cos psi, 0] v = 0`` at the true heading and ``v_z = 0``: the rollout's dead reckoning
        cannot drift sideways once the markers are behind.  The measured heading is psi + b_psi, across
        which the true velocity shows ``-b_psi (cos psi v_x + sin psi v_y)``: the model is
        ``[-sin psi_m, cos psi_m, 0] v + (cos psi_m v_x + sin psi_m v_y) b_psi = 0``, linearised at the
        estimate (a 1-sigma yaw bias at 15 m/s is 0.26 m/s across, the constraint's own sigma).  Zero-velocity update (ZUPT), ``v = 0``, so that a
        standing aircraft's velocity estimate does not wander off with the bias, when

        * every body rate and specific-force axis has looked steady for ``zupt_window_s``;
        * the bias-corrected specific force is what gravity alone gives at the measured attitude,
          ``|f - b_a - R_level_to_body (0, 0, -g)| < zupt_rest_tolerance_mps2`` per axis: a smooth
          rollout at constant deceleration looks just as steady to the IMU (taking it for a stop
          froze the estimate mid-rollout, 50 m behind the aircraft);
        * the estimated ground speed is below ``zupt_speed_max_mps`` (the gentle deceleration of
          a fast rollout is not mistaken for a tilt).
        """
        p = self.params
        psi = imu.yaw_runway_rad
        H = np.zeros((2, DIM_X))
        H[0, 3], H[0, 4] = -math.sin(psi), math.cos(psi)
        H[0, BT_.start + 2] = math.cos(psi) * self.ekf.x[3, 0] + math.sin(psi) * self.ekf.x[4, 0]
        H[1, 5] = 1.0
        self._add(_Measurement(sensor="ground", t_s=imu.t_s, z=np.zeros((2, 1)),
                               R=np.diag([p.ground_lateral_sigma_mps ** 2, p.ground_vertical_sigma_mps ** 2]), H=H))
        # Stationary: no rotation, and a specific force that stays put (within the tolerance of where the
        # stationary stretch began).  Not |f| = g: an accelerometer bias would then hide every stop.
        f = np.asarray(imu.accel_body_mps2, dtype=float)
        still = float(np.max(np.abs(imu.omega_body_radps))) < p.zupt_gyro_max_radps
        if still and math.isfinite(self._still_since_s):
            still = float(np.max(np.abs(f - self._still_accel_mps2))) < p.zupt_accel_tolerance_mps2
        if not still:
            self._still_since_s = math.nan
        elif not math.isfinite(self._still_since_s):
            self._still_since_s, self._still_accel_mps2 = imu.t_s, f
        if (still and imu.t_s - self._still_since_s >= p.zupt_window_s
                and math.hypot(self.ekf.x[3, 0], self.ekf.x[4, 0]) < p.zupt_speed_max_mps
                and self._at_rest(imu=imu, f=f)):
            Hz = np.zeros((3, DIM_X))
            Hz[:, V_] = np.eye(3)
            self._add(_Measurement(sensor="zupt", t_s=imu.t_s, z=np.zeros((3, 1)),
                                   R=np.eye(3) * p.zupt_sigma_mps ** 2, H=Hz, gated=False))

    def _at_rest(self, *, imu: ImuSample, f: np.ndarray) -> bool:
        """The bias-corrected specific force equals gravity's reaction at the bias-corrected attitude (per axis)."""
        R_b2l = R_body_to_level(roll_rad=imu.roll_rad - self.ekf.x[BT_.start, 0],
                                pitch_rad=imu.pitch_rad - self.ekf.x[BT_.start + 1, 0], yaw_rad=0.0)
        f_rest = R_b2l.T @ np.array([0.0, 0.0, -self.params.gravity_mps2])
        residual = f - self.ekf.x[BA_, 0] - f_rest
        return float(np.max(np.abs(residual))) < self.params.zupt_rest_tolerance_mps2

    def estimate(self, *, t_s: float | None = None) -> NavEstimate:
        """The estimate at the filter time, or predicted ahead to a later ``t_s`` (the filter is not changed)."""
        if not self.initialised:
            raise EstimatorError("estimate called before initialise; initialise the filter first")
        x, P = self.ekf.x, self.ekf.P
        t = self.t_s
        if t_s is not None and t_s > self.t_s + _T_TOL_S:
            tr = self._transition(dt_s=t_s - self.t_s, imu=self._imu)
            x = tr.F @ x + tr.B @ tr.u
            P = tr.F @ P @ tr.F.T + tr.Q
            t = t_s
        elif t_s is not None and t_s < self.t_s - _T_TOL_S:
            raise EstimatorError(f"estimate at t = {t_s} s is before the filter time {self.t_s} s; "
                                 f"ask for the current or a later time")
        imu = self._imu
        return NavEstimate(
            t_s=t, p_runway_m=frozen_array(x[P_, 0], (3,)), v_runway_mps=frozen_array(x[V_, 0], (3,)),
            roll_rad=imu.roll_rad, pitch_rad=imu.pitch_rad, yaw_runway_rad=imu.yaw_runway_rad,
            omega_body_radps=imu.omega_body_radps, airspeed_mps=self._airspeed.airspeed_mps,
            alt_agl_m=-float(x[2, 0]), weight_on_wheels=self._weight_on_wheels,
            cov_p_runway_m2=frozen_array(P[P_, P_], (3, 3)), source=self.source)
