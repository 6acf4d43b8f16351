#!/usr/bin/env python3
"""How a person moves a flight controller through a calibration, from physics and datasheets.

An implementation independent of imucal's C++ simulator (numpy only), used by
tests/live/fake_board.py (`--motion hand`, its default) and, offline, to write imucal CSV sessions
with the exact truth (`python3 hand_motion.py --csv s.csv --seed 3 --duration 120`, or
`fake_board.py --csv ...`, which applies the board's calibration errors).

Frames and conventions
----------------------
World is NED (gravity g_vec = (0, 0, +g), down). C(t) maps world vectors to body (FRD) axes and
the body rate ω (what a gyro reads) is defined by dC/dt = -[ω]x C. The accelerometer reads the
specific force f = C (a_lin - g_vec) in body axes (level and still: f = (0, 0, -g)); a_lin is the
world acceleration of the sensor. Course poses are body directions of f (as imucal names them).

What the person does (HandMotion)
---------------------------------
* Boot: the board lies level on the table for `boot_s` (3 s) while the ground station connects.
* The ten COURSE poses in order, then a tumble, then the course again (new draws), forever.
* Each pose is placed as a person would: the nominal direction, a random yaw and a tilt error of a
  few degrees (`tilt_error_deg`); the truth records the attitude actually held.
* Moves are minimum-jerk: C(t) = exp([s(τ) φ]x) C_a with φ = log(C_b C_aᵀ) and
  s(τ) = 10τ³ - 15τ⁴ + 6τ⁵, τ = (t - t0)/T; the base rate is its exact derivative, ω = -ṡ φ, so
  rate and angular acceleration are zero at both ends. T is drawn per move in `move_range`
  (0.8-2.5 s), longer for bigger turns. The hand also translates a few cm (min-jerk, plus a lift
  of 2-5 cm when the board goes from table to table); that acceleration is in f.
* Holds are drawn per pose in `hold_range` (1.5-5 s) or fixed (`hold_s`). Held by hand
  (`support="hand"`): physiological tremor (narrow-band, 8-12 Hz, per-axis RMS drawn per seed in
  0.015-0.04 deg, i.e. an amplitude of a few hundredths of a degree) plus a slow postural sway
  (0.2-0.5 Hz, amplitude about 0.1 deg), with the matching small translations (tremor
  0.01-0.03 m/s² RMS, sway ~2 mm). Both are a body-frame rotation δ(t) applied as
  C = exp(-[δ]x) B(t) on the base motion B, and the gyro gets the exact derivative
  ω = J_l(-δ) δ̇ + exp(-[δ]x) ω_B (J_l the left Jacobian of SO(3)). On a table
  (`support="table"`) the hand lets go: tremor and sway fade out over the last 0.25 s of the move
  and back in over the first 0.25 s of the next one, so a table hold is perfectly still.
* The tumble: C = E1(θ1) E2(θ2) E3(θ3) C_0 with Ei = exp([θi e_i]x) about the body x, y, z axes,
  θi = r_i Φ(u) + A_i e(u) sin(2π f_i u + φ_i): incommensurate rates r_i of 20-45 deg/s drawn per
  seed, a slow wobble, and a min-jerk speed envelope e(u) (1.5 s up, 1.5 s down, Φ = ∫e) so it
  starts and stops smoothly. Mixing three axes sweeps the field over the whole sphere;
  ω = -(θ̇1 e1 + θ̇2 E1 e2 + θ̇3 E1 E2 e3) exactly. The hand's tremor rides on it.
* Optional motor-like vibration (`Vibration`): a rotor frequency drawn in 80-200 Hz with its 2nd
  and 3rd harmonics, `amp` m/s² per axis in the accelerometer and a matching small angular
  vibration (in the attitude and, as its derivative, in the gyro). Sampled without an
  anti-alias filter, so it aliases at the sample rate as on a real board whose filter is set wide.

Blind and follow
----------------
Blind (the default): each hold lasts its drawn duration whatever the session does. Follow: the
board cannot see imucal's state over MAVLink, so the session's progress comes from outside through
a callable `follow(t) -> int`, the number of points the session has taken so far. fake_board.py
builds it from `--follow-file PATH`: the number of non-empty lines of PATH (0 while PATH is absent;
re-read when its size or mtime changes); a harness appends a line whenever imucal-tui reports a new
point (or rewrites it with N lines). A follow hold lasts at least `follow_min_hold_s` (1 s), ends a
reaction time (0.2-0.6 s, drawn) after the count first exceeds the count at the hold's start, and
is given up after `follow_timeout_s` (30 s) so a stalled session cannot hang the board. Chosen
over parsing STATUSTEXT or the TUI's screen from inside the board: a plain file is robust to
restarts of either side, needs no protocol and is trivial to write from any harness.

Sensors (SensorModel)
---------------------
White noise per axis from the datasheets in IMU_SPECS and MAG_SPECS: accelerometer and gyro
σ = noise density × sqrt(BW) with BW = rate/2 (an ideal anti-alias filter at Nyquist; `noise_bw_hz`
overrides), the magnetometer's datasheet RMS noise per sample. The gyro has a turn-on bias drawn
per seed, uniform in ±`gyro_bias_max` (0.05 rad/s) per axis, drifting as a random walk
(`gyro_drift` = 1e-4 rad/s/√s: about 1e-3 rad/s over a 2-minute session, the size of a MEMS gyro's
zero-rate drift over 10 °C at 0.005 °/s/°C). Timestamps jitter (σ 0.2 ms by default) and
occasional samples are lost (0.2 %, in bursts of 1-5).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field

import numpy as np

G0 = 9.80665
DEG = math.pi / 180.0
S = math.sqrt(0.5)
UP = np.array([0.0, 0.0, -1.0])  # body direction of f when level (NED/FRD)

COURSE = [(0, 0, -1), (0, 0, 1), (0, 1, 0), (0, -1, 0), (-1, 0, 0), (1, 0, 0),
          (0, S, -S), (0, -S, -S), (-S, 0, -S), (S, 0, -S)]
COURSE_NAMES = ["up", "down", "left", "right", "forward", "backward",
                "45_left", "45_right", "45_forward", "45_backward"]

# A field for offline sessions without a position (Zurich, WMM2025, 2026: about 0.48 G, dip 63°).
DEFAULT_FIELD_NED_G = (0.2158, 0.0063, 0.4303)


# ---- datasheet figures ---------------------------------------------------------------------
@dataclass(frozen=True)
class ImuSpec:
    """An accelerometer + gyro. Densities are typical values, white-noise region, per axis."""
    name: str
    accel_ug_rthz: tuple  # µg/√Hz (x, y, z)
    gyro_dps_rthz: tuple  # °/s/√Hz (x, y, z)
    source: str
    note: str = ""

    def accel_sigma(self, bw_hz):
        """m/s² per sample at noise bandwidth bw_hz."""
        return np.array(self.accel_ug_rthz) * 1e-6 * G0 * math.sqrt(bw_hz)

    def gyro_sigma(self, bw_hz):
        """rad/s per sample at noise bandwidth bw_hz."""
        return np.array(self.gyro_dps_rthz) * DEG * math.sqrt(bw_hz)


@dataclass(frozen=True)
class MagSpec:
    """A magnetometer. Its datasheet gives RMS noise per sample in a stated mode."""
    name: str
    rms_ut: tuple  # µT RMS (x, y, z)
    source: str
    verified: bool = True
    note: str = ""

    def sigma_gauss(self):
        return np.array(self.rms_ut) * 1e-2  # 1 µT = 0.01 G


IMU_SPECS = {
    # TDK InvenSense ICM-42688-P (Pixhawk 6C/6X, Durandal, ...).
    "icm42688p": ImuSpec(
        "ICM-42688-P", (70.0, 70.0, 70.0), (0.0028, 0.0028, 0.0028),
        "TDK InvenSense DS-000347 rev 1.7, ICM-42688-P features (low-noise mode): "
        "gyroscope noise 2.8 mdps/√Hz, accelerometer noise 70 µg/√Hz",
        "the spec table is said (by a third party citing rev 1.6, Table 2) to split the accel into "
        "65 µg/√Hz (x, y) and 70 (z); not checked here, so 70 on every axis"),
    # Bosch BMI088 (Pixhawk 6C/6X, Cube Orange, ...).
    "bmi088": ImuSpec(
        "BMI088", (160.0, 160.0, 190.0), (0.014, 0.014, 0.014),
        "Bosch BST-BMI088-DS001 rev 1.9: accelerometer output noise density 160 (x, y) and 190 (z) "
        "µg/√Hz at ±3 g, normal mode; gyroscope rate noise density 0.014 °/s/√Hz (Table 5)",
        "the spec page was not readable here: values as quoted from rev 1.9 by two independent "
        "third-party sources; Bosch's product page rounds the accel to 175 µg/√Hz; the datasheet "
        "gives no accel figure at the ±24 g range PX4 and ArduPilot use"),
    # TDK InvenSense ICM-20602 (Pixhawk 4, Pixhawk 6C early, CUAV, ...).
    "icm20602": ImuSpec(
        "ICM-20602", (100.0, 100.0, 100.0), (0.004, 0.004, 0.004),
        "TDK InvenSense DS-000176 rev 1.0, page 1 (high performance specs): gyroscope noise "
        "±4 mdps/√Hz, accelerometer noise 100 µg/√Hz"),
}

MAG_SPECS = {
    # iSentek IST8310 (Pixhawk 4/5X/6C/6X internal, many GPS masts).
    "ist8310": MagSpec(
        "IST8310", (0.3, 0.3, 0.3),
        "iSentek IST8310 datasheet v1.2/v1.8: output resolution 0.3 µT/LSB (14-bit, 16x averaging as "
        "PX4 and ArduPilot set it)",
        verified=False,
        note="no RMS noise figure could be read from the datasheet here: taken as 1 LSB = 0.3 µT "
             "per axis; replace when checked"),
    # PNI RM3100 (Here3/Here4, CUAV NEO 3 Pro, mRo).
    "rm3100": MagSpec(
        "RM3100", (0.015, 0.015, 0.015),
        "PNI RM3100 User Manual, Table 3-1: noise 15 nT at cycle count 200 (75 LSB/µT, "
        "about 147 Hz for three axes)"),
    # ST LIS3MDL (Pixhawk 2.1 Cube, Matek, SpeedyBee, many GPS modules).
    "lis3mdl": MagSpec(
        "LIS3MDL", (0.32, 0.32, 0.41),
        "ST LIS3MDL datasheet DocID024204: RMS noise 3.2 (x), 3.2 (y), 4.1 (z) mgauss, "
        "ultra-high-performance mode (tabulated at ±12 gauss)"),
}


# ---- rotations -----------------------------------------------------------------------------
def skew(v):
    v = np.asarray(v, float)
    o = np.zeros(v.shape[:-1] + (3, 3))
    o[..., 0, 1], o[..., 0, 2] = -v[..., 2], v[..., 1]
    o[..., 1, 0], o[..., 1, 2] = v[..., 2], -v[..., 0]
    o[..., 2, 0], o[..., 2, 1] = -v[..., 1], v[..., 0]
    return o


def _coeffs(th):
    """sinθ/θ, (1-cosθ)/θ², (θ-sinθ)/θ³, safely for small θ."""
    th = np.asarray(th, float)
    small = th < 1e-3
    t2 = th * th
    ts = np.where(small, 1.0, th)
    a = np.where(small, 1 - t2 / 6 + t2 * t2 / 120, np.sin(ts) / ts)
    b = np.where(small, 0.5 - t2 / 24 + t2 * t2 / 720, (1 - np.cos(ts)) / (ts * ts))
    c = np.where(small, 1 / 6 - t2 / 120 + t2 * t2 / 5040, (ts - np.sin(ts)) / (ts ** 3))
    return a, b, c


def exp_so3(phi):
    """exp([φ]x) for φ (..., 3)."""
    phi = np.asarray(phi, float)
    K = skew(phi)
    a, b, _ = _coeffs(np.linalg.norm(phi, axis=-1))
    return np.eye(3) + a[..., None, None] * K + b[..., None, None] * (K @ K)


def left_jacobian(phi):
    """J_l(φ): d/dt exp([φ]x) · exp([φ]x)ᵀ = [J_l(φ) φ̇]x."""
    phi = np.asarray(phi, float)
    K = skew(phi)
    _, b, c = _coeffs(np.linalg.norm(phi, axis=-1))
    return np.eye(3) + b[..., None, None] * K + c[..., None, None] * (K @ K)


def log_so3(R):
    """Rotation vector of one rotation matrix, robust up to and at 180°."""
    R = np.asarray(R, float)
    c = max(-1.0, min(1.0, (np.trace(R) - 1) / 2))
    ang = math.acos(c)
    if ang < 1e-9:
        return np.zeros(3)
    if ang < math.pi - 1e-4:
        w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * math.sin(ang))
        return w * ang
    B = (R + np.eye(3)) / 2  # = k kᵀ at 180°
    i = int(np.argmax(np.diag(B)))
    k = B[:, i] / math.sqrt(max(B[i, i], 1e-300))
    # the sign of k is free at 180°; near it, pick the one that matches the antisymmetric part
    s = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if float(np.dot(s, k)) < 0:
        k = -k
    return k / np.linalg.norm(k) * ang


def rot_between(a, b):
    """Smallest rotation taking unit vector a to unit vector b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    v, c = np.cross(a, b), float(np.dot(a, b))
    if c < -0.999999:
        axis = np.cross(a, [1.0, 0, 0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0, 1.0, 0])
        return exp_so3(axis / np.linalg.norm(axis) * math.pi)
    vx = skew(v)
    return np.eye(3) + vx + vx @ vx / (1 + c)


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def angle_between(R1, R2):
    """Angle (rad) of R1 R2ᵀ, for (..., 3, 3)."""
    tr = np.trace(np.asarray(R1) @ np.swapaxes(np.asarray(R2), -1, -2), axis1=-2, axis2=-1)
    return np.arccos(np.clip((tr - 1) / 2, -1, 1))


