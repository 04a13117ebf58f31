"""IMU model: what a real floor IMU reports (REP 145, REP 103 body axes).

Input: kinematic acceleration (m/s^2) and angular rate (rad/s) at the sensor point in car-body axes,
the car-body roll and pitch (rad) and the solver rate. Effects, each switchable in :class:`ImuConfig`:
gravity projected through roll and pitch (a level IMU at rest reads +g on z), mounting misalignment,
piezo-electric high-pass (no DC, seed 000 section 2.1), anti-alias filter and decimation to the
output rate, bias, white noise (noise density), range saturation, quantisation, timestamp jitter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from ..vehicle.params import GRAVITY_MPS2

ALLOWED_RATES_HZ = (200.0, 256.0, 500.0, 1000.0)


@dataclass(frozen=True)
class ImuConfig:
    """IMU effects; ``None``/``False``/0 switches an effect off."""

    fs_hz: float = 256.0
    gravity: bool = True
    misalignment_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)   # roll, pitch, yaw of the mount
    piezo_highpass_hz: float | None = None                          # e.g. 0.2 (no DC)
    antialias: bool = True                                           # causal 8th-order Butterworth, 0.4 fs
    acc_noise_density_mps2_rthz: float = 0.0                         # e.g. 1.0e-3 (~100 ug/rtHz)
    gyro_noise_density_radps_rthz: float = 0.0                       # e.g. 1.0e-4
    acc_bias_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyro_bias_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acc_range_mps2: float | None = None                              # e.g. 16 g = 156.9
    gyro_range_radps: float | None = None
    acc_lsb_mps2: float | None = None                                # e.g. 16 g / 2^15
    gyro_lsb_radps: float | None = None
    timestamp_jitter_ns: float = 0.0                                 # std of stamp noise

    def validate(self, where: str = "sensors.imu") -> None:
        """Raise ValueError naming ``where.key`` and its allowed range; every number must be finite."""
        def real(v: object) -> bool:
            return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) \
                and bool(np.isfinite(v))
        for name in ("gravity", "antialias"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{where}.{name} = {getattr(self, name)!r}: must be true or false")
        for name in ("misalignment_rad", "acc_bias_mps2", "gyro_bias_radps"):
            v = getattr(self, name)
            if not (isinstance(v, (tuple, list, np.ndarray)) and len(v) == 3 and all(real(x) for x in v)):
                raise ValueError(f"{where}.{name} = {v!r}: must be a list of 3 finite numbers")
        for name in ("fs_hz", "acc_noise_density_mps2_rthz", "gyro_noise_density_radps_rthz", "timestamp_jitter_ns"):
            if not real(getattr(self, name)):
                raise ValueError(f"{where}.{name} = {getattr(self, name)!r}: must be a finite number"
                                 + (f", allowed {ALLOWED_RATES_HZ}" if name == "fs_hz" else ", >= 0"))
        for name in ("piezo_highpass_hz", "acc_range_mps2", "gyro_range_radps", "acc_lsb_mps2", "gyro_lsb_radps"):
            v = getattr(self, name)
            if v is not None and not real(v):
                raise ValueError(f"{where}.{name} = {v!r}: must be a finite number > 0 or null")
        if self.fs_hz not in ALLOWED_RATES_HZ:
            raise ValueError(f"{where}.fs_hz = {self.fs_hz}: allowed {ALLOWED_RATES_HZ}")
        for name in ("acc_noise_density_mps2_rthz", "gyro_noise_density_radps_rthz", "timestamp_jitter_ns"):
            if getattr(self, name) < 0:
                raise ValueError(f"{where}.{name} must be >= 0, got {getattr(self, name)}")
        if self.piezo_highpass_hz is not None and not 0 < self.piezo_highpass_hz < self.fs_hz / 4:
            raise ValueError(f"{where}.piezo_highpass_hz = {self.piezo_highpass_hz}: allowed (0, fs/4)")
        for name in ("acc_range_mps2", "gyro_range_radps", "acc_lsb_mps2", "gyro_lsb_radps"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise ValueError(f"{where}.{name} must be > 0 or null, got {v}")


def gravity_body(roll_rad: np.ndarray, pitch_rad: np.ndarray) -> np.ndarray:
    """Specific force of gravity in body axes (n, 3): g * (-sin th, sin ph cos th, cos ph cos th)."""
    return GRAVITY_MPS2 * np.stack([-np.sin(pitch_rad), np.sin(roll_rad) * np.cos(pitch_rad),
                                    np.cos(roll_rad) * np.cos(pitch_rad)], axis=-1)


def rotation_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll): sensor axes expressed in body axes."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def decimation_factor(fs_in_hz: float, fs_out_hz: float) -> int:
    q = fs_in_hz / fs_out_hz
    if abs(q - round(q)) > 1e-9 or round(q) < 1:
        raise ValueError(f"solver rate {fs_in_hz} Hz must be an integer multiple of the IMU rate {fs_out_hz} Hz")
    return int(round(q))


class ImuModel:
    """Streaming IMU: filter states, decimation phase and noise generator carry over between calls, so
    feeding a signal in chunks gives exactly the same samples as feeding it at once."""

    def __init__(self, config: ImuConfig, fs_in_hz: float, rng: np.random.Generator) -> None:
        self.config = config
        self.fs_in_hz = fs_in_hz
        self.q = decimation_factor(fs_in_hz, config.fs_hz)
        self.rng = rng
        self._phase = 0
        self._r = rotation_matrix(*config.misalignment_rad) if any(config.misalignment_rad) else None
        self._hp = (scipy.signal.butter(2, config.piezo_highpass_hz, "highpass", fs=fs_in_hz, output="sos")
                    if config.piezo_highpass_hz else None)
        self._hp_zi: np.ndarray | None = None  # set to the steady state of the first sample
        # causal anti-alias low-pass (8th-order Butterworth at 0.4 x output rate), as in a real ADC chain
        self._aa = (scipy.signal.butter(8, 0.4 * config.fs_hz, "lowpass", fs=fs_in_hz, output="sos")
                    if (config.antialias and self.q > 1) else None)
        self._aa_zi: np.ndarray | None = None  # set to the steady state of the first sample

    def process(self, acc_mps2: np.ndarray, gyro_radps: np.ndarray, roll_rad: np.ndarray,
                pitch_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(acc (m,3), gyro (m,3)) at the output rate from kinematic signals (n,3) at the input rate."""
        c = self.config
        acc = np.array(acc_mps2, dtype=float)
        gyro = np.array(gyro_radps, dtype=float)
        if c.gravity:
            acc = acc + gravity_body(roll_rad, pitch_rad)
        if self._r is not None:
            acc = acc @ self._r            # body -> sensor axes: v_s = R^T v_b
            gyro = gyro @ self._r
        if self._hp is not None:
            if self._hp_zi is None:
                # a piezo sensor has been running before the simulation starts: the steady state of the first
                # sample (gravity), so no 9.8 m/s² start-up ring on z
                self._hp_zi = scipy.signal.sosfilt_zi(self._hp)[:, :, None] * acc[0][None, None, :]
            acc, self._hp_zi = scipy.signal.sosfilt(self._hp, acc, axis=0, zi=self._hp_zi)
        both = np.hstack([acc, gyro])
        if self._aa is not None:
            if self._aa_zi is None:
                # start from the steady state of the first sample (no start-up transient on gravity)
                zi0 = scipy.signal.sosfilt_zi(self._aa)
                self._aa_zi = zi0[:, :, None] * both[0][None, None, :]
            both, self._aa_zi = scipy.signal.sosfilt(self._aa, both, axis=0, zi=self._aa_zi)
        idx = np.arange((-self._phase) % self.q, len(both), self.q)
        self._phase = (self._phase + len(both)) % self.q
        both = both[idx]
        acc, gyro = both[:, :3], both[:, 3:]
        acc = acc + np.asarray(c.acc_bias_mps2)
        gyro = gyro + np.asarray(c.gyro_bias_radps)
        # white noise of density D (unit/sqrt(Hz)) sampled at fs: std = D * sqrt(fs / 2)
        if c.acc_noise_density_mps2_rthz or c.gyro_noise_density_radps_rthz:
            noise = self.rng.standard_normal((len(acc), 6))
            acc = acc + noise[:, :3] * c.acc_noise_density_mps2_rthz * np.sqrt(c.fs_hz / 2)
            gyro = gyro + noise[:, 3:] * c.gyro_noise_density_radps_rthz * np.sqrt(c.fs_hz / 2)
        if c.acc_range_mps2:
            acc = np.clip(acc, -c.acc_range_mps2, c.acc_range_mps2)
        if c.gyro_range_radps:
            gyro = np.clip(gyro, -c.gyro_range_radps, c.gyro_range_radps)
        if c.acc_lsb_mps2:
            acc = np.round(acc / c.acc_lsb_mps2) * c.acc_lsb_mps2
        if c.gyro_lsb_radps:
            gyro = np.round(gyro / c.gyro_lsb_radps) * c.gyro_lsb_radps
        return acc, gyro


