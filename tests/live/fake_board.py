#!/usr/bin/env python3
"""A simulated Pixhawk on a pseudo-terminal, written with pymavlink (an implementation of
MAVLink independent of imucal's). It behaves like PX4 or ArduPilot as docs/live.md
describes them: what each streams and whether it is calibrated, how streams are requested, the
parameter protocol with each firmware's value encoding, and it moves through the course's ten
still poses and then a tumble, with known accelerometer and magnetometer errors.

  fake_board.py --link DIR/board --firmware px4|ardupilot [--mavlink1] [--speed 5]
                [--faults garbage,drop,badcrc,reopen,reboot] --truth truth.json --state state.json
                [--motion hand|legacy] [--support hand|table] [--hold-s S | --hold-range LO,HI]
                [--imu icm42688p|bmi088|icm20602] [--mag ist8310|rm3100|lis3mdl] [--vibration [M/S2]]
                [--blind | --follow-file PATH]
  fake_board.py --csv session.csv [--seed N] [--duration S] [--rate HZ] [motion options]

`--link` becomes a symlink to the pty's slave side (re-pointed when the fault `reopen` makes a
new pty). On SIGTERM the final parameter values go to `--state` (JSON).

Motion (`--motion`, default `hand`, or the environment's FAKE_BOARD_MOTION): `hand` is a person
(tests/live/hand_motion.py: minimum-jerk moves of 0.8-2.5 s with a few cm of translation, holds
drawn in 1.5-5 s, tremor and sway when held by hand or still on a table, datasheet noise, a drifting
gyro bias of up to 0.05 rad/s, timestamp jitter and lost samples, then a tumble); `legacy` is the
old profile (5 s holds, 1.5 s constant-rate turns with abrupt starts, fixed noise, no gyro bias).
`--follow-file PATH`: hold each pose until the number of non-empty lines of PATH (the points the
session has taken, written by the harness) grows, instead of the blind fixed holds.
`--csv` writes an offline session instead (imucal CSV: t s, accel m/s² and mag gauss raw with the
board's errors, gyro rad/s raw with its bias) and its truth JSON with the exact hold spans.
"""
import argparse
import json
import math
import os
import random
import select
import signal
import struct
import sys
import time

import numpy as np
from pymavlink.dialects.v10 import common as mav1
from pymavlink.dialects.v20 import common as mav2

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "python"))
sys.path.insert(0, HERE)
from geo_truth import field_ned_nT, normal_gravity  # noqa: E402
import hand_motion  # noqa: E402

G0 = 9.80665  # both firmwares convert m/s^2 to mG with standard gravity

# Where the board "is": PX4 SITL's default home (Zurich).
LAT, LON, ALT_M = 47.397742, 8.545594, 488.0

# The errors imucal must find (course model calibrated = M (raw + b)).
ACCEL_S = np.array([0.012, -0.013, 0.021])          # diag_k: M = diag(1 + s)
ACCEL_B = np.array([0.15, -0.23, 0.31])             # m/s^2
MAG_E = np.array([[0.09, 0.03, -0.02], [0.03, -0.04, 0.04], [-0.02, 0.04, 0.03]])  # ellipsoid: M = I + E
MAG_B = np.array([-0.12, 0.05, 0.20])               # gauss
ACC_NOISE, GYRO_NOISE, MAG_NOISE = 0.03, 0.003, 0.002

S = math.sqrt(0.5)
COURSE = [(0, 0, -1), (0, 0, 1), (0, 1, 0), (0, -1, 0), (-1, 0, 0), (1, 0, 0),
          (0, S, -S), (0, -S, -S), (-S, 0, -S), (S, 0, -S)]