# ---- profiles ------------------------------------------------------------------------------
def min_jerk(x):
    """s(x) = 10x³ - 15x⁴ + 6x⁵ on [0, 1] (clamped outside) and its first two x-derivatives."""
    x = np.clip(np.asarray(x, float), 0.0, 1.0)
    s = x ** 3 * (10 - 15 * x + 6 * x * x)
    d1 = 30 * x * x * (1 - x) ** 2
    d2 = 60 * x * (1 - x) * (1 - 2 * x)
    return s, d1, d2


def min_jerk_integral(x):
    """∫₀ˣ s = 2.5x⁴ - 3x⁵ + x⁶ for x in [0, 1]."""
    x = np.clip(np.asarray(x, float), 0.0, 1.0)
    return x ** 4 * (2.5 - 3 * x + x * x)


def bump(x):
    """b(x) = 64x³(1-x)³: 0 at both ends with zero slope and curvature, 1 at the middle."""
    x = np.clip(np.asarray(x, float), 0.0, 1.0)
    b = 64 * x ** 3 * (1 - x) ** 3
    d1 = 192 * x * x * (1 - x) ** 2 * (1 - 2 * x)
    d2 = 384 * x * (1 - x) * (1 - 5 * x + 5 * x * x)
    return b, d1, d2


