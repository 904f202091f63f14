"""Sensor parameters: the `[sensors]` table of a scenario (noise models of ``sim/sensors.py``).

Every value is a 1-sigma figure.  Defaults are for a small UAV's
consumer-grade MEMS avionics; each field's doc names the source of its
typical value:

* [MPU6000] InvenSense MPU-6000/6050 product specification rev. 3.4 (accelerometer
  noise 400 ug/sqrt(Hz), gyro noise 0.005 deg/s/sqrt(Hz)); [ICM20948] TDK
  ICM-20948 datasheet (230 ug/sqrt(Hz), 0.015 deg/s/sqrt(Hz)).
* [Kalibr] the Kalibr IMU noise model (ethz-asl/kalibr wiki "IMU Noise Model"):
  continuous white-noise density N and bias random walk; a sample averaged
  over dt has sigma = N / sqrt(dt); typical MEMS bias random walks 1e-4..3e-3
  m/s^3/sqrt(Hz) and 1e-6..4e-5 rad/s^2/sqrt(Hz).
* [B&M] Beard & McLain, *Small Unmanned Aircraft* (2012), ch. 7: GPS
  Gauss-Markov error (sigma 2.1 m north/east, 4.0 m altitude, 1/k = 1100 s),
  absolute-pressure (baro) noise 0.01 kPa (about 0.8 m), differential-pressure
  (airspeed) noise 0.002 kPa (about 0.1 m/s at 17 m/s).
* [VN100] VectorNav VN-100 AHRS datasheet: pitch/roll 0.5 deg and magnetic
  heading 2 deg dynamic accuracy (split here into a constant bias and white noise).
* [MS5611] TE MS5611-01BA03 barometer datasheet: resolution 0.012 mbar (10 cm).
* [u-blox M8] u-blox NEO-M8 datasheet: 2.5 m CEP horizontal, 5 Hz navigation rate.
"""
from __future__ import annotations

from dataclasses import dataclass

from sim.params import ParamError, group, param


@dataclass(frozen=True)
class ImuParams:
    """Accelerometer and gyro: white noise, a constant turn-on bias and a random-walk bias drift."""

    rate_hz: int = param(60, unit="Hz", lo=1, hi=1200,
                         doc="output rate; must divide the control rate (the estimator predicts at it)")
    accel_noise_density_mps2_per_rthz: float = param(
        0.0025, unit="m/s^2/sqrt(Hz)", lo=0.0, hi=1.0,
        doc="accelerometer white-noise density N; per sample sigma = N sqrt(rate) "
            "(MPU6000 0.0039, ICM20948 0.0023 [Kalibr])")
    accel_bias_sigma_mps2: float = param(0.05, unit="m/s^2", lo=0.0, hi=5.0,
                                         doc="per-axis turn-on bias left after calibration (MPU6000 ±60 mg before)")
    accel_bias_walk_mps2_per_rts: float = param(5e-4, unit="m/s^2/sqrt(s)", lo=0.0, hi=0.1,
                                                doc="accelerometer bias random walk [Kalibr typical MEMS]")
    gyro_noise_density_radps_per_rthz: float = param(
        1.7e-4, unit="rad/s/sqrt(Hz)", lo=0.0, hi=0.1,
        doc="gyro white-noise density (0.01 deg/s/sqrt(Hz); MPU6000 0.005, ICM20948 0.015 deg/s/sqrt(Hz))")
    gyro_bias_sigma_radps: float = param(0.005, unit="rad/s", lo=0.0, hi=1.0,
                                         doc="per-axis turn-on gyro bias after the power-up rest calibration")
    gyro_bias_walk_radps_per_rts: float = param(2e-5, unit="rad/s/sqrt(s)", lo=0.0, hi=0.01,
                                                doc="gyro bias random walk [Kalibr typical MEMS]")


@dataclass(frozen=True)
class AttitudeParams:
    """Roll, pitch and yaw from the IMU unit's own attitude filter (AHRS), sampled with the IMU."""

    roll_pitch_noise_rad: float = param(0.0017, unit="rad", lo=0.0, hi=0.2,
                                        doc="white noise on roll and pitch (0.1 deg) [VN100 0.5 deg total]")
    yaw_noise_rad: float = param(0.0035, unit="rad", lo=0.0, hi=0.5,
                                 doc="white noise on yaw (0.2 deg) [VN100 2 deg magnetic heading total]")
    roll_pitch_bias_sigma_rad: float = param(0.005, unit="rad", lo=0.0, hi=0.2,
                                             doc="constant roll and pitch bias, drawn once per run (0.3 deg)")
    yaw_bias_sigma_rad: float = param(0.017, unit="rad", lo=0.0, hi=0.5,
                                      doc="constant yaw (heading) bias, drawn once per run (1 deg)")


