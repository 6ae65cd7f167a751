/*
 * fullchain.c -- see fullchain.h. Each line mirrors sim/fullchain.py or sim/chain_vehicle.py (same IEEE double
 * operations in the same order; rint is round-half-even as numpy's).
 */
#include <math.h>

#include "plant.h"
#include "fullchain.h"

#define G 9.81
#define HOVER 1
#define ZDD_FRAC 1024.0f

static inline double clip(double x, double lo, double hi)
{
  x = x < lo ? lo : x;
  return x > hi ? hi : x;
}

/* raw counts of a sensor (int16) of reading a, then Paparazzi's BFP value (an int32: + 0.0
   turns a -0 into 0, as the glue's float of the int gives) */
static inline double to_bfp(double a, double lsb, double lsb_bfp)
{
  double counts = clip(rint(a / lsb), -32768.0, 32767.0);
  return rint(counts * lsb_bfp) + 0.0;
}

/* sin and cos as their Taylor polynomials (sim/chain_vehicle.py sin_poly, cos_poly) */
static inline double sin_poly(double x)
{
  const double x2 = x * x;
  double s = x2 * (1.0 / 362880.0) + (-1.0 / 5040.0);
  s = s * x2 + 1.0 / 120.0;
  s = s * x2 + (-1.0 / 6.0);
  return x + x * x2 * s;
}

static inline double cos_poly(double x)
{
  const double x2 = x * x;
  double c = x2 * (-1.0 / 3628800.0) + 1.0 / 40320.0;
  c = c * x2 + (-1.0 / 720.0);
  c = c * x2 + 1.0 / 24.0;
  c = c * x2 + (-0.5);
  return c * x2 + 1.0;
}

/* Paparazzi's NED-to-body rotation matrix of Z-Y-X Euler angles, row major (sim/fullchain.py rmat_n2b) */
static inline void rmat_n2b(double phi, double theta, double psi, double m[9])
{
  const double sph = sin_poly(phi), cph = cos_poly(phi), sth = sin_poly(theta), cth = cos_poly(theta);
  const double sps = sin_poly(psi), cps = cos_poly(psi);
  m[0] = cth * cps;
  m[1] = cth * sps;
  m[2] = -sth;
  m[3] = sph * sth * cps - cph * sps;
  m[4] = sph * sth * sps + cph * cps;
  m[5] = sph * cth;
  m[6] = cph * sth * cps + sph * sps;
  m[7] = cph * sth * sps - sph * cps;
  m[8] = cph * cth;
}

void cfull_sense_one(cfull_t *fc, const cplant_t *pl, long i, const double *nz)
{
  const double om = pl->omega[i];
  const int64_t tick = fc->tick[i];
  const long L = (long)fc->hist_len;
  double ph, vib, a;
  double *b;
  int j;

  /* rotor vibration: triangle wave at the mean rotor frequency */
  ph = fc->vib_phase[i] + om * fc->dt_cycles;
  ph = ph - floor(ph);
  fc->vib_phase[i] = ph;
  vib = (fabs(ph - 0.5) * 4.0 - 1.0) * fc->vib_amp;
  for (j = 0; j < 3; j++) {
    a = (fc->spec[3 * i + j] + fc->acc_bias[j]) + nz[j] * fc->acc_sigma;
    if (j == 2) {
      a = a + vib;
    }
    fc->acc_bfp[3 * i + j] = to_bfp(a, fc->acc_lsb, fc->acc_lsb_bfp);
  }
  for (j = 0; j < 3; j++) {
    a = (fc->rates[3 * i + j] + fc->gyro_bias[j]) + nz[3 + j] * fc->gyro_sigma;
    fc->rate_bfp[3 * i + j] = to_bfp(a, fc->gyro_lsb, fc->gyro_lsb_bfp);
  }
  /* ESC reports: integer rpm of each true rotor speed */
  if (tick % fc->rpm_period == 0) {
    for (j = 0; j < 4; j++) {
      fc->rpm_obs[4 * i + j] = clip(rint(fc->omega4[4 * i + j] * fc->rads2rpm), 0.0, 32767.0);
    }
  }
  /* motion capture: the fix carries the state of hist_len - 1 ticks ago; INS pass-through */
  fc->z_hist[i * L + (long)(tick % L)] = pl->z[i];
  fc->vz_hist[i * L + (long)(tick % L)] = pl->vz[i];
  b = &fc->body_hist[(i * L + (long)(tick % L)) * 6];
  for (j = 0; j < 3; j++) {
    b[j] = fc->vel[3 * i + j];
    b[3 + j] = fc->att[3 * i + j];
  }
  if (tick % fc->mocap_period == 0) {
    const long old = i * L + (long)((tick + 1) % L);
    double m[9];
    fc->ins_z[i] = fc->z_hist[old] + nz[6] * fc->pos_sigma;
    fc->ins_vz[i] = fc->vz_hist[old] + nz[7] * fc->speed_sigma;
    b = &fc->body_hist[old * 6];
    rmat_n2b(b[3], b[4], b[5], m);
    /* NED speed = R^T (u, v, w) */
    fc->ins_vn[2 * i] = ((m[0] * b[0] + m[3] * b[1]) + m[6] * b[2]) + nz[8] * fc->speed_sigma;
    fc->ins_vn[2 * i + 1] = ((m[1] * b[0] + m[4] * b[1]) + m[7] * b[2]) + nz[9] * fc->speed_sigma;
    for (j = 0; j < 3; j++) {
      fc->ins_att[3 * i + j] = b[3 + j];
    }
    for (j = 0; j < 9; j++) {
      fc->ins_rmat[9 * i + j] = (double)(float)m[j];
    }
  }
  /* the hover wobble's disturbance torque of this tick */
  for (j = 0; j < 3; j++) {
    fc->dist[3 * i + j] = fc->dist[3 * i + j] * fc->dist_a + nz[10 + j] * fc->dist_b[j];
  }
  fc->tick[i] = tick + 1;
}