class Sines:
    """A 3-vector sum of sinusoids, x_i(t) = Σ_k A_ik sin(2π f_ik t + φ_ik), with derivatives."""

    def __init__(self, amp, freq, phase):
        self.amp, self.freq, self.phase = (np.asarray(v, float) for v in (amp, freq, phase))  # (3, K)

    @classmethod
    def narrow_band(cls, rng, rms, f_lo, f_hi, k=6, centre=None, spread=None):
        """K components per axis in [f_lo, f_hi] whose total RMS per axis is rms (3,)."""
        rms = np.broadcast_to(np.asarray(rms, float), (3,))
        if centre is None:
            f = rng.uniform(f_lo, f_hi, (3, k))
        else:
            f = np.clip(rng.normal(centre, spread, (3, k)), f_lo, f_hi)
        w = rng.rayleigh(1.0, (3, k))
        amp = rms[:, None] * math.sqrt(2) * w / np.linalg.norm(w, axis=1, keepdims=True)
        return cls(amp, f, rng.uniform(0, 2 * math.pi, (3, k)))

    @classmethod
    def zero(cls):
        return cls(np.zeros((3, 1)), np.ones((3, 1)), np.zeros((3, 1)))

    @classmethod
    def concat(cls, *parts):
        return cls(*(np.concatenate([getattr(p, k) for p in parts], axis=1) for k in ("amp", "freq", "phase")))

    def rms(self):
        return np.sqrt((self.amp ** 2).sum(axis=1) / 2)

    def eval(self, t):
        t = np.asarray(t, float)
        w = 2 * math.pi * self.freq
        arg = w[None] * t[:, None, None] + self.phase[None]
        s, c = np.sin(arg), np.cos(arg)
        x = (self.amp[None] * s).sum(-1)
        xd = (self.amp[None] * w[None] * c).sum(-1)
        xdd = -(self.amp[None] * (w * w)[None] * s).sum(-1)
        return x, xd, xdd


class Vibration:
    """Motor-like vibration: a rotor frequency with 2nd and 3rd harmonics; amp m/s² per axis in the
    accelerometer (body axes) and an angular vibration whose rate is about 0.01 rad/s per m/s²."""

    HARMONICS = (1.0, 2.0, 3.0)
    WEIGHTS = (1.0, 0.5, 0.25)

    def __init__(self, amp, rng, rotor_hz=(80.0, 200.0)):
        self.amp = float(amp)
        self.rotor_hz = float(rng.uniform(*rotor_hz))
        f = np.array([[self.rotor_hz * h for h in self.HARMONICS]] * 3)
        scale = rng.uniform(0.5, 1.0, (3, 1)) * np.array(self.WEIGHTS)[None]
        norm = np.sqrt((scale ** 2).sum(axis=1, keepdims=True))
        a = self.amp * scale / norm  # peak m/s² per axis over the harmonics ≈ amp
        self.accel = Sines(a, f, rng.uniform(0, 2 * math.pi, (3, 3)))
        rate = 0.01 * a  # rad/s amplitude of the angular vibration
        self.angle = Sines(rate / (2 * math.pi * f), f, rng.uniform(0, 2 * math.pi, (3, 3)))

    def eval(self, t):
        """(accel body (N,3), δ (N,3), δ̇ (N,3))."""
        if self.amp <= 0:
            z = np.zeros((len(np.atleast_1d(t)), 3))
            return z, z, z
        t = np.atleast_1d(t)
        a, _, _ = self.accel.eval(t)
        d, dd, _ = self.angle.eval(t)
        return a, d, dd