def measure(acc_mps2: np.ndarray, gyro_radps: np.ndarray, roll_rad: np.ndarray, pitch_rad: np.ndarray,
            fs_in_hz: float, config: ImuConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Batch form of :class:`ImuModel` (one call)."""
    return ImuModel(config, fs_in_hz, rng).process(acc_mps2, gyro_radps, roll_rad, pitch_rad)


def timestamps_ns(t0_ns: int, n: int, fs_hz: float, jitter_ns: float, rng: np.random.Generator) -> np.ndarray:
    """Nominal stamps t0 + k/fs plus Gaussian jitter (kept strictly increasing)."""
    t = t0_ns + np.round(np.arange(n) * 1e9 / fs_hz).astype(np.int64)
    if jitter_ns > 0:
        j = np.clip(rng.standard_normal(n) * jitter_ns, -0.45e9 / fs_hz, 0.45e9 / fs_hz)
        t = t + np.round(j).astype(np.int64)
    return t


class TimestampStream:
    """:func:`timestamps_ns` of ``n`` stamps handed out in consecutive pieces (memory O(piece)).

    The nominal stamps are elementwise, and the jitter is drawn from ``rng`` piece by piece, which gives
    the same numbers as one draw of ``n`` (numpy Generator streams do not depend on the call sizes), so
    ``concatenate(take(...))`` equals ``timestamps_ns(t0_ns, n, fs_hz, jitter_ns, rng)`` bit for bit.
    """

    def __init__(self, t0_ns: int, n: int, fs_hz: float, jitter_ns: float, rng: np.random.Generator) -> None:
        self.t0_ns, self.n, self.fs_hz, self.jitter_ns, self.rng = t0_ns, n, fs_hz, jitter_ns, rng
        self.next = 0

    def take(self, k0: int, k1: int) -> np.ndarray:
        """Stamps of samples k0..k1-1; pieces must be requested in order (k0 = the previous k1)."""
        if k0 != self.next or not k0 <= k1 <= self.n:
            raise ValueError(f"TimestampStream.take({k0}, {k1}): expected k0 = {self.next}, k1 <= {self.n}")
        self.next = k1
        t = self.t0_ns + np.round(np.arange(k0, k1) * 1e9 / self.fs_hz).astype(np.int64)
        if self.jitter_ns > 0:
            j = np.clip(self.rng.standard_normal(k1 - k0) * self.jitter_ns, -0.45e9 / self.fs_hz,
                        0.45e9 / self.fs_hz)
            t = t + np.round(j).astype(np.int64)
        return t