/* the true vehicle of vehicle i for one tick at throttle command cmd (ChainVehicle.step):
   horizontal speed hold, attitude PD, mixer, four actuators, Eq 5 and Eq 6, ground contact */
static void vehicle_step(cfull_t *fc, cplant_t *pl, long i, double cmd)
{
  double *att = &fc->att[3 * i], *rt = &fc->rates[3 * i], *vel = &fc->vel[3 * i], *spec = &fc->spec[3 * i];
  double *om = &fc->omega4[4 * i], *x1 = &fc->act_x1[4 * i], *x2 = &fc->act_x2[4 * i], *y2 = &fc->act_y2[4 * i];
  const double *sp = &fc->att_sp[3 * i], *rb = &fc->rate_bfp[3 * i], *vn = &fc->ins_vn[2 * i];
  const double *dist = &fc->dist[3 * i];
  const double psi_ins = fc->ins_att[3 * i + 2], dt = fc->dt;
  const double cap = pl->omega_cap;
  const cplant_sos_t *c = &pl->act;
  double set[3], ad[3], c4[4], t[4], ly[4];
  double sps, cps, an, ae, om0, thrust, roll, pitch, yaw, sph, cph, sth, cth, inv_cth, tth, az;
  double p = rt[0], q = rt[1], r = rt[2], u = vel[0], v = vel[1], w = vel[2];
  double ud, vd, wd, pd, qd, rd, vz_ned, z_ned;
  int j;

  /* horizontal loop (speed hold on the INS) -> attitude loop -> mixer */
  sps = sin_poly(psi_ins);
  cps = cos_poly(psi_ins);
  an = vn[0] * fc->neg_k_g;
  ae = vn[1] * fc->neg_k_g;
  set[0] = sp[0] + (ae * cps - an * sps);
  set[1] = sp[1] - (an * cps + ae * sps);
  set[2] = sp[2];
  for (j = 0; j < 3; j++) {
    ad[j] = (set[j] - att[j]) * fc->kp[j] - rb[j] * (1.0 / 4096.0) * fc->kd[j];   /* = rb / 4096, exactly */
    ad[j] = ad[j] * fc->mix[j];
  }
  om0 = sqrt(cmd) * pl->map_scale;
  om0 = om0 > cap ? cap : om0;
  c4[0] = ((om0 + ad[0]) + ad[1]) + ad[2];
  c4[1] = ((om0 - ad[0]) + ad[1]) - ad[2];
  c4[2] = ((om0 - ad[0]) - ad[1]) + ad[2];
  c4[3] = ((om0 + ad[0]) - ad[1]) - ad[2];
  /* four actuators (Butterworth2 section, as plant.c's sos_step) */
  for (j = 0; j < 4; j++) {
    double in = clip(c4[j], 0.0, cap), y;
    y = in * c->b0 + x1[j] * c->b1;
    y = y + x2[j] * c->b0;
    y = y - om[j] * c->a0;
    y = y - y2[j] * c->a1;
    x2[j] = x1[j];
    x1[j] = in;
    y2[j] = om[j];
    om[j] = y;
    t[j] = om[j] * om[j];
    ly[j] = t[j] * fc->l;
    t[j] = t[j] * fc->k;
  }
  thrust = ((t[0] + t[1]) + t[2]) + t[3];
  roll = ((t[0] - t[1]) - t[2]) + t[3];
  pitch = ((t[0] + t[1]) - t[2]) - t[3];
  yaw = ((ly[0] - ly[1]) + ly[2]) - ly[3];
  sph = sin_poly(att[0]);
  cph = cos_poly(att[0]);
  sth = sin_poly(att[1]);
  cth = cos_poly(att[1]);
  /* specific force: thrust (1 + inflow w), F_ext, drag */
  spec[0] = u * fc->neg_mu - fabs(u) * u * fc->kd_x;
  spec[1] = v * fc->neg_mu - fabs(v) * v * fc->kd_y;
  az = thrust * -(w * pl->inflow + 1.0);
  if (pl->airflow) {
    az = az + pl->f_ext[i];
  }
  spec[2] = az - fabs(w) * w * pl->kd_z;
  /* Eq 5 (body frame), Eq 6 (per unit inertia) */
  ud = ((r * v - q * w) - sth * G) + spec[0];
  vd = ((p * w - r * u) + cth * G * sph) + spec[1];
  wd = ((q * u - p * v) + spec[2]) + cth * G * cph;
  pd = (q * fc->c_p * r + roll * fc->arm_x_ixx) + dist[0];
  qd = (p * fc->c_q * r + pitch * fc->arm_y_iyy) + dist[1];
  rd = -yaw + dist[2];
  /* semi-implicit Euler */
  p = p + pd * dt;
  q = q + qd * dt;
  r = r + rd * dt;
  u = u + ud * dt;
  v = v + vd * dt;
  w = w + wd * dt;
  inv_cth = 1.0 / cth;
  tth = sth * inv_cth;
  att[0] = att[0] + (p + (q * sph + r * cph) * tth) * dt;
  att[1] = att[1] + (q * cph - r * sph) * dt;
  att[2] = att[2] + (q * sph + r * cph) * inv_cth * dt;
  sph = sin_poly(att[0]);
  cph = cos_poly(att[0]);
  sth = sin_poly(att[1]);
  cth = cos_poly(att[1]);
  vz_ned = (-sth * u + sph * cth * v) + cph * cth * w;
  z_ned = pl->z_ned[i] + vz_ned * dt;
  if (z_ned >= 0.0) { /* ground contact: height 0, downward motion stopped, level on its legs */
    z_ned = 0.0;
    if (vz_ned > 0.0) {
      w = 0.0;
      wd = 0.0;
      vz_ned = 0.0;
    }
    spec[2] = spec[2] > -G ? -G : spec[2];
    att[0] = att[1] = att[2] = 0.0;
    p = q = r = u = v = 0.0;
  }
  rt[0] = p;
  rt[1] = q;
  rt[2] = r;
  vel[0] = u;
  vel[1] = v;
  vel[2] = w;
  pl->z_ned[i] = z_ned;
  pl->w[i] = w;
  pl->wd[i] = wd;
  pl->acc_z[i] = spec[2];
  pl->z[i] = -z_ned;
  pl->vz[i] = -vz_ned;
  pl->omega[i] = (((om[0] + om[1]) + om[2]) + om[3]) * 0.25;
}