# ---- the person ----------------------------------------------------------------------------
@dataclass
class HandConfig:
    support: str = "hand"                 # "hand": held through the holds; "table": rests on a table
    hold_s: float | None = None           # fixed hold, else drawn per pose in hold_range
    hold_range: tuple = (1.5, 5.0)
    move_range: tuple = (0.8, 2.5)
    boot_s: float = 3.0                   # level on the table before the first pose
    tumble_s: float = 100.0
    poses: tuple = tuple(COURSE)
    pose_names: tuple = tuple(COURSE_NAMES)
    tilt_error_deg: float = 3.0           # how far a person's pose is off the nominal (max)
    translation_m: tuple = (0.01, 0.05)   # hand displacement per move
    lift_m: tuple | None = None           # vertical lift during a move; default per support
    tremor_deg: tuple = (0.015, 0.04)     # per-axis RMS of the tremor rotation, drawn per seed
    tremor_hz: tuple = (8.0, 12.0)
    tremor_accel: tuple = (0.01, 0.03)    # per-axis RMS m/s² of the tremor translation
    sway_deg: float = 0.1                 # amplitude of the slow sway (RMS = amplitude/√2)
    sway_hz: tuple = (0.2, 0.5)
    sway_m: float = 0.002                 # amplitude of the sway translation
    hand_ramp_s: float = 0.25             # hand lets go / takes hold over this (table support)
    tumble_rate_dps: tuple = (20.0, 45.0)
    tumble_ramp_s: float = 1.5
    vibration: float = 0.0                # m/s²; 0 = none
    rotor_hz: tuple = (80.0, 200.0)
    follow_min_hold_s: float = 1.0
    follow_reaction_s: tuple = (0.2, 0.6)
    follow_timeout_s: float = 30.0
    follow_check_s: float = 0.05

    def __post_init__(self):
        if self.support not in ("hand", "table"):
            raise ValueError(f"support must be hand or table, not {self.support!r}")
        if self.lift_m is None:
            self.lift_m = (0.02, 0.05) if self.support == "table" else (0.0, 0.02)


@dataclass
class Segment:
    kind: str            # "rest" | "move" | "hold" | "tumble"
    t0: float
    t1: float | None     # None: an open hold (follow mode)
    C0: np.ndarray       # base attitude at t0
    p0: np.ndarray       # position at t0 (world, m)
    m0: float            # hand envelope at t0, in the middle, at t1
    m_mid: float
    m1: float
    data: dict = field(default_factory=dict)

    def end_state(self):
        """Base attitude and position at t1."""
        if self.kind in ("rest", "hold"):
            return self.C0, self.p0
        C, _, p, _ = self.base(np.array([self.t1]))
        return C[0], p[0]

    def base(self, t):
        """Base attitude C (n,3,3), base body rate (n,3), position (n,3), world accel (n,3)."""
        n = len(t)
        if self.kind in ("rest", "hold"):
            return (np.broadcast_to(self.C0, (n, 3, 3)), np.zeros((n, 3)),
                    np.broadcast_to(self.p0, (n, 3)), np.zeros((n, 3)))
        if self.kind == "move":
            d = self.data
            T = self.t1 - self.t0
            x = (t - self.t0) / T
            s, s1, s2 = min_jerk(x)
            C = exp_so3(s[:, None] * d["phi"][None]) @ self.C0
            w = -(s1 / T)[:, None] * d["phi"][None]
            b, b1, b2 = bump(x)
            p = self.p0 + s[:, None] * d["dp"] + b[:, None] * d["lift"]
            a = (s2 / T ** 2)[:, None] * d["dp"] + (b2 / T ** 2)[:, None] * d["lift"]
            return C, w, p, a
        # tumble
        d = self.data
        u = t - self.t0
        D = self.t1 - self.t0
        e, e1, e2, Phi = self._envelope(u, D, d["ramp"])
        arg = 2 * math.pi * d["f"][None] * u[:, None] + d["ph"][None]
        th = d["r"][None] * Phi[:, None] + d["A"][None] * e[:, None] * np.sin(arg)
        thd = (d["r"][None] * e[:, None] + d["A"][None] * (e1[:, None] * np.sin(arg)
               + e[:, None] * 2 * math.pi * d["f"][None] * np.cos(arg)))
        ex, ey, ez = np.eye(3)
        E1, E2, E3 = exp_so3(th[:, :1] * ex), exp_so3(th[:, 1:2] * ey), exp_so3(th[:, 2:3] * ez)
        C = E1 @ E2 @ E3 @ self.C0
        E1e2 = E1 @ ey
        E12e3 = (E1 @ E2) @ ez
        w = -(thd[:, :1] * ex[None] + thd[:, 1:2] * E1e2 + thd[:, 2:3] * E12e3)
        q, qd, qdd = d["wander"].eval(u)
        p = self.p0 + e[:, None] * q
        a = e2[:, None] * q + 2 * e1[:, None] * qd + e[:, None] * qdd
        return C, w, p, a

    @staticmethod
    def _envelope(u, D, R):
        """Speed envelope of the tumble: up over R, 1, down over R; its derivatives; Φ = ∫e."""
        up, up1, up2 = min_jerk(u / R)
        dn, dn1, dn2 = min_jerk((D - u) / R)
        e = np.minimum(up, dn)
        first = u < D / 2
        e1 = np.where(first, up1 / R, -dn1 / R)
        e2 = np.where(first, up2 / R ** 2, dn2 / R ** 2)
        Phi = np.where(u < R, R * min_jerk_integral(u / R),
                       np.where(u <= D - R, R / 2 + (u - R),
                                R / 2 + (D - 2 * R) + R * (0.5 - min_jerk_integral((D - u) / R))))
        return e, e1, e2, Phi

    def envelope(self, t):
        """The hand's share m(t) of tremor and sway (1 held, 0 let go) and its derivatives."""
        n = len(t)
        if self.m0 == self.m_mid == self.m1:
            return np.full(n, self.m_mid), np.zeros(n), np.zeros(n)
        R = self.data["hand_ramp"]
        up, up1, up2 = min_jerk((t - self.t0) / R)
        dn, dn1, dn2 = min_jerk((t - (self.t1 - R)) / R)
        ku, kd = self.m_mid - self.m0, self.m_mid - self.m1
        m = self.m0 + ku * up - kd * dn
        return m, (ku * up1 - kd * dn1) / R, (ku * up2 - kd * dn2) / R ** 2