def rot_between(a, b):
    """Smallest rotation taking unit vector a to unit vector b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    v, c = np.cross(a, b), float(np.dot(a, b))
    if c < -0.999999:
        return np.diag([1.0, -1.0, -1.0])  # 180 deg about x
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def log_rot(R):
    ang = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2)))
    if ang < 1e-9:
        return np.zeros(3)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * math.sin(ang))
    return w * ang


def exp_rot(w):
    ang = float(np.linalg.norm(w))
    if ang < 1e-12:
        return np.eye(3)
    k = w / ang
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K


class Motion:
    """Attitude C(t) (world NED -> body) and body rate: boot, ten holds, then a tumble."""

    def __init__(self, hold_s=5.0, move_s=1.5, tumble_s=110.0):
        self.segments = []  # (t0, t1, kind, data)
        t = 0.0
        prev = rot_between((0, 0, -1), COURSE[0])
        self.segments.append((t, t + 3.0, "hold", prev))
        t += 3.0
        for k, u in enumerate(COURSE):
            C = rot_between((0, 0, -1), u) @ rot_z(0.7 * k)
            self.segments.append((t, t + move_s, "move", (prev, C)))
            t += move_s
            self.segments.append((t, t + hold_s, "hold", C))
            t += hold_s
            prev = C
        self.tumble_start = t
        self.segments.append((t, t + tumble_s, "tumble", prev))
        t += tumble_s
        self.end = t

    def at(self, t):
        t = t % self.end
        for t0, t1, kind, d in self.segments:
            if t0 <= t < t1:
                if kind == "hold":
                    return d, np.zeros(3)
                if kind == "move":
                    w = log_rot(d[1] @ d[0].T)
                    f = (t - t0) / (t1 - t0)
                    return exp_rot(w * f) @ d[0], w / (t1 - t0)
                u = t - t0  # tumble: three incommensurate rotations sweep every direction
                C = rot_x(0.61 * u) @ rot_y(0.37 * u + 0.3 * math.sin(0.11 * u)) @ rot_z(0.23 * u) @ d
                return C, np.array([0.61, 0.37, 0.23])
        return self.segments[0][3], np.zeros(3)


class FollowFile:
    """Follow mode's view of the session: the number of non-empty lines of a file (0 while absent),
    re-read only when its size or mtime changes."""

    def __init__(self, path):
        self.path = path
        self.key = None
        self.count = 0

    def __call__(self, _t=None):
        try:
            st = os.stat(self.path)
        except OSError:
            self.key, self.count = None, 0
            return 0
        key = (st.st_size, st.st_mtime_ns)
        if key != self.key:
            try:
                with open(self.path, errors="replace") as f:
                    self.count = sum(1 for line in f if line.strip())
                self.key = key
            except OSError:
                pass
        return self.count


def field_and_gravity():
    year = time.gmtime().tm_year + (time.gmtime().tm_yday - 0.5) / 365.25
    return np.array(field_ned_nT(LAT, LON, ALT_M, year)) * 1e-5, normal_gravity(LAT, ALT_M)


def hand_from_args(a):
    """The person and the sensors of `--motion hand` (None, None for legacy)."""
    if a.motion != "hand":
        return None, None
    cfg = hand_motion.hand_config_from_args(a)
    follow = FollowFile(a.follow_file) if a.follow_file else None
    motion = hand_motion.HandMotion(a.seed, cfg, follow=follow)
    sensors = hand_motion.SensorModel(a.imu or "icm42688p", a.mag or "ist8310", a.seed, a.gyro_bias,
                                      a.gyro_drift, a.noise_bw)
    return motion, sensors


class Board:
    def __init__(self, a):
        self.a = a
        self.px4 = a.firmware == "px4"
        self.rng = np.random.default_rng(a.seed)
        self.pyrng = random.Random(a.seed)
        self.dialect = mav1 if a.mavlink1 else mav2
        self.mav = self.dialect.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.faults = set(f for f in a.faults.split(",") if f)
        self.hand, self.sensors = hand_from_args(a)
        self.motion = self.hand or Motion(hold_s=a.hold_s or 5.0)
        # legacy noise unless a datasheet is named
        imu = hand_motion.IMU_SPECS[a.imu or "icm42688p"] if (self.hand or a.imu) else None
        mag = hand_motion.MAG_SPECS[a.mag or "ist8310"] if (self.hand or a.mag) else None
        self.imu_spec, self.mag_spec = imu, mag
        self.vibration = (hand_motion.Vibration(a.vibration, np.random.default_rng([a.seed, 7]))
                          if a.vibration and not self.hand else None)  # the hand model has its own
        self.jitter_s = a.jitter_us * 1e-6 if self.hand else 0.0
        self.drop_rate = a.drop_rate if self.hand else 0.0
        self.drop_left = 0
        self.field_world_G, self.g = field_and_gravity()
        self.params = self.initial_params()
        self.nan_reported = set()  # names the vehicle reports as NaN (fault --nan-param), whatever it holds
        self.intervals = {}  # msgid -> interval s (sim time); defaults per firmware
        self.reset_streams()
        self.heard_gcs = False
        self.t_sim0 = None
        self.boot_offset = 0.0
        self.rebooted = False
        self.reopened = False
        self.silent_until = 0.0
        self.next_send = {}
        self.sent = 0
        self.started = False
        self.sets_taken, self.sets_ignored_from = 0, None

    # ---- parameters -------------------------------------------------------------------
    def initial_params(self):
        p = {}
        if self.px4:
            old = {"XOFF": 0.05, "YOFF": -0.02, "ZOFF": 0.08, "XSCALE": 1.005, "YSCALE": 0.997, "ZSCALE": 1.002}
            for k, v in old.items():
                p["CAL_ACC0_" + k] = (v, 9)
            p["CAL_ACC0_ID"] = (2818058, 6)
            p["CAL_ACC0_PRIO"] = (50, 6)
            p["CAL_ACC0_ROT"] = (-1, 6)
            for k in ["XOFF", "YOFF", "ZOFF", "XODIAG", "YODIAG", "ZODIAG", "XCOMP", "YCOMP", "ZCOMP"]:
                p["CAL_MAG0_" + k] = (0.0, 9)
            for k in ["XSCALE", "YSCALE", "ZSCALE"]:
                p["CAL_MAG0_" + k] = (1.0, 9)
            p["CAL_MAG0_ID"] = (396809, 6)
            p["CAL_MAG0_ROT"] = (-1, 6)
            p["CAL_MAG_COMP_TYP"] = (0, 6)
            for k in ["XOFF", "YOFF", "ZOFF"]:  # the gyro streams uncorrected: offsets 0
                p["CAL_GYRO0_" + k] = (0.0, 9)
            p["CAL_GYRO0_ID"] = (2818058, 6)
            p["SENS_BOARD_ROT"] = (0, 6)
            for k in ["X", "Y", "Z"]:
                p[f"SENS_BOARD_{k}_OFF"] = (0.0, 9)
            p["TC_A_ENABLE"] = (1 if self.a.thermal else 0, 6)
            p["SYS_AUTOSTART"] = (4001, 6)
        else:
            for k, v in zip("XYZ", [0.04, -0.03, 0.06]):
                p["INS_ACCOFFS_" + k] = (v, 9)
            for k, v in zip("XYZ", [1.003, 0.998, 1.001]):
                p["INS_ACCSCAL_" + k] = (v, 9)
            for k, v in zip("XYZ", [30.0, -12.0, 25.0]):
                p["COMPASS_OFS_" + k] = (v, 9)
            for k, v in zip("XYZ", [1.01, 0.99, 1.0]):
                p["COMPASS_DIA_" + k] = (v, 9)
            for k, v in zip("XYZ", [0.005, -0.004, 0.002]):
                p["COMPASS_ODI_" + k] = (v, 9)
            p["COMPASS_SCALE"] = (1.0, 9)
            p["COMPASS_MOTCT"] = (0, 2)
            p["COMPASS_EXTERNAL"] = (0, 2)
            p["COMPASS_ORIENT"] = (0, 2)
            p["AHRS_ORIENTATION"] = (0, 2)
            p["INS_TCAL1_ENABLE"] = (1 if self.a.thermal else 0, 2)
            p["COMPASS_DEV_ID"] = (97539, 6)
            p["INS_ACC_ID"] = (2753028, 6)
            p["INS_GYR_ID"] = (2752772, 6)
            for k in "XYZ":  # the gyro streams uncorrected: offsets 0
                p["INS_GYROFFS_" + k] = (0.0, 9)
            p["FRAME_CLASS"] = (1, 2)
        for i in range(40):  # filler, so that the list takes a while and loses some frames
            p[f"ZZ_FILL_{i:02d}"] = (float(i), 9)
        return p

    def wire_value(self, name):
        v, t = self.params[name]
        if t == 9 or not self.px4:
            return float(v)
        return struct.unpack("<f", struct.pack("<i", int(v)))[0]  # PX4: bytewise

    def param_msg(self, name, index):
        names = sorted(self.params)
        idx = names.index(name) if index is None else index
        value = float("nan") if name in self.nan_reported else self.wire_value(name)
        return self.mav.param_value_encode(name.encode(), value, self.params[name][1], len(names), idx)

    def p(self, name):
        return self.params[name][0]

    # ---- the firmware's own correction of the streamed data --------------------------------
    def firmware_accel(self, raw):
        if self.px4:
            off = np.array([self.p("CAL_ACC0_XOFF"), self.p("CAL_ACC0_YOFF"), self.p("CAL_ACC0_ZOFF")])
            sc = np.array([self.p("CAL_ACC0_XSCALE"), self.p("CAL_ACC0_YSCALE"), self.p("CAL_ACC0_ZSCALE")])
            return (raw - off) * sc
        off = np.array([self.p("INS_ACCOFFS_" + k) for k in "XYZ"])
        sc = np.array([self.p("INS_ACCSCAL_" + k) for k in "XYZ"])
        return (raw - off) * sc

    def firmware_mag_mG(self, raw_G):
        if self.px4:
            return raw_G * 1000.0  # SCALED_IMU: the driver's raw field
        m = raw_G * 1000.0 + np.array([self.p("COMPASS_OFS_" + k) for k in "XYZ"])
        m = m * (self.p("COMPASS_SCALE") or 1.0)
        d = [self.p("COMPASS_DIA_" + k) for k in "XYZ"]
        o = [self.p("COMPASS_ODI_" + k) for k in "XYZ"]
        D = np.array([[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]])
        return D @ m

    # ---- streams ----------------------------------------------------------------------
    def reset_streams(self):
        # PX4 >= 1.15 on USB (onboard mode): HIGHRES_IMU 50 Hz, GPS, no SCALED_IMU.
        # ArduPilot Copter: nothing but HEARTBEAT until asked.
        self.intervals = {105: 0.02, 24: 0.2} if self.px4 else {}

    def noise_sigmas(self, rate_hz):
        """Per-axis white noise of accel (m/s²), gyro (rad/s), mag (gauss) at this stream's rate."""
        bw = self.a.noise_bw or rate_hz / 2
        sa = self.imu_spec.accel_sigma(bw) if self.imu_spec else np.full(3, ACC_NOISE)
        sg = self.imu_spec.gyro_sigma(bw) if self.imu_spec else np.full(3, GYRO_NOISE)
        sm = self.mag_spec.sigma_gauss() if self.mag_spec else np.full(3, MAG_NOISE)
        return sa, sg, sm

    def truth_sample(self, t, rate_hz=50.0):
        sa, sg, sm = self.noise_sigmas(rate_hz)
        if self.hand:
            C, w, a_lin = self.hand.state(t)
            f = C @ (a_lin - np.array([0.0, 0.0, self.g]))  # the hand's acceleration is in it
            w = w + self.sensors.gyro_bias(t)
        else:
            C, w = self.motion.at(t)
            f = C @ np.array([0.0, 0.0, -self.g])
            if self.vibration:
                av, _, dvd = self.vibration.eval(np.array([t]))
                f, w = f + av[0], w + dvd[0]
        m_true = C @ self.field_world_G
        acc_raw = f / (1 + ACCEL_S) - ACCEL_B + self.rng.normal(0, 1, 3) * sa
        mag_raw = np.linalg.solve(np.eye(3) + MAG_E, m_true) - MAG_B + self.rng.normal(0, 1, 3) * sm
        gyro = w + self.rng.normal(0, 1, 3) * sg
        return acc_raw, gyro, mag_raw

    def sample_lost(self):
        """The driver misses a sample now and then (bursts of 1-5): no frame, no sequence gap."""
        if self.drop_left > 0:
            self.drop_left -= 1
            return True
        if self.drop_rate and self.pyrng.random() < self.drop_rate / 3.0:
            self.drop_left = self.pyrng.randrange(0, 5)
            return True
        return False

    def imu_message(self, msgid, t_sample):
        """The IMU message of the sample taken at sim time t_sample (the board samples on its own
        clock; a busy link delivers late, but the timestamps stay regular)."""
        rate = 1.0 / self.intervals.get(msgid, 0.02)
        t_boot = t_sample - self.boot_offset
        acc_raw, gyro, mag_raw = self.truth_sample(t_sample, rate)
        if self.jitter_s:
            t_boot = max(0.0, t_boot + max(-0.4 / rate, min(0.4 / rate, self.pyrng.gauss(0, self.jitter_s))))
        acc = self.firmware_accel(acc_raw)
        trunc = lambda x: max(-32768, min(32767, int(x)))  # C cast: toward zero, like both firmwares
        a = [trunc(v * 1000.0 / G0) for v in acc]
        g = [trunc(v * 1000.0) for v in gyro]
        m = [trunc(v) for v in self.firmware_mag_mG(mag_raw)]
        if msgid == 26:
            return self.mav.scaled_imu_encode(int(t_boot * 1000), *a, *g, *m)
        if msgid == 27:
            return self.mav.raw_imu_encode(int(t_boot * 1e6), *a, *g, *m)
        # HIGHRES_IMU: calibrated floats (PX4 also removes the EKF bias; none here)
        mb = mag_raw  # PX4 calibrates the mag here too; identity CAL_MAG0 in this board
        return self.mav.highres_imu_encode(int(t_boot * 1e6), *acc, *gyro, *mb, 1013.0, 0.0, 480.0, 25.0, 0x1FF)

    # ---- I/O --------------------------------------------------------------------------
    def open_link(self):
        if self.a.udp:
            # Like SITL: the vehicle sends to a ground station listening on 127.0.0.1:PORT.
            import socket
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.setblocking(False)
            self.peer = ("127.0.0.1", self.a.udp)
            self.master = self.sock.fileno()
            with open(self.a.link, "w") as f:
                f.write(f"udp:{self.a.udp}\n")
            return
        self.open_pty()

    def open_pty(self):
        master, slave = os.openpty()
        os.set_blocking(master, False)
        name = os.ttyname(slave)
        os.close(slave)  # the far side opens it by name
        tmp = self.a.link + ".tmp"
        if os.path.lexists(tmp):
            os.unlink(tmp)
        os.symlink(name, tmp)
        os.replace(tmp, self.a.link)
        self.master = master

    def write(self, buf):
        if "badcrc" in self.faults and self.pyrng.random() < 0.02 and len(buf) > 12:
            buf = bytearray(buf)
            buf[len(buf) // 2] ^= 0x55
            buf = bytes(buf)
        try:
            if self.a.udp:
                self.sock.sendto(buf, self.peer)
            else:
                os.write(self.master, buf)
        except (BlockingIOError, OSError):
            pass  # nobody reading: USB drops too

    def send(self, msg):
        if "drop" in self.faults and self.pyrng.random() < 0.03:
            self.mav.seq = (self.mav.seq + 1) % 256
            return
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.write(buf)
        self.sent += 1

    def sim_time(self):
        return (time.monotonic() - self.t_sim0) * self.a.speed

    def handle(self, m):
        t = m.get_type()
        if t == "HEARTBEAT":
            if not self.started:
                # The motion starts when the ground station is there, so that no pose is missed.
                self.started = True
                self.t_sim0 = time.monotonic()
            self.heard_gcs = True
        elif t == "COMMAND_LONG":
            if m.command == 511:
                msgid, iv = int(m.param1), m.param2
                if iv < 0:
                    self.intervals.pop(msgid, None)
                elif iv > 0:
                    self.intervals[msgid] = max(iv * 1e-6, 0.004)
                self.send(self.mav.command_ack_encode(511, 0))
            elif m.command == 512 and int(m.param1) == 148:
                caps = 8192 | (16 if self.px4 else 131072) | 2
                ver = (1 << 24) | (15 << 16) | (2 << 8) | 255 if self.px4 else (4 << 24) | (5 << 16) | (7 << 8) | 255
                self.send(self.mav.autopilot_version_encode(caps, ver, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x32, 0))
                self.send(self.mav.command_ack_encode(512, 0))
            else:
                self.send(self.mav.command_ack_encode(m.command, 3))
        elif t == "REQUEST_DATA_STREAM" and not self.px4:
            if m.req_stream_id in (0, 1) and m.start_stop:
                self.intervals[27] = 1.0 / max(1, m.req_message_rate)
            if m.req_stream_id in (0, 2) and m.start_stop:
                self.intervals[24] = 1.0 / max(1, m.req_message_rate)
        elif t == "PARAM_REQUEST_LIST":
            self.list_queue = sorted(self.params)
            self.list_index = 0
        elif t == "PARAM_REQUEST_READ":
            names = sorted(self.params)
            pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
            if m.param_index >= 0 and m.param_index < len(names):
                self.send(self.param_msg(names[m.param_index], m.param_index))
            elif pid in self.params:
                self.send(self.param_msg(pid, None))
        elif t == "PARAM_SET":
            pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
            if pid not in self.params or self.ignoring_sets():
                return  # both firmwares stay silent for an unknown name
            old_v, ptype = self.params[pid]
            if self.px4 and m.param_type != ptype:
                return  # PX4 rejects a type mismatch without a reply
            if ptype == 9:
                v = struct.unpack("<f", struct.pack("<f", m.param_value))[0]
            elif self.px4:
                v = struct.unpack("<i", struct.pack("<f", m.param_value))[0]
            else:
                v = int(round(m.param_value))
            self.params[pid] = (v, ptype)
            self.sets_taken += 1
            # PX4 echoes with the real index, ArduPilot with -1 (65535)
            self.send(self.param_msg(pid, None if self.px4 else 65535))

    def ignoring_sets(self):
        """Fault --ignore-sets-after N: after N sets the link drops PARAM_SET for --ignore-sets-s."""
        n = self.a.ignore_sets_after
        if not n or self.sets_taken < n:
            return False
        if self.sets_ignored_from is None:
            self.sets_ignored_from = time.monotonic()
        return time.monotonic() - self.sets_ignored_from < self.a.ignore_sets_s

    def run(self):
        self.open_link()
        self.t_sim0 = time.monotonic()
        self.list_queue, self.list_index = [], 0
        last_hb = -1.0
        last_garbage = time.monotonic()
        while not STOP:
            now = time.monotonic()
            st = self.sim_time()
            # Faults that change the link itself.
            if "reopen" in self.faults and not self.reopened and st > self.motion.tumble_start + 30:
                self.reopened = True
                os.close(self.master)
                time.sleep(1.5)
                self.open_pty()
                continue
            if "reboot" in self.faults and not self.rebooted and st > 25:
                self.rebooted = True
                self.silent_until = now + 4.0
                self.boot_offset = st + 4.0 * self.a.speed
                self.reset_streams()
                self.heard_gcs = False
            r, _, _ = select.select([self.master], [], [], 0.002)
            if r:
                try:
                    data = self.sock.recv(4096) if self.a.udp else os.read(self.master, 4096)
                except OSError:
                    data = b""
                if now >= self.silent_until:
                    for m in self.mav.parse_buffer(data) or []:
                        if m.get_type() != "BAD_DATA":
                            self.handle(m)
            if now < self.silent_until:
                continue
            if self.a.wait_heartbeat and not self.heard_gcs:
                continue  # PX4 <= 1.14 stays silent on USB until it hears a heartbeat
            t_boot = st - self.boot_offset
            if now - last_hb >= 1.0 / self.a.speed:
                last_hb = now
                self.send(self.mav.heartbeat_encode(2, 12 if self.px4 else 3, 0x81, 0, 3))
            for _ in range(3):  # the parameter list, a few per tick
                if self.list_index < len(self.list_queue):
                    name = self.list_queue[self.list_index]
                    self.send(self.param_msg(name, self.list_index))
                    self.list_index += 1
                    if self.list_index == len(self.list_queue) and self.a.nan_param:
                        # Fault: an unasked PARAM_VALUE = NaN after the list; from then on the
                        # vehicle holds NaN (a re-read after lost frames says so too).
                        self.send(self.mav.param_value_encode(self.a.nan_param.encode(), float("nan"), 9,
                                                              len(self.list_queue), 65535))
                        self.nan_reported.add(self.a.nan_param)
                    if self.list_index == len(self.list_queue) and self.px4:
                        self.send(self.mav.param_value_encode(b"_HASH_CHECK", 0.0, 6, len(self.list_queue), 65535))
            for msgid, iv in list(self.intervals.items()):
                nxt = self.next_send.get(msgid, 0.0)
                if st < nxt:
                    continue
                if msgid in (26, 27, 105):
                    if (msgid == 27) == self.px4 and msgid != 105:
                        self.next_send[msgid] = max(nxt + iv, st - iv)
                        continue  # PX4 has no RAW_IMU stream; ArduPilot's SCALED_IMU is not used here
                    # Every sample due since the last pass, each at its own time: a busy host
                    # delays them, as a USB buffer does (more than 0.5 s of wall time behind: the
                    # rest is lost, as on a saturated link).
                    if st - nxt > 0.5 * self.a.speed:
                        nxt = st - iv
                    while nxt <= st:
                        if not self.sample_lost():
                            self.send(self.imu_message(msgid, nxt))
                        nxt += iv
                    self.next_send[msgid] = nxt
                    continue
                self.next_send[msgid] = max(nxt + iv, st - iv)
                if msgid == 24:
                    self.send(self.mav.gps_raw_int_encode(int(t_boot * 1e6), 3, int(LAT * 1e7), int(LON * 1e7),
                                                          int(ALT_M * 1000), 80, 120, 0, 0, 12))
            if "garbage" in self.faults and now - last_garbage > 0.3:
                last_garbage = now
                self.write(bytes(self.pyrng.randrange(256) for _ in range(self.pyrng.randrange(20, 120))))
        if self.a.state:
            with open(self.a.state, "w") as f:
                json.dump({k: v[0] for k, v in self.params.items()}, f)


STOP = False


def on_term(*_):
    global STOP
    STOP = True


def truth():
    return {"accel": {"model": "diag_k", "M": np.diag(1 + ACCEL_S).tolist(), "b": ACCEL_B.tolist()},
            "mag": {"model": "ellipsoid", "M": (np.eye(3) + MAG_E).tolist(), "b": MAG_B.tolist()},
            "position": [LAT, LON, ALT_M]}


def write_csv_session(a):
    """--csv: an offline session of the hand motion with the board's errors, and its truth."""
    field, g = field_and_gravity()
    rec = hand_motion.session_from_args(a, accel_M=np.diag(1 + ACCEL_S), accel_b=ACCEL_B,
                                        mag_M=np.eye(3) + MAG_E, mag_b=MAG_B, field_ned=field, gravity=g)
    hand_motion.write_csv(a.csv, rec)
    extra = truth()
    extra["accel"].update(rec.truth["accel"])
    extra["mag"].update(rec.truth["mag"])
    hand_motion.write_truth(a.csv_truth or a.truth or hand_motion.truth_path_for(a.csv), rec, extra)
    n = sum(1 for h in rec.truth["holds"] if h["kind"] == "pose")
    print(f"{a.csv}: {len(rec.t)} samples, {n} poses held", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--link", help="symlink to the pty (or, with --udp, a file naming the port)")
    ap.add_argument("--firmware", choices=["px4", "ardupilot"], default="px4")
    ap.add_argument("--mavlink1", action="store_true")
    ap.add_argument("--udp", type=int, default=0, help="talk UDP to 127.0.0.1:PORT instead of a pty (as SITL does)")
    ap.add_argument("--speed", type=float, default=5.0)
    ap.add_argument("--faults", default="")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--thermal", action="store_true", help="thermal calibration on (imucal must refuse the accel)")
    ap.add_argument("--wait-heartbeat", action="store_true", help="PX4 <= 1.14: silent until a heartbeat")
    ap.add_argument("--nan-param", default="", help="fault: send this parameter = NaN, unasked, after the list")
    ap.add_argument("--ignore-sets-after", type=int, default=0, help="fault: after N PARAM_SETs drop the next ones")
    ap.add_argument("--ignore-sets-s", type=float, default=7.0, help="... for this many seconds (wall clock)")
    ap.add_argument("--truth")
    ap.add_argument("--state")
    ap.add_argument("--motion", choices=["hand", "legacy"], default=os.environ.get("FAKE_BOARD_MOTION", "hand"),
                    help="a person's motion (default) or the old constant-rate profile")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--blind", action="store_true", help="fixed holds whatever the session does (default)")
    mode.add_argument("--follow-file", help="hold each pose until this file's line count (points taken) grows")
    hand_motion.add_hand_options(ap)
    hand_motion.add_session_options(ap)
    a = ap.parse_args()
    if a.motion not in ("hand", "legacy"):
        ap.error(f"FAKE_BOARD_MOTION must be hand or legacy, not {a.motion!r}")
    try:
        hand_motion.parse_range(a.hold_range)
    except (ValueError, argparse.ArgumentTypeError):
        ap.error(f"--hold-range wants LO,HI seconds, not {a.hold_range!r}")
    if a.csv:
        if a.motion != "hand" or a.follow_file:
            ap.error("--csv writes the hand motion, blind")
        write_csv_session(a)
        return
    if not a.link:
        ap.error("--link is required (or --csv)")
    if a.follow_file and a.motion != "hand":
        ap.error("--follow-file needs --motion hand")
    if a.truth:
        with open(a.truth, "w") as f:
            json.dump(truth(), f)
    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, on_term)
    Board(a).run()


if __name__ == "__main__":
    main()