void cfull_step_one(cfull_t *fc, cplant_t *pl, long i, int64_t mode, double vz_sp, const cplant_in_t *throttle,
                    double z_sp, int set_z)
{
  /* INS acceleration, NED: R^T ACCEL_FLOAT_OF_BFP(acc) in float, + g */
  const double *m = &fc->ins_rmat[9 * i], *ac = &fc->acc_bfp[3 * i];
  const float ax = (float)ac[0] / ZDD_FRAC, ay = (float)ac[1] / ZDD_FRAC, az = (float)ac[2] / ZDD_FRAC;
  const float an = ((float)m[2] * ax + (float)m[5] * ay) + (float)m[8] * az;
  const double zdd = (double)an + G;
  const double cmd = cplant_guidance(pl, i, mode, -vz_sp, throttle, -fc->ins_z[i], -fc->ins_vz[i], zdd);
  vehicle_step(fc, pl, i, cmd);
  if (pl->airflow) {
    pl->f_ext[i] = cplant_eq18(pl, pl->z[i]);
  }
  if (set_z && pl->mode[i] == HOVER) {
    pl->z_sp[i] = -z_sp;
  }
}

static inline double in_at(const cplant_in_t *a, long i)
{
  const char *p = a->data + i * a->stride;
  return a->is_float ? (double)*(const float *)p : *(const double *)p;
}

void cfull_sense(cfull_t *fc, const cplant_t *pl, const double *nz)
{
  long i;
  for (i = 0; i < fc->n; i++) {
    cfull_sense_one(fc, pl, i, nz + CFULL_N_NOISE * i);
  }
}

void cfull_step(cfull_t *fc, cplant_t *pl, const int64_t *mode, const cplant_in_t *vz_sp,
                const cplant_in_t *throttle, const cplant_in_t *z_sp)
{
  long i;
  for (i = 0; i < fc->n; i++) {
    cfull_step_one(fc, pl, i, mode[i], in_at(vz_sp, i), throttle, z_sp ? in_at(z_sp, i) : 0.0, z_sp != 0);
  }
}