class HandMotion:
    """A person moving the board (see the module docstring). Times in seconds from the start.

    state(t) -> (C, ω, a_lin[, p]) for a scalar or an array of times. In follow mode, call it with
    non-decreasing times (as a board does); the schedule grows as the session advances.
    """

    def __init__(self, seed=1, config: HandConfig | None = None, follow=None):
        self.cfg = config or HandConfig()
        self.follow = follow
        ss = np.random.SeedSequence([int(seed), 0x4A4E44])
        s_sched, s_hand, s_vib = ss.spawn(3)
        self.rng = np.random.default_rng(s_sched)
        hr = np.random.default_rng(s_hand)
        c = self.cfg
        self.tremor_rms_deg = hr.uniform(*c.tremor_deg, 3)
        centre = hr.uniform(c.tremor_hz[0] + 0.5, c.tremor_hz[1] - 0.5)
        self.tremor = Sines.narrow_band(hr, self.tremor_rms_deg * DEG, *c.tremor_hz, k=6, centre=centre, spread=0.8)
        self.sway = Sines.narrow_band(hr, np.full(3, c.sway_deg / math.sqrt(2)) * DEG, *c.sway_hz, k=3)
        # translations: tremor (8-12 Hz) and sway, given as positions whose 2nd derivative is the accel
        acc_rms = hr.uniform(*c.tremor_accel, 3)
        tt = Sines.narrow_band(hr, np.ones(3), *c.tremor_hz, k=6, centre=centre, spread=0.8)
        tt.amp = tt.amp * (acc_rms / np.sqrt(((tt.amp * (2 * math.pi * tt.freq) ** 2) ** 2).sum(1) / 2))[:, None]
        self.tremor_t = tt
        self.sway_t = Sines.narrow_band(hr, np.full(3, c.sway_m / math.sqrt(2)), *c.sway_hz, k=3)
        self.vibration = Vibration(c.vibration, np.random.default_rng(s_vib), c.rotor_hz)
        self._rot = Sines.concat(self.tremor, self.sway)        # evaluated together
        self._trans = Sines.concat(self.tremor_t, self.sway_t)
        self.segments: list[Segment] = []
        self._starts = []
        self._cycle = 0
        self._queue = []           # what is left of the current cycle: ("pose", k) | ("tumble",)
        self._last_check = -math.inf
        self.tumble_start = math.inf
        self.m_hold = 1.0 if c.support == "hand" else 0.0
        rest = Segment("rest", 0.0, c.boot_s, np.eye(3), np.zeros(3), 0.0, 0.0, 0.0)
        self._append(rest)
        if self.follow is None:  # blind: the whole first cycle is known from the start
            while self._cycle == 0 or self._queue:
                self._schedule_next()

    # ---- schedule ----
    def _append(self, seg):
        self.segments.append(seg)
        self._starts.append(seg.t0)
        self._starts_arr = np.array(self._starts)

    def _new_cycle(self):
        self._cycle += 1
        self._queue = [("pose", k) for k in range(len(self.cfg.poses))] + [("tumble",)]

    def _pose_attitude(self, k):
        c, r = self.cfg, self.rng
        C = rot_between(UP, c.poses[k]) @ rot_z(r.uniform(-math.pi, math.pi))
        e = r.normal(size=3)
        e *= r.uniform(0, c.tilt_error_deg) * DEG / np.linalg.norm(e)
        return exp_so3(e) @ C

    def _schedule_next(self):
        """Add the move and hold (or the tumble) that follow the last closed segment."""
        if not self._queue:
            self._new_cycle()
        last = self.segments[-1]
        C_a, p_a = last.end_state()
        t = last.t1
        c, r = self.cfg, self.rng
        item = self._queue.pop(0)
        if item[0] == "tumble":
            D = c.tumble_s
            rates = r.uniform(*c.tumble_rate_dps, 3) * DEG * r.choice([-1.0, 1.0], 3)
            data = {"r": rates, "A": r.uniform(0.2, 0.6, 3), "f": r.uniform(0.05, 0.2, 3),
                    "ph": r.uniform(0, 2 * math.pi, 3), "ramp": c.tumble_ramp_s, "hand_ramp": c.hand_ramp_s,
                    "wander": Sines(r.uniform(0.01, 0.03, (3, 1)), r.uniform(0.1, 0.3, (3, 1)), np.zeros((3, 1)))}
            seg = Segment("tumble", t, t + D, C_a, p_a, last.m1, 1.0, 1.0, data)
            if self._cycle == 1:
                self.tumble_start = t
            self._append(seg)
            return
        k = item[1]
        C_b = self._pose_attitude(k)
        phi = log_so3(C_b @ C_a.T)
        ang = float(np.linalg.norm(phi))
        lo, hi = c.move_range
        T = lo + (hi - lo) * float(np.clip(0.5 * ang / math.pi + 0.5 * r.uniform(), 0, 1))
        direction = r.normal(size=3)
        direction /= np.linalg.norm(direction)
        dp = -0.5 * p_a + direction * r.uniform(*c.translation_m)
        lift = np.array([0.0, 0.0, -r.uniform(*c.lift_m)])  # up is -z in NED
        mv = Segment("move", t, t + T, C_a, p_a, last.m1, 1.0, self.m_hold,
                     {"phi": phi, "dp": dp, "lift": lift, "hand_ramp": min(c.hand_ramp_s, T / 2)})
        self._append(mv)
        C_end, p_end = mv.end_state()
        th = t + T
        if self.follow is None:
            dur = c.hold_s if c.hold_s is not None else r.uniform(*c.hold_range)
            t1 = th + dur
        else:
            t1 = None
        hold = Segment("hold", th, t1, C_end, p_end, self.m_hold, self.m_hold, self.m_hold,
                       {"pose": k, "name": c.pose_names[k], "cycle": self._cycle,
                        "reaction": r.uniform(*c.follow_reaction_s)})
        self._append(hold)

    def _extend(self, t):
        """Make the schedule cover time t (follow mode may leave the last hold open)."""
        while True:
            last = self.segments[-1]
            if last.t1 is None:
                if not self._try_release(last, t):
                    return
                continue
            if last.t1 > t:
                return
            self._schedule_next()

    def _try_release(self, hold, t):
        """Follow mode: close the open hold if the person lets go by time t (True when closed)."""
        c = self.cfg
        if t < hold.t0:
            return False  # still moving into it
        if "count0" not in hold.data:  # what the session had when the pose was reached
            hold.data["count0"] = int(self.follow(t))
            self._last_check = t
        if "release_at" not in hold.data and t - self._last_check >= c.follow_check_s:
            self._last_check = t
            if int(self.follow(t)) > hold.data["count0"]:
                hold.data["release_at"] = t + hold.data["reaction"]  # seen, then the hand moves
        if "release_at" in hold.data:
            end, why = max(hold.data["release_at"], hold.t0 + c.follow_min_hold_s), "point taken"
        else:
            end, why = hold.t0 + c.follow_timeout_s, "timeout"
            if t < end:
                return False
        hold.t1 = end
        hold.data["released"] = why
        return True

    # ---- evaluation ----
    def state(self, t, with_position=False):
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, float))
        self._extend(float(t.max()))
        idx = np.searchsorted(self._starts_arr, t, side="right") - 1
        idx = np.clip(idx, 0, len(self.segments) - 1)
        n = len(t)
        if (idx == idx[0]).all():  # one segment (always so for a board's single time)
            seg = self.segments[idx[0]]
            tt = t if seg.t1 is None else np.minimum(t, seg.t1)
            B, wB, p, a = seg.base(tt)
            m, md, mdd = seg.envelope(tt)
        else:
            B = np.empty((n, 3, 3))
            wB, p, a = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
            m, md, mdd = np.empty(n), np.empty(n), np.empty(n)
            for i in np.unique(idx):
                sel = idx == i
                seg = self.segments[i]
                tt = t[sel]
                if seg.t1 is not None:
                    tt = np.minimum(tt, seg.t1)
                B[sel], wB[sel], p[sel], a[sel] = seg.base(tt)
                m[sel], md[sel], mdd[sel] = seg.envelope(tt)
        dh, dhd, _ = self._rot.eval(t)
        av, dv, dvd = self.vibration.eval(t)
        delta = m[:, None] * dh + dv
        delta_d = md[:, None] * dh + m[:, None] * dhd + dvd
        E = exp_so3(-delta)
        C = E @ B
        w = (left_jacobian(-delta) @ delta_d[..., None])[..., 0] + (E @ wB[..., None])[..., 0]
        q, qd, qdd = self._trans.eval(t)
        p = p + m[:, None] * q
        a = a + mdd[:, None] * q + 2 * md[:, None] * qd + m[:, None] * qdd
        # body-frame vibration acceleration, expressed in the world so that f = C (a - g) holds
        a = a + (np.swapaxes(C, 1, 2) @ av[..., None])[..., 0]
        out = (C, w, a, p) if with_position else (C, w, a)
        return tuple(x[0] for x in out) if scalar else out

    def specific_force(self, t, g=G0):
        C, _, a = self.state(t)
        gv = np.array([0.0, 0.0, g])
        return (C @ (a - gv)[..., None])[..., 0] if np.ndim(t) else C @ (a - gv)

    def holds(self, until=math.inf, include_rest=True):
        """The stationary spans scheduled so far (closed ones only), as truth dicts."""
        out = []
        for s in self.segments:
            if s.kind not in ("hold", "rest") or s.t1 is None or s.t0 >= until:
                continue
            if s.kind == "rest" and not include_rest:
                continue
            f_dir = s.C0 @ UP
            d = {"start": s.t0, "end": min(s.t1, until), "kind": "pose" if s.kind == "hold" else "rest",
                 "support": "table" if s.m_mid == 0 else "hand",
                 "direction": f_dir.tolist()}
            if s.kind == "hold":
                nominal = np.array(self.cfg.poses[s.data["pose"]], float)
                nominal /= np.linalg.norm(nominal)
                err = math.degrees(math.acos(float(np.clip(f_dir @ nominal, -1, 1))))
                d.update(pose=s.data["name"], nominal=nominal.tolist(), cycle=s.data["cycle"], tilt_error_deg=err)
                if "released" in s.data:
                    d["released"] = s.data["released"]
            else:
                d["pose"] = "boot"
            out.append(d)
        return out

    def moves(self, until=math.inf):
        return [(s.t0, s.t1) for s in self.segments if s.kind == "move" and s.t0 < until]

    def tumbles(self, until=math.inf):
        return [(s.t0, min(s.t1, until)) for s in self.segments if s.kind == "tumble" and s.t0 < until]

    def first_cycle_end(self):
        """End of the first tumble (blind mode: known from the start)."""
        ends = [s.t1 for s in self.segments if s.kind == "tumble"]
        return ends[0] if ends else math.inf