@dataclass(frozen=True)
class BaroParams:
    """Barometric height above the runway (altimeter set to the runway's pressure)."""

    rate_hz: int = param(20, unit="Hz", lo=1, hi=1200, doc="output rate; must divide the control rate")
    noise_m: float = param(0.3, unit="m", lo=0.0, hi=20.0,
                           doc="white noise on the height (MS5611 resolution 0.1 m; B&M 0.01 kPa = 0.8 m)")
    bias_sigma_m: float = param(0.5, unit="m", lo=0.0, hi=50.0,
                                doc="height offset at the start of the run (setting error)")
    bias_walk_m_per_rts: float = param(0.03, unit="m/sqrt(s)", lo=0.0, hi=5.0,
                                       doc="random-walk drift of the offset (weather and temperature, about 1 m in 20 min)")


@dataclass(frozen=True)
class AirspeedParams:
    """Pitot-static true airspeed."""

    rate_hz: int = param(20, unit="Hz", lo=1, hi=1200, doc="output rate; must divide the control rate")
    noise_mps: float = param(0.3, unit="m/s", lo=0.0, hi=10.0,
                             doc="white noise (B&M differential pressure 0.002 kPa = 0.1 m/s at 17 m/s, "
                                 "plus installation)")


@dataclass(frozen=True)
class GpsParams:
    """GNSS position: white noise plus a first-order Gauss-Markov bias; outages and GPS-denied runs."""

    rate_hz: int = param(5, unit="Hz", lo=1, hi=1200, doc="fix rate; must divide the control rate [u-blox M8 5 Hz]")
    noise_horizontal_m: float = param(0.3, unit="m", lo=0.0, hi=50.0, doc="white noise per horizontal axis")
    noise_vertical_m: float = param(0.5, unit="m", lo=0.0, hi=50.0, doc="white noise on the vertical axis")
    bias_horizontal_m: float = param(2.1, unit="m", lo=0.0, hi=100.0,
                                     doc="stationary sigma of the Gauss-Markov bias per horizontal axis [B&M 2.1 m]")
    bias_vertical_m: float = param(4.0, unit="m", lo=0.0, hi=100.0,
                                   doc="stationary sigma of the vertical Gauss-Markov bias [B&M 4.0 m]")
    bias_time_constant_s: float = param(1100.0, unit="s", lo=1.0, hi=1e6,
                                        doc="correlation time of the bias [B&M 1/k = 1100 s]")
    denied: bool = param(False, unit="", doc="no GPS at all in this run (the estimator starts from a prior)")
    outage_start_s: float = param(0.0, unit="s", lo=0.0, hi=3600.0, doc="start of a GPS outage interval")
    outage_end_s: float = param(0.0, unit="s", lo=0.0, hi=3600.0,
                                doc="end of the outage interval (equal to outage_start_s: no interval outage)")
    outage_below_height_m: float = param(0.0, unit="m", lo=0.0, hi=3000.0,
                                         doc="no fix while the height above the runway is below this (0 = never)")
    denied_initial_error_m: float = param(30.0, unit="m", lo=0.0, hi=1000.0,
                                          doc="GPS-denied start: horizontal error of the initial position prior, "
                                              "in a random direction")
    denied_initial_sigma_m: float = param(30.0, unit="m", lo=0.1, hi=1000.0,
                                          doc="GPS-denied start: 1-sigma per horizontal axis the prior is given")

    def validate(self) -> None:
        if self.outage_end_s < self.outage_start_s:
            raise ParamError(f"sensors.gps.outage_end_s: {self.outage_end_s} s is before outage_start_s "
                             f"{self.outage_start_s} s; make the interval end after it starts")


@dataclass(frozen=True)
class VisionParams:
    """Delivery of the vision position fix, and the synthetic fix that stands in for the vision block."""

    latency_s: float = param(0.1, unit="s", lo=0.0, hi=1.0,
                             doc="time from frame capture to the fix reaching the estimator (applied at capture time)")
    synthetic_sigma_m: float = param(0.15, unit="m", lo=0.001, hi=50.0,
                                     doc="synthetic fix: 1-sigma per axis at zero range")
    synthetic_sigma_per_m: float = param(0.004, unit="m/m", lo=0.0, hi=1.0,
                                         doc="synthetic fix: growth of the 1-sigma with range to the threshold")
    synthetic_max_range_m: float = param(300.0, unit="m", lo=1.0, hi=5000.0,
                                         doc="synthetic fix: no fix beyond this range to the threshold centre")


@dataclass(frozen=True)
class SensorParams:
    """The navigation sensors (IMU, AHRS attitude, barometer, airspeed, GPS) and vision-fix delivery."""

    imu: ImuParams = group(ImuParams)
    attitude: AttitudeParams = group(AttitudeParams)
    baro: BaroParams = group(BaroParams)
    airspeed: AirspeedParams = group(AirspeedParams)
    gps: GpsParams = group(GpsParams)
    vision: VisionParams = group(VisionParams)
