"""A small reduced-order reference vehicle used by the gap benchmark and tests when ``track_sim`` is
not the simulator (or not there): it is *not* the project's simulator and is kept deliberately
independent of it, so the diagnosis is exercised against a second model form.

Model (linear, time domain, variable speed):
- vertical: car body bounce, pitch and first free-free bending mode (Euler-Bernoulli, beta·L = 4.730,
  mode shape evaluated at the secondary suspension and the sensors), two bogies (bounce, pitch),
  four wheelsets on an effective track spring (k_t, c_t; the P2 resonance);
- lateral: car body sway and yaw, two bogies; each wheelset follows the alignment through a
  second-order kinematic filter in the chainage domain with the Klingel wavelength
  lambda_k = 2·pi·sqrt(r0·b/gamma) (track-fixed by construction);
- inputs per wheelset with its own chainage offset: vertical profile + wheel out-of-roundness
  (polygon r = A·cos(N·s/r0 + phi), seed 004 eq. 3.16-3.17; flats as dips of depth d and length l
  passed as equal-area impulses), alignment;
- track: one vertical and one alignment random profile from the German spectrum form
  S(Omega) = A·Omega_c² / ((Omega² + Omega_r²)(Omega² + Omega_c²)) (low-interference coefficients
  A_v = 4.032e-7, A_a = 3.363e-7 m·rad, Omega_c = 0.8246, Omega_r = 0.0206 rad/m), wavelengths
  1-150 m; an optional recording-car high-pass at 35 m (seed 000 section 2.2) removes the long waves;
- IMU: gravity on z (REP 145), roll misalignment, optional piezo high-pass (2nd-order Butterworth),
  white noise, anti-alias decimation from 2x the output rate.

Integration: exact modal recursion of the state-space model (eigen-decomposition, one first-order
complex recursion per mode, first-order hold on the inputs) at 2x the output rate.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field
from functools import lru_cache

import numpy as np
from scipy import signal

from .recording import FRAME_POSITIONS, POSITIONS, Recording

G = 9.80665


@dataclass
class Vehicle:
    """Nominal parameters (a generic passenger coach; totals per bogie / wheelset, both sides)."""

    m_c: float = 32000.0  # car body mass, kg
    i_c: float = 1.7e6  # car body pitch and yaw inertia, kg m²
    length_m: float = 25.0
    l_s: float = 9.0  # half bogie spacing, m
    a_w: float = 1.25  # half wheelbase, m
    m_b: float = 2600.0
    i_b: float = 2100.0
    k2: float = 0.62e6  # secondary vertical per bogie, N/m
    c2: float = 3.0e4
    k1: float = 2.4e6  # primary vertical per wheelset
    c1: float = 2.0e4
    m_w: float = 1800.0  # wheelset + effective rail mass
    k_t: float = 1.5e8  # track + contact stiffness per wheelset
    c_t: float = 1.2e5
    f_bend_hz: float = 10.5
    zeta_bend: float = 0.02
    k2y: float = 0.32e6
    c2y: float = 2.5e4
    k1y: float = 6.0e6
    c1y: float = 1.0e4
    wheel_radius_m: float = 0.46
    conicity: float = 0.05
    half_gauge_m: float = 0.75
    zeta_kin: float = 0.15
    floor_height_m: float = 1.0


PERTURBABLE = ("m_c", "i_c", "m_b", "i_b", "k2", "c2", "k1", "c1", "m_w", "k_t", "c_t", "f_bend_hz",
               "zeta_bend", "k2y", "c2y", "k1y", "c1y", "conicity")


@dataclass
class Effects:
    """Effect switches; defaults describe the nominal model."""

    geometry_filter_m: float | None = None  # recording-car high-pass wavelength, None = full geometry
    extra_long_wave: dict | None = None  # {"level": s, "cutoff_m": 35, "seed": k}: added lambda > cutoff content
    flexible: bool = True
    f_bend_hz: float | None = None
    zeta_bend: float | None = None
    polygons: list = field(default_factory=list)  # {"wheelset": i, "order": N, "amplitude_m": A, "phase": p}
    flats: list = field(default_factory=list)  # {"wheelset": i, "depth_m": d, "length_m": l, "phase": p}
    k2_scale: float = 1.0
    c2_scale: float = 1.0
    payload_scale: float = 1.0
    conicity_scale: float = 1.0
    kt_scale: float = 1.0
    piezo_hz: float = 0.0
    noise_mps2_rthz: float = 0.0
    misalign_rad: float = 0.0


@dataclass
class SurrogateScenario:
    vehicle: Vehicle = field(default_factory=Vehicle)
    effects: Effects = field(default_factory=Effects)
    track_seed: int = 1
    route_length_m: float = 4000.0
    fs_hz: float = 256.0
    positions: tuple = POSITIONS
    sensor_x_m: tuple = (9.0, 5.0, 0.0, -5.0, -9.0)
    base_noise_mps2_rthz: float = 3e-4
    frame_sensors: bool = False  # IMUs on the two bogie frames (FRAME_POSITIONS), over the bogie centres

    def copy(self) -> SurrogateScenario:
        return copy.deepcopy(self)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> SurrogateScenario:
        d = dict(d)
        veh = Vehicle(**d.pop("vehicle", {}))
        eff = Effects(**d.pop("effects", {}))
        for k in ("positions", "sensor_x_m"):
            if k in d:
                d[k] = tuple(d[k])
        return cls(vehicle=veh, effects=eff, **d)


# --------------------------------------------------------------------------------------- track
DX_M = 0.25


def german_psd(omega: np.ndarray, a: float, omega_c: float = 0.8246, omega_r: float = 0.0206) -> np.ndarray:
    """One-sided PSD in m²/(rad/m) of the German spectrum form (see module docstring)."""
    return a * omega_c**2 / ((omega**2 + omega_r**2) * (omega**2 + omega_c**2))


@lru_cache(maxsize=16)
def _profile(seed: int, length_m: float, a: float, lam_min: float, lam_max: float) -> np.ndarray:
    n = int(round(length_m / DX_M))
    rng = np.random.default_rng(seed)
    k = np.fft.rfftfreq(n, DX_M)  # cycles/m
    omega = 2 * np.pi * k
    psd = np.zeros_like(k)
    band = (k >= 1 / lam_max) & (k <= 1 / lam_min)
    psd[band] = german_psd(omega[band], a) * 2 * np.pi  # per cycle/m
    dk = 1.0 / (n * DX_M)
    amp = np.sqrt(psd * dk)  # one-sided: variance = sum psd dk
    spec = amp * np.exp(1j * rng.uniform(0, 2 * np.pi, len(k))) * n / np.sqrt(2)
    return np.fft.irfft(spec, n)


def highpass_wavelength(z: np.ndarray, cutoff_m: float) -> np.ndarray:
    """Zero-phase 4th-order Butterworth high-pass over chainage at ``cutoff_m`` (recording-car filter
    emulation, seed 000 section 2.2: wavelengths above the cutoff are removed)."""
    k = np.fft.rfftfreq(len(z), DX_M)
    h2 = 1.0 / (1.0 + (1.0 / (np.maximum(k, 1e-12) * cutoff_m)) ** 8)
    return np.fft.irfft(np.fft.rfft(z) * h2**0.5, len(z))


def track_profiles(scn: SurrogateScenario) -> tuple[np.ndarray, np.ndarray]:
    """Vertical profile and alignment (m) on a 0.25 m grid from chainage 0."""
    zv = _profile(scn.track_seed, scn.route_length_m, 4.032e-7, 1.0, 150.0).copy()
    ya = _profile(scn.track_seed + 7919, scn.route_length_m, 3.363e-7, 1.0, 150.0).copy()
    e = scn.effects
    if e.geometry_filter_m:
        zv = highpass_wavelength(zv, e.geometry_filter_m)
        ya = highpass_wavelength(ya, e.geometry_filter_m)
    if e.extra_long_wave:
        lw = e.extra_long_wave
        cut = float(lw.get("cutoff_m", 35.0))
        s = float(lw.get("level", 1.0))
        seed = int(lw.get("seed", 99))
        zl = _profile(seed, scn.route_length_m, 4.032e-7, 1.0, 150.0)
        yl = _profile(seed + 7919, scn.route_length_m, 3.363e-7, 1.0, 150.0)
        zv = zv + s * (zl - highpass_wavelength(zl, cut))
        ya = ya + s * (yl - highpass_wavelength(yl, cut))
    return zv, ya


def kinematic_filter(ya: np.ndarray, wavelength_m: float, zeta: float) -> np.ndarray:
    """Wheelset lateral displacement from alignment: 2nd-order resonance at the kinematic wavenumber."""
    k = 2 * np.pi * np.fft.rfftfreq(len(ya), DX_M)
    k0 = 2 * np.pi / wavelength_m
    h = k0**2 / (k0**2 - k**2 + 2j * zeta * k0 * k)
    return np.fft.irfft(np.fft.rfft(ya) * h, len(ya))


# --------------------------------------------------------------------------------------- vehicle
def _phi_bend(x_from_centre: np.ndarray, length_m: float) -> np.ndarray:
    """First free-free bending mode shape, normalised to 1 at the ends."""
    bl, sig = 4.730040745, 0.982502215
    xi = (np.asarray(x_from_centre) + length_m / 2) * bl / length_m
    phi = np.cosh(xi) + np.cos(xi) - sig * (np.sinh(xi) + np.sin(xi))
    return phi / 2.0  # phi(ends) = 2 before scaling


def _assemble(n: int, m: int, elements):
    k_mat = np.zeros((n, n))
    c_mat = np.zeros((n, n))
    ku = np.zeros((n, m))
    cu = np.zeros((n, m))
    for k, c, g, h in elements:
        k_mat += k * np.outer(g, g)
        c_mat += c * np.outer(g, g)
        ku += k * np.outer(g, h)
        cu += c * np.outer(g, h)
    return k_mat, c_mat, ku, cu


def _vec(n: int, entries: dict[int, float]) -> np.ndarray:
    v = np.zeros(n)
    for i, val in entries.items():
        v[i] += val
    return v


def vertical_model(v: Vehicle, e: Effects, sensor_x: np.ndarray):
    """M, C, K with input matrices and sensor rows. DOFs: zc, theta_c, q_bend, zb1, thb1, zb2, thb2, zw1-4."""
    n, m = 11, 4
    mc = v.m_c * e.payload_scale
    ic = v.i_c * e.payload_scale
    phi_s = _phi_bend(np.array([v.l_s, -v.l_s]), v.length_m) if e.flexible else np.zeros(2)
    xi = np.linspace(-v.length_m / 2, v.length_m / 2, 401)
    mq = mc * float(np.mean(_phi_bend(xi, v.length_m) ** 2))
    fb = (e.f_bend_hz or v.f_bend_hz) * (1.0 if e.f_bend_hz else 1.0 / np.sqrt(e.payload_scale))
    zb = e.zeta_bend or v.zeta_bend
    kq = mq * (2 * np.pi * fb) ** 2
    cq = 2 * zb * np.sqrt(kq * mq)
    mass = np.diag([mc, ic, mq, v.m_b, v.i_b, v.m_b, v.i_b] + [v.m_w] * 4)
    els = [(kq, cq, _vec(n, {2: 1.0}), np.zeros(m))]
    k2, c2 = v.k2 * e.k2_scale, v.c2 * e.c2_scale
    for j, (sgn, zb_i, th_i) in enumerate(((1, 3, 4), (-1, 5, 6))):
        g = _vec(n, {0: 1.0, 1: sgn * v.l_s, 2: phi_s[j], zb_i: -1.0})
        els.append((k2, c2, g, np.zeros(m)))
        for w, s2 in enumerate((1, -1)):
            iw = 2 * j + w
            g = _vec(n, {zb_i: 1.0, th_i: s2 * v.a_w, 7 + iw: -1.0})
            els.append((v.k1, v.c1, g, np.zeros(m)))
            h = np.zeros(m)
            h[iw] = 1.0
            els.append((v.k_t * e.kt_scale, v.c_t, _vec(n, {7 + iw: 1.0}), h))
    k_mat, c_mat, ku, cu = _assemble(n, m, els)
    phi_x = _phi_bend(sensor_x, v.length_m) if e.flexible else np.zeros(len(sensor_x))
    rows = np.zeros((len(sensor_x), n))
    rows[:, 0] = 1.0
    rows[:, 1] = sensor_x
    rows[:, 2] = phi_x
    pitch_row = _vec(n, {1: 1.0})
    return mass, c_mat, k_mat, ku, cu, rows, pitch_row


def lateral_model(v: Vehicle, e: Effects, sensor_x: np.ndarray):
    """DOFs: yc, psi_c, yb1, yb2; inputs: wheelset lateral displacement (4)."""
    n, m = 4, 4
    mass = np.diag([v.m_c * e.payload_scale, v.i_c * e.payload_scale, v.m_b, v.m_b])
    k2, c2 = v.k2y * e.k2_scale, v.c2y * e.c2_scale
    els = []
    for j, sgn in enumerate((1, -1)):
        els.append((k2, c2, _vec(n, {0: 1.0, 1: sgn * v.l_s, 2 + j: -1.0}), np.zeros(m)))
        for w in range(2):
            h = np.zeros(m)
            h[2 * j + w] = 1.0
            els.append((v.k1y, v.c1y, _vec(n, {2 + j: 1.0}), h))
    k_mat, c_mat, ku, cu = _assemble(n, m, els)
    rows = np.zeros((len(sensor_x), n))
    rows[:, 0] = 1.0
    rows[:, 1] = sensor_x
    return mass, c_mat, k_mat, ku, cu, rows


def _modal_response(mass, c_mat, k_mat, ku, cu, rows, u: np.ndarray, h: float) -> np.ndarray:
    """Accelerations rows @ qdd for inputs u (m, n): exact modal recursion with ZOH inputs."""
    n = mass.shape[0]
    minv = np.linalg.inv(mass)
    a_mat = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k_mat, -minv @ c_mat]])
    b_mat = np.vstack([np.zeros((n, 2 * ku.shape[1])), np.hstack([minv @ ku, minv @ cu])])
    c_out = rows @ np.hstack([-minv @ k_mat, -minv @ c_mat])
    d_out = rows @ np.hstack([minv @ ku, minv @ cu])
    du = np.gradient(u, h, axis=1)
    uu = np.vstack([u, du])
    lam, vec = np.linalg.eig(a_mat)
    drive = np.linalg.solve(vec, b_mat) @ uu
    z = np.zeros_like(drive)
    for k in range(len(lam)):
        # first-order hold: exact for a drive linear between samples, z' = lam z + d(t):
        # z[n+1] = a z[n] + (I0 - I1) d[n] + I1 d[n+1], I0 = (a - 1)/lam, I1 = (a - 1 - lam h)/(lam² h)
        a = np.exp(lam[k] * h)
        i0 = (a - 1) / lam[k]
        i1 = (a - 1 - lam[k] * h) / (lam[k] ** 2 * h)
        z[k] = signal.lfilter([i1, i0 - i1], [1, -a], drive[k], zi=[-i1 * drive[k, 0]])[0]  # z[0] = 0: at rest
    return (c_out @ vec @ z).real + d_out @ uu


def simulate(scn: SurrogateScenario, t_s: np.ndarray, speed_mps: np.ndarray, x0_m: float = 0.0,
             noise_seed: int = 0, name: str = "surrogate") -> Recording:
    """Run the reference model over the given speed profile; chainage starts at ``x0_m`` (car centre)."""
    v, e = scn.vehicle, scn.effects
    over = 2
    fs = scn.fs_hz
    n_out = len(t_s)
    h = 1.0 / (fs * over)
    tf = t_s[0] + np.arange(n_out * over) * h
    spd = np.interp(tf, t_s, speed_mps)
    x = x0_m + np.concatenate([[0.0], np.cumsum(0.5 * (spd[1:] + spd[:-1]) * h)])
    zv, ya = track_profiles(scn)
    lam_k = 2 * np.pi * np.sqrt(v.wheel_radius_m * v.half_gauge_m / (v.conicity * e.conicity_scale))
    uy = kinematic_filter(ya, lam_k, v.zeta_kin)
    grid = np.arange(len(zv)) * DX_M
    offs = np.array([v.l_s + v.a_w, v.l_s - v.a_w, -v.l_s + v.a_w, -v.l_s - v.a_w])
    s_w = x[None, :] + offs[:, None]
    if s_w.min() < 0 or s_w.max() > grid[-1]:
        raise ValueError(f"run covers chainage {s_w.min():.0f}-{s_w.max():.0f} m, route has 0-{grid[-1]:.0f} m")
    rz = np.vstack([np.interp(s, grid, zv) for s in s_w])
    ry = np.vstack([np.interp(s, grid, uy) for s in s_w])
    r0 = v.wheel_radius_m
    for p in e.polygons:
        i = int(p["wheelset"])
        rz[i] += float(p["amplitude_m"]) * np.cos(int(p["order"]) * s_w[i] / r0 + float(p.get("phase", 0.0)))
    for f in e.flats:
        i = int(f["wheelset"])
        circ = 2 * np.pi * r0
        rev = (s_w[i] - float(f.get("phase", 0.0)) * r0) / circ
        k_hit = np.nonzero(np.diff(np.floor(rev)) > 0)[0]
        area = -float(f["depth_m"]) * float(f["length_m"]) / 2.0  # m * m
        for kk in k_hit:
            frac = (np.ceil(rev[kk]) - rev[kk]) / max(rev[kk + 1] - rev[kk], 1e-12)
            imp = area / max(spd[kk], 0.1) / h
            rz[i, kk] += (1 - frac) * imp
            rz[i, kk + 1] += frac * imp
    sx = np.asarray(scn.sensor_x_m, dtype=float)
    positions = tuple(scn.positions) + (FRAME_POSITIONS if scn.frame_sensors else ())
    mass, c_mat, k_mat, ku, cu, rows, pitch_row = vertical_model(v, e, sx)
    frame_z = [_vec(mass.shape[0], {3: 1.0}), _vec(mass.shape[0], {5: 1.0})] if scn.frame_sensors else []
    az_all = _modal_response(mass, c_mat, k_mat, ku, cu, np.vstack([rows, *frame_z, pitch_row]), rz, h)
    az, pitch_acc = az_all[:-1], az_all[-1]
    mass, c_mat, k_mat, ku, cu, rows = lateral_model(v, e, sx)
    frame_y = [_vec(mass.shape[0], {2: 1.0}), _vec(mass.shape[0], {3: 1.0})] if scn.frame_sensors else []
    ay = _modal_response(mass, c_mat, k_mat, ku, cu, np.vstack([rows, *frame_y]), ry, h)
    # x: the floor sensors see the car body's pitch at the floor height; a frame sensor's x is left to noise
    ax = np.vstack([np.tile(-v.floor_height_m * pitch_acc, (len(sx), 1)), np.zeros((len(frame_z), len(pitch_acc)))])
    rng = np.random.default_rng(noise_seed)
    acc = {}
    sos_hp = signal.butter(2, e.piezo_hz, "highpass", fs=fs, output="sos") if e.piezo_hz > 0 else None
    sigma = np.hypot(scn.base_noise_mps2_rthz, e.noise_mps2_rthz) * np.sqrt(fs / 2)
    for i, pos in enumerate(positions):
        tri = np.vstack([ax[i], ay[i], az[i]])
        tri = signal.decimate(tri, over, ftype="fir", zero_phase=True, axis=1)[:, :n_out]
        tri[2] += G
        if e.misalign_rad:
            c, s = np.cos(e.misalign_rad), np.sin(e.misalign_rad)
            tri[1], tri[2] = c * tri[1] + s * tri[2], -s * tri[1] + c * tri[2]
        if sos_hp is not None:  # running before the record starts: steady state of the mean (no start-up ring)
            zi = signal.sosfilt_zi(sos_hp)[:, None, :] * tri.mean(axis=1)[None, :, None]
            tri = signal.sosfilt(sos_hp, tri, axis=1, zi=zi)[0]
        tri = tri + rng.normal(0.0, sigma, tri.shape)
        acc[pos] = tri.T.copy()
    return Recording(np.asarray(t_s, float), np.asarray(speed_mps, float), x[::over][:n_out].copy(), acc, name,
                     {"model": "surrogate", "kinematic_wavelength_m": float(lam_k)})