# ---- sensors -------------------------------------------------------------------------------
class SensorModel:
    """White noise per axis from a datasheet, gyro bias with random-walk drift."""

    def __init__(self, imu="icm42688p", mag="ist8310", seed=1, gyro_bias_max=0.05, gyro_drift=1e-4,
                 noise_bw_hz=None):
        self.imu = IMU_SPECS[imu]
        self.mag = MAG_SPECS[mag]
        self.imu_key, self.mag_key = imu, mag
        ss = np.random.SeedSequence([int(seed), 0x53454E])
        s_bias, s_noise, s_time = ss.spawn(3)
        br = np.random.default_rng(s_bias)
        self.bias0 = br.uniform(-gyro_bias_max, gyro_bias_max, 3)
        self.bias = self.bias0.copy()
        self.drift = float(gyro_drift)
        self.noise_bw_hz = noise_bw_hz
        self._brng = br
        self._t_bias = None
        self.rng = np.random.default_rng(s_noise)
        self.trng = np.random.default_rng(s_time)

    def bandwidth(self, rate_hz):
        return self.noise_bw_hz if self.noise_bw_hz else rate_hz / 2.0

    def sigmas(self, rate_hz):
        bw = self.bandwidth(rate_hz)
        return self.imu.accel_sigma(bw), self.imu.gyro_sigma(bw), self.mag.sigma_gauss()

    def gyro_bias(self, t):
        """The bias at time t (call with non-decreasing t): a random walk from bias0."""
        if self._t_bias is None:
            self._t_bias = t
        elif t > self._t_bias:
            self.bias = self.bias + self._brng.normal(0, self.drift * math.sqrt(t - self._t_bias), 3)
            self._t_bias = t
        return self.bias

    def gyro_bias_track(self, t):
        """The bias at each of the sorted times t, as one random walk from bias0."""
        t = np.asarray(t, float)
        dt = np.diff(t, prepend=t[0])
        steps = self._brng.normal(0, 1, (len(t), 3)) * (self.drift * np.sqrt(np.maximum(dt, 0)))[:, None]
        steps[0] = 0
        return self.bias0 + np.cumsum(steps, axis=0)


