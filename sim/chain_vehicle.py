"""The full chain's true vehicle in 6-DoF: hover wobble through Eq 5 and Eq 6 (numpy reference).

Per tick, for n vehicles (sim.fullchain.FullChain calls `disturb` in its sense and `step` in its step):

  disturbance   a coloured (first-order, Ornstein-Uhlenbeck) torque per unit inertia on each
                axis, from one standard normal per axis and tick: d = a d + b n, a = exp(-dt/tau),
                b = sigma sqrt(1 - a^2) (stationary std sigma): the indoor hover's air disturbances.
  horizontal    Paparazzi's horizontal loop holding the hover, reduced to its speed term: a NED
                acceleration command -K v on the INS speed, turned into roll and pitch set-points
                in the heading frame (theta_sp = -(a_n cos psi + a_e sin psi) / g, phi_sp =
                (a_e cos psi - a_n sin psi) / g, psi from the INS), added to `att_sp` (0 in hover).
  attitude loop Paparazzi-like stabilisation: an angular-acceleration command per axis, a PD on
                the true attitude (the AHRS taken as exact) to its set-point and on the gyro
                rates the IMU reports (bias and noise included).
  mixer         Paparazzi's motor mixing on the rotor-speed commands: omega_i = omega_0 + roll_i A
                + pitch_i B + yaw_i C (the sign patterns of Eq 15-17), omega_0 from the vertical
                loop's throttle; the effectiveness at the hover speed: A = pd ixx / (8 k arm_x
                omega_h) etc. (sum_i s_i k (omega_0 + s_i A)^2 = 8 k omega_0 A); each clipped to
                [0, omega_cap], then its own 15 Hz actuator (Butterworth2, as the vertical plant).
  Eq 5, Eq 6    sim.quadrotor.Quadrotor's equations and its semi-implicit Euler (same operation
                order; tested against it), plus the full chain's two rotor effects: the thrust
                per omega^2 grows by 1 + inflow w (the truth's chain.inflow) and the rotor drag -mu (u, v)
                (blade flapping and induced drag, linear in speed; the accelerometer reads it).
                Ground contact as sim.plant (height 0, downward motion stopped), and the vehicle
                rests level on its legs (attitude, rates, u, v zero).

sin and cos are their Taylor polynomials (`sin_poly`, `cos_poly`; error < 2e-11 below 0.5 rad (29 deg)):
numpy's vectorised sin is not libm's, and the C port (sim/cplant/fullchain.c) must give the
same bits. docs/fullchain.md gives the gains and amplitudes and where they come from.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from sim.filters import SosFilter
from sim.plant import G

# Taylor coefficients of sin (x^3 .. x^9) and cos (x^2 .. x^10)
SIN_C = (-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0)
COS_C = (-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0)


def sin_poly(x):
    """sin x as x + x^3 (S1 + x^2 (S2 + x^2 (S3 + x^2 S4))) (Horner; same bits as fullchain.c)."""
    x2 = x * x
    s = x2 * SIN_C[3] + SIN_C[2]
    s = s * x2 + SIN_C[1]
    s = s * x2 + SIN_C[0]
    return x + x * x2 * s


def cos_poly(x):
    """cos x as 1 + x^2 (C1 + x^2 (C2 + ...)) (Horner; same bits as fullchain.c)."""
    x2 = x * x
    c = x2 * COS_C[4] + COS_C[3]
    c = c * x2 + COS_C[2]
    c = c * x2 + COS_C[1]
    c = c * x2 + COS_C[0]
    return c * x2 + 1.0


@dataclass(frozen=True)
class Wobble:
    """Horizontal speed hold, attitude loop, disturbance and rotor drag of the hovering vehicle
    (docs/fullchain.md)."""
    att_omega: float = 12.0          # rad/s, roll/pitch loop natural frequency (INDI-like stiffness)
    att_zeta: float = 0.8
    yaw_omega: float = 4.0           # rad/s
    yaw_zeta: float = 1.0
    dist_tau: float = 0.05           # s, correlation time of the disturbance torque
    dist_sigma: tuple[float, float, float] = (6.0, 6.0, 1.2)   # rad/s^2, stationary std per axis
    rotor_drag: float = 0.5          # 1/s, horizontal rotor drag per unit mass and speed
    speed_gain: float = 3.0          # 1/s, horizontal loop: NED acceleration command -K v_ins

    def off(self) -> "Wobble":
        """The same vehicle without the disturbance (the attitude loop and drag stay)."""
        return replace(self, dist_sigma=(0.0, 0.0, 0.0))


class ChainVehicle:
    """n true vehicles' attitude, body speeds and four rotors; the vertical plant `plant`
    (sim.plant.VerticalPlant or sim.cplant.CVerticalPlant of the truth) keeps the loop and
    the height: this writes its z, vz, z_ned, w, wd, acc_z, omega (mean rotor speed).

    Arrays (float64): att (n, 3) phi theta psi, att_sp (n, 3) set-point, rates (n, 3) p q r,
    vel (n, 3) body u v w, dist (n, 3) disturbance torque per inertia, omega4 (n, 4) rotor
    speeds, spec (n, 3) true body specific force (the accelerometer's truth)."""

    def __init__(self, n: int, truth, plant, wobble: Wobble = Wobble(), inflow: float = 0.0):
        v = truth.vehicle
        self.n, self.plant, self.wobble = n, plant, wobble
        self.dt = 1.0 / float(truth.episode.freq)
        self.inflow = float(inflow)
        self.k, self.l = v.k_over_m, v.l_over_izz
        self.arm_x_ixx, self.arm_y_iyy = v.arm_x / v.ixx_over_m, v.arm_y / v.iyy_over_m
        self.c_p = (v.iyy_over_m - v.izz_over_m) / v.ixx_over_m
        self.c_q = (v.izz_over_m - v.ixx_over_m) / v.iyy_over_m
        self.kd_x, self.kd_y, self.kd_z = v.kd_x, v.kd_y, v.kd_z
        self.neg_mu = -wobble.rotor_drag
        self.neg_k_g = -wobble.speed_gain / G     # horizontal loop: -K / g
        om_h = math.sqrt(G / (4.0 * v.k_over_m))
        # PD gains (omega^2, 2 zeta omega) and the mixer's effectiveness at the hover speed
        self.kp = (wobble.att_omega ** 2, wobble.att_omega ** 2, wobble.yaw_omega ** 2)
        self.kd = (2.0 * wobble.att_zeta * wobble.att_omega, 2.0 * wobble.att_zeta * wobble.att_omega,
                   2.0 * wobble.yaw_zeta * wobble.yaw_omega)
        self.mix = (v.ixx_over_m / (8.0 * v.k_over_m * v.arm_x * om_h),
                    v.iyy_over_m / (8.0 * v.k_over_m * v.arm_y * om_h), -1.0 / (8.0 * v.l_over_izz * om_h))
        a = math.exp(-self.dt / wobble.dist_tau)
        self.dist_a = a
        self.dist_b = tuple(s * math.sqrt(1.0 - a * a) for s in wobble.dist_sigma)
        self.omega_cap = plant.map.omega_cap
        # the four actuators: Paparazzi's Butterworth2 section (sim.filters), fixed state arrays
        self.act = SosFilter(1, 2, v.actuator_cutoff, float(truth.episode.freq)).sections[0]
        f = np.zeros
        self.omega4, self.act_x1, self.act_x2, self.act_y2 = f((n, 4)), f((n, 4)), f((n, 4)), f((n, 4))
        self.att, self.att_sp, self.rates, self.vel, self.dist = f((n, 3)), f((n, 3)), f((n, 3)), f((n, 3)), f((n, 3))
        self.spec = f((n, 3))
        self._cmd4 = f((n, 4))

    def reset(self, sel) -> None:
        """Selected vehicles level and at rest, their rotors at the plant's (hover) omega."""
        for a in (self.att, self.att_sp, self.rates, self.vel, self.dist):
            a[sel] = 0.0
        om = self.plant.omega[sel]
        for a in (self.omega4, self.act_x1, self.act_x2, self.act_y2):
            a[sel] = om[:, None]
        self.spec[sel, 0] = 0.0
        self.spec[sel, 1] = 0.0
        self.spec[sel, 2] = om * om * -(4.0 * self.k) + self.plant.f_ext[sel]

    def disturb(self, nz: np.ndarray) -> None:
        """This tick's disturbance torque from 3 normals per vehicle (n, 3)."""
        for j in range(3):
            self.dist[:, j] = self.dist[:, j] * self.dist_a + nz[:, j] * self.dist_b[j]

    def step(self, cmd: np.ndarray, rates_meas: np.ndarray, ins_vn: np.ndarray, ins_psi: np.ndarray,
             f_ext: np.ndarray | None, wrench: np.ndarray | None = None, vn_sp: np.ndarray | None = None) -> None:
        """One tick at the vertical loop's throttle `cmd` (1/9600), with the gyro rates
        `rates_meas` (n, 3) for the attitude loop, the INS NED speed `ins_vn` (n, 2) and heading
        for the horizontal loop, F_ext,z/m (None: no airflow) and an obstacle's wrench (n, 5):
        F_ext x y z / m and tau x y per inertia, body frame (None: the ground world); vn_sp (n, 2): the
        horizontal loop's NED speed set-point, -K (v - vn_sp) (None: zero, the hover's hold)."""
        pl, dt = self.plant, self.dt
        att, rates, vel = self.att, self.rates, self.vel
        phi, theta, psi = att[:, 0], att[:, 1], att[:, 2]
        p, q, r = rates[:, 0], rates[:, 1], rates[:, 2]
        u, v, w = vel[:, 0], vel[:, 1], vel[:, 2]
        # horizontal loop -> attitude loop -> mixer -> four actuators
        sps, cps = sin_poly(ins_psi), cos_poly(ins_psi)
        if vn_sp is not None:
            ins_vn = ins_vn - vn_sp
        an, ae = ins_vn[:, 0] * self.neg_k_g, ins_vn[:, 1] * self.neg_k_g      # a_n / g, a_e / g
        sp = (self.att_sp[:, 0] + (ae * cps - an * sps), self.att_sp[:, 1] - (an * cps + ae * sps), self.att_sp[:, 2])
        ad = [(sp[j] - att[:, j]) * self.kp[j] - rates_meas[:, j] * self.kd[j] for j in range(3)]
        A, B, C = (ad[j] * self.mix[j] for j in range(3))
        om0 = np.minimum(np.sqrt(cmd) * pl.map.scale, self.omega_cap)
        c4 = self._cmd4
        c4[:, 0] = ((om0 + A) + B) + C
        c4[:, 1] = ((om0 - A) + B) - C
        c4[:, 2] = ((om0 - A) - B) + C
        c4[:, 3] = ((om0 + A) - B) - C
        np.clip(c4, 0.0, self.omega_cap, out=c4)
        b0, b1, a0, a1 = self.act
        om = c4 * b0 + self.act_x1 * b1
        om += self.act_x2 * b0
        om -= self.omega4 * a0
        om -= self.act_y2 * a1
        self.act_x2[:] = self.act_x1
        self.act_x1[:] = c4
        self.act_y2[:] = self.omega4
        self.omega4[:] = om
        o2 = om * om
        t = o2 * self.k
        thrust = ((t[:, 0] + t[:, 1]) + t[:, 2]) + t[:, 3]
        roll = ((t[:, 0] - t[:, 1]) - t[:, 2]) + t[:, 3]
        pitch = ((t[:, 0] + t[:, 1]) - t[:, 2]) - t[:, 3]
        ly = o2 * self.l
        yaw = ((ly[:, 0] - ly[:, 1]) + ly[:, 2]) - ly[:, 3]
        sph, cph, sth, cth = sin_poly(phi), cos_poly(phi), sin_poly(theta), cos_poly(theta)
        # specific force (accelerometer): thrust (1 + inflow w), F_ext, drag
        spec = self.spec
        spec[:, 0] = u * self.neg_mu - np.abs(u) * u * self.kd_x
        spec[:, 1] = v * self.neg_mu - np.abs(v) * v * self.kd_y
        az = thrust * -(w * self.inflow + 1.0)
        if f_ext is not None:
            az = az + f_ext
        if wrench is not None:       # a ceiling or wall world (sim.chain_world)
            spec[:, 0] = spec[:, 0] + wrench[:, 0]
            spec[:, 1] = spec[:, 1] + wrench[:, 1]
            az = az + wrench[:, 2]
        spec[:, 2] = az - np.abs(w) * w * self.kd_z
        # Eq 5 (body frame) and Eq 6 (per unit inertia), accelerations of the current state
        ud = ((r * v - q * w) - sth * G) + spec[:, 0]
        vd = ((p * w - r * u) + cth * G * sph) + spec[:, 1]
        wd = ((q * u - p * v) + spec[:, 2]) + cth * G * cph
        pd = (q * self.c_p * r + roll * self.arm_x_ixx) + self.dist[:, 0]
        qd = (p * self.c_q * r + pitch * self.arm_y_iyy) + self.dist[:, 1]
        rd = -yaw + self.dist[:, 2]
        if wrench is not None:
            pd = pd + wrench[:, 3]
            qd = qd + wrench[:, 4]
        # semi-implicit Euler: rates and speeds, then attitude with the new rates
        p += pd * dt
        q += qd * dt
        r += rd * dt
        u += ud * dt
        v += vd * dt
        w += wd * dt
        inv_cth = 1.0 / cth
        tth = sth * inv_cth
        phi += (p + (q * sph + r * cph) * tth) * dt
        theta += (q * cph - r * sph) * dt
        psi += (q * sph + r * cph) * inv_cth * dt
        # NED height with the new speeds and attitude
        sph, cph, sth, cth = sin_poly(phi), cos_poly(phi), sin_poly(theta), cos_poly(theta)
        vz_ned = (-sth * u + sph * cth * v) + cph * cth * w
        dyn = pl.dyn
        dyn.z_ned += vz_ned * dt
        on = dyn.z_ned >= 0.0        # ground contact: height 0, downward motion stopped, level on its legs
        if on.any():
            down = on & (vz_ned > 0.0)
            dyn.z_ned[on] = 0.0
            w[down] = 0.0
            wd[down] = 0.0
            vz_ned[down] = 0.0
            spec[on, 2] = np.minimum(spec[on, 2], -G)
            att[on] = 0.0
            rates[on] = 0.0
            vel[on, :2] = 0.0
        dyn.w[:] = w
        dyn.wd[:] = wd
        dyn.acc_z[:] = spec[:, 2]
        np.negative(dyn.z_ned, out=pl.z)
        np.negative(vz_ned, out=pl.vz)
        pl.omega[:] = ((om[:, 0] + om[:, 1]) + om[:, 2] + om[:, 3]) * 0.25