# ---- offline sessions ----------------------------------------------------------------------
@dataclass
class Recording:
    t: np.ndarray        # reported times (jittered, with drops), s
    accel: np.ndarray    # raw m/s² (calibration errors applied)
    gyro: np.ndarray     # raw rad/s (bias, drift, noise)
    mag: np.ndarray      # raw gauss (calibration errors applied)
    t_true: np.ndarray   # when each kept sample was taken
    truth: dict
    bias: np.ndarray     # gyro bias at each kept sample
    omega: np.ndarray    # true body rate
    f: np.ndarray        # true specific force (body)
    m: np.ndarray        # true field (body, gauss)
    C: np.ndarray        # true attitude (world -> body)


def generate(seed=1, duration=None, rate_hz=200.0, *, imu="icm42688p", mag="ist8310", config=None,
             support="hand", hold_s=None, hold_range=(1.5, 5.0), tumble_s=100.0, vibration=0.0,
             jitter_s=2e-4, drop_rate=0.002, gyro_bias_max=0.05, gyro_drift=1e-4, noise=True,
             noise_bw_hz=None, accel_M=None, accel_b=None, mag_M=None, mag_b=None,
             field_ned=DEFAULT_FIELD_NED_G, gravity=G0, follow=None, chunk=20000):
    """An offline session: raw = M⁻¹ (true) - b, as calibrated = M (raw + b) undoes it.

    duration None: to the end of the first tumble (+0.5 s).
    """
    cfg = config or HandConfig(support=support, hold_s=hold_s, hold_range=tuple(hold_range),
                               tumble_s=tumble_s, vibration=vibration)
    motion = HandMotion(seed, cfg, follow=follow)
    sens = SensorModel(imu, mag, seed, gyro_bias_max, gyro_drift if noise else 0.0, noise_bw_hz)
    if duration is None:
        if follow is not None:
            raise ValueError("follow mode needs a duration")
        duration = motion.first_cycle_end() + 0.5
    if follow is not None:  # the schedule grows as time goes: evaluate in small steps
        chunk = max(1, int(rate_hz * cfg.follow_check_s))
    n = int(round(duration * rate_hz))
    t_true = np.arange(n) / rate_hz
    aM = np.eye(3) if accel_M is None else np.asarray(accel_M, float)
    ab = np.zeros(3) if accel_b is None else np.asarray(accel_b, float)
    mM = np.eye(3) if mag_M is None else np.asarray(mag_M, float)
    mb = np.zeros(3) if mag_b is None else np.asarray(mag_b, float)
    field_w = np.asarray(field_ned, float)
    gv = np.array([0.0, 0.0, gravity])
    f = np.empty((n, 3))
    om = np.empty((n, 3))
    mt = np.empty((n, 3))
    Cs = np.empty((n, 3, 3))
    for i in range(0, n, chunk):
        C, w, a = motion.state(t_true[i:i + chunk])
        Cs[i:i + chunk] = C
        f[i:i + chunk] = (C @ (a - gv)[..., None])[..., 0]
        om[i:i + chunk] = w
        mt[i:i + chunk] = C @ field_w
    bias = sens.gyro_bias_track(t_true)
    sa, sg, sm = sens.sigmas(rate_hz)
    k = 1.0 if noise else 0.0
    acc = np.linalg.solve(aM, f.T).T - ab + k * sens.rng.normal(size=(n, 3)) * sa
    gyr = om + bias + k * sens.rng.normal(size=(n, 3)) * sg
    mg = np.linalg.solve(mM, mt.T).T - mb + k * sens.rng.normal(size=(n, 3)) * sm
    # dropped samples: bursts of 1-5, about drop_rate of all samples
    keep = np.ones(n, bool)
    if drop_rate > 0:
        free = 1  # the first sample is kept; bursts do not run into each other
        for s0 in np.nonzero(sens.trng.uniform(size=n) < drop_rate / 3.0)[0]:
            length = int(sens.trng.integers(1, 6))
            if s0 >= free:
                keep[s0:s0 + length] = False
                free = s0 + length + 1
    t_rep = t_true.copy()
    if jitter_s > 0:
        lim = 0.4 / rate_hz
        t_rep = t_true + np.clip(sens.trng.normal(0, jitter_s, n), -lim, lim)
        t_rep[0] = max(t_rep[0], 0.0)
    truth = {
        "generator": "tests/live/hand_motion.py",
        "seed": int(seed), "rate_hz": float(rate_hz), "duration_s": float(duration),
        "accel": {"M": aM.tolist(), "b": ab.tolist()},
        "mag": {"M": mM.tolist(), "b": mb.tolist()},
        "field_gauss": float(np.linalg.norm(field_w)), "field_ned_gauss": field_w.tolist(),
        "gravity": float(gravity),
        "holds": motion.holds(until=duration),
        "moves": [list(m) for m in motion.moves(until=duration)],
        "tumbles": [list(x) for x in motion.tumbles(until=duration)],
        "support": cfg.support,
        "imu": {"model": sens.imu.name, "accel_sigma": sa.tolist(), "gyro_sigma": sg.tolist(),
                "noise_bandwidth_hz": sens.bandwidth(rate_hz), "source": sens.imu.source},
        "magnetometer": {"model": sens.mag.name, "sigma_gauss": sm.tolist(), "source": sens.mag.source,
                         "verified": sens.mag.verified},
        "gyro_bias": {"initial": sens.bias0.tolist(), "final": bias[-1].tolist(),
                      "drift_rad_s_per_rt_s": sens.drift},
        "tremor_rms_deg": motion.tremor_rms_deg.tolist(),
        "vibration": ({"amp_m_s2": motion.vibration.amp, "rotor_hz": motion.vibration.rotor_hz}
                      if cfg.vibration > 0 else None),
        "timestamps": {"jitter_s": float(jitter_s), "drop_rate": float(drop_rate),
                       "dropped": int((~keep).sum())},
        "noise": bool(noise),
    }
    return Recording(t_rep[keep], acc[keep], gyr[keep], mg[keep], t_true[keep], truth, bias[keep],
                     om[keep], f[keep], mt[keep], Cs[keep])


def write_csv(path, rec: Recording):
    data = np.column_stack([rec.t, rec.accel, rec.gyro, rec.mag])
    with open(path, "w") as fh:
        fh.write("t,ax,ay,az,gx,gy,gz,mx,my,mz\n")
        np.savetxt(fh, data, fmt=["%.6f"] + ["%.9g"] * 9, delimiter=",")


def write_truth(path, rec: Recording, extra=None):
    truth = dict(rec.truth)
    if extra:
        truth.update(extra)
    with open(path, "w") as fh:
        json.dump(truth, fh, indent=1)


def truth_path_for(csv_path):
    return (csv_path[:-4] if csv_path.endswith(".csv") else csv_path) + ".truth.json"


def add_session_options(ap, csv_required=False):
    """The options shared by this CLI and fake_board.py --csv."""
    ap.add_argument("--csv", required=csv_required, help="write an imucal CSV session here")
    ap.add_argument("--csv-truth", help="its truth JSON (default: the CSV's name with .truth.json)")
    ap.add_argument("--duration", type=float, help="seconds (default: to the end of the first tumble)")
    ap.add_argument("--rate", type=float, default=200.0, help="CSV sample rate, Hz (50-1000)")
    ap.add_argument("--jitter-us", type=float, default=200.0, help="timestamp jitter, µs RMS")
    ap.add_argument("--drop-rate", type=float, default=0.002, help="fraction of samples lost (in bursts)")
    ap.add_argument("--no-noise", action="store_true", help="noise and bias drift off (exact truth)")


def add_hand_options(ap):
    ap.add_argument("--imu", choices=sorted(IMU_SPECS), help="accel/gyro noise from this datasheet")
    ap.add_argument("--mag", choices=sorted(MAG_SPECS), help="magnetometer noise from this datasheet")
    ap.add_argument("--support", choices=["hand", "table"], default="hand",
                    help="holds held by hand (tremor, sway) or resting on a table")
    ap.add_argument("--hold-s", type=float, help="every hold this long (default: drawn in --hold-range)")
    ap.add_argument("--hold-range", default="1.5,5", help="holds drawn per pose in LO,HI seconds")
    ap.add_argument("--tumble-s", type=float, default=100.0, help="length of the tumble after the poses")
    ap.add_argument("--vibration", type=float, nargs="?", const=2.0, default=0.0,
                    help="motor-like vibration, m/s² per axis (bare flag: 2)")
    ap.add_argument("--gyro-bias", type=float, default=0.05, help="gyro turn-on bias up to ± this, rad/s")
    ap.add_argument("--gyro-drift", type=float, default=1e-4, help="gyro bias random walk, rad/s/√s")
    ap.add_argument("--noise-bw", type=float, help="noise bandwidth, Hz (default: half the sample rate)")


def parse_range(text):
    lo, hi = (float(x) for x in text.split(","))
    if not 0 < lo <= hi:
        raise argparse.ArgumentTypeError(f"bad range {text!r}")
    return lo, hi


def hand_config_from_args(a):
    return HandConfig(support=a.support, hold_s=a.hold_s, hold_range=parse_range(a.hold_range),
                      tumble_s=a.tumble_s, vibration=a.vibration)


def session_from_args(a, **errors):
    return generate(a.seed, a.duration, a.rate, imu=a.imu or "icm42688p", mag=a.mag or "ist8310",
                    config=hand_config_from_args(a), jitter_s=a.jitter_us * 1e-6, drop_rate=a.drop_rate,
                    gyro_bias_max=a.gyro_bias, gyro_drift=a.gyro_drift, noise=not a.no_noise,
                    noise_bw_hz=a.noise_bw, **errors)


def main(argv=None):
    ap = argparse.ArgumentParser(description="Write an imucal CSV of a person's calibration session and its truth.")
    add_session_options(ap, csv_required=True)
    add_hand_options(ap)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--errors", help="JSON with accel/mag M and b (as a truth file) to apply; default none")
    ap.add_argument("--field-ned", default=",".join(map(str, DEFAULT_FIELD_NED_G)), help="gauss, N,E,D")
    ap.add_argument("--gravity", type=float, default=G0)
    a = ap.parse_args(argv)
    errors = {}
    if a.errors:
        e = json.load(open(a.errors))
        errors = dict(accel_M=e["accel"]["M"], accel_b=e["accel"]["b"], mag_M=e["mag"]["M"], mag_b=e["mag"]["b"])
    rec = session_from_args(a, field_ned=[float(x) for x in a.field_ned.split(",")], gravity=a.gravity, **errors)
    write_csv(a.csv, rec)
    write_truth(a.csv_truth or truth_path_for(a.csv), rec)
    h = [x for x in rec.truth["holds"] if x["kind"] == "pose"]
    print(f"{a.csv}: {len(rec.t)} samples, {len(h)} poses held, {rec.truth['timestamps']['dropped']} dropped",
          file=sys.stderr)


if __name__ == "__main__":
    main()
