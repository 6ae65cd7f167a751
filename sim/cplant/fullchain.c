/*
 * fullchain.c -- see fullchain.h. Each line mirrors sim/fullchain.py or sim/chain_vehicle.py (same IEEE double
 * operations in the same order; rint is round-half-even as numpy's).
 */
#include <math.h>
#include <string.h>

#include "plant.h"
#include "fullchain.h"
#include "trig_poly.h"

#define G 9.81
#define HOVER 1
#define ZDD_FRAC 1024.0f

static inline double clip(double x, double lo, double hi)
{
  x = x < lo ? lo : x;
  return x > hi ? hi : x;
}

/* rint (round half to even) of |x| < 2^51 but a zero result is +0: x + 1.5 2^52 lands where the
   doubles are the integers, so the addition rounds x to an integer as rint does (1.5 2^52 is even).
   Larger |x|, infinities and NaN give a value of the same sign beyond any int16 (or NaN), which
   the clip to an int16 maps as it maps rint's. Two instructions, not gcc's eight of rint. */
static inline double rint_small(double x)
{
  return (x + 0x1.8p52) - 0x1.8p52;
}

/* rint of |x| < 2^51 exactly, the sign of a zero too (a rotor speed in rpm) */
static inline double rint_rpm(double x)
{
  return copysign(rint_small(x), x);
}

/* raw counts of a sensor (int16) of reading a, then Paparazzi's BFP value (an int32: + 0.0
   turns a -0 into 0, as the glue's float of the int gives; so rint_small's +0 for rint's -0
   changes nothing) */
static inline double to_bfp(double a, double lsb, double lsb_bfp)
{
  double counts = clip(rint_small(a / lsb), -32768.0, 32767.0);
  return rint_small(counts * lsb_bfp) + 0.0;
}

/* the trig cache (fullchain.h cfull_t.trig): its entry holds sin and cos of angle x when the key
   has x's bits (a reset or any other writer of the angle just misses it) */
static inline int same_bits(double a, double b)
{
  uint64_t x, y;
  memcpy(&x, &a, sizeof x);
  memcpy(&y, &b, sizeof y);
  return x == y;
}

static inline void sin_cos(double *c, double x, double *s_out, double *c_out)
{
  if (same_bits(c[0], x)) {
    *s_out = c[1];
    *c_out = c[2];
  } else {
    *s_out = sin_poly(x);
    *c_out = cos_poly(x);
  }
}

static inline void sin_cos_keep(double *c, double x, double s, double co)
{
  c[0] = x;
  c[1] = s;
  c[2] = co;
}

/* Paparazzi's NED-to-body rotation matrix of Z-Y-X Euler angles, row major (sim/fullchain.py rmat_n2b) */
static inline void rmat_n2b(double phi, double theta, double psi, double m[9], double *sps_out,
                            double *cps_out)
{
  const double sph = sin_poly(phi), cph = cos_poly(phi), sth = sin_poly(theta), cth = cos_poly(theta);
  const double sps = sin_poly(psi), cps = cos_poly(psi);
  *sps_out = sps;
  *cps_out = cps;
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

/* one Butterworth2 section step on state st = x1 x2 y1 y2 */
static double shape(double *st, double x, const cfull_t *fc)
{
  const double y = fc->nf_b0 * x + fc->nf_b1 * st[0] + fc->nf_b0 * st[1] - fc->nf_a0 * st[2] - fc->nf_a1 * st[3];
  st[1] = st[0];
  st[0] = x;
  st[3] = st[2];
  st[2] = y;
  return y;
}

void cfull_sense_one(cfull_t *fc, const cplant_t *pl, long i, const double *nz)
{
  /* the constants and row pointers in locals: a store through a double * may alias any of fc's
     doubles, so the compiler would reload them after every store */
  const double om = pl->omega[i];
  const int64_t tick = fc->tick[i];
  const long L = (long)fc->hist_len;
  const long k = (long)(tick % L), next = k + 1 == L ? 0 : k + 1;   /* (tick + 1) % L */
  const double acc_sigma = fc->acc_sigma, acc_lsb = fc->acc_lsb, acc_lsb_bfp = fc->acc_lsb_bfp;
  const double gyro_sigma = fc->gyro_sigma, gyro_lsb = fc->gyro_lsb, gyro_lsb_bfp = fc->gyro_lsb_bfp;
  const double *spec = &fc->spec[3 * i], *rates = &fc->rates[3 * i], *vel = &fc->vel[3 * i];
  const double *att = &fc->att[3 * i], *om4 = &fc->omega4[4 * i];
  double *acc_bfp = &fc->acc_bfp[3 * i], *rate_bfp = &fc->rate_bfp[3 * i], *dist = &fc->dist[3 * i];
  double ph, vib, a0, a1, a2;
  double *b;

  /* rotor vibration: triangle wave at the mean rotor frequency */
  ph = fc->vib_phase[i] + om * fc->dt_cycles;
  ph = ph - floor(ph);
  fc->vib_phase[i] = ph;
  vib = (fabs(ph - 0.5) * 4.0 - 1.0) * fc->vib_amp;
  a0 = nz[0];
  a1 = nz[1];
  a2 = nz[2];
  if (fc->acc_shaped) {   /* shaped noise: Paparazzi's section form, as sim/fullchain.py */
    double *st = &fc->acc_nf[12 * i];
    a0 = shape(st, a0, fc);
    a1 = shape(st + 4, a1, fc);
    a2 = shape(st + 8, a2, fc);
  }
  a0 = (spec[0] + fc->acc_bias[0]) + a0 * acc_sigma;
  a1 = (spec[1] + fc->acc_bias[1]) + a1 * acc_sigma;
  a2 = ((spec[2] + fc->acc_bias[2]) + a2 * acc_sigma) + vib;
  acc_bfp[0] = to_bfp(a0, acc_lsb, acc_lsb_bfp);
  acc_bfp[1] = to_bfp(a1, acc_lsb, acc_lsb_bfp);
  acc_bfp[2] = to_bfp(a2, acc_lsb, acc_lsb_bfp);
  a0 = (rates[0] + fc->gyro_bias[0]) + nz[3] * gyro_sigma;
  a1 = (rates[1] + fc->gyro_bias[1]) + nz[4] * gyro_sigma;
  a2 = (rates[2] + fc->gyro_bias[2]) + nz[5] * gyro_sigma;
  rate_bfp[0] = to_bfp(a0, gyro_lsb, gyro_lsb_bfp);
  rate_bfp[1] = to_bfp(a1, gyro_lsb, gyro_lsb_bfp);
  rate_bfp[2] = to_bfp(a2, gyro_lsb, gyro_lsb_bfp);
  /* ESC reports: integer rpm of each true rotor speed */
  if (fc->rpm_period == 1 || tick % fc->rpm_period == 0) {
    const double s = fc->rads2rpm;
    const double r0 = om4[0] * s, r1 = om4[1] * s, r2 = om4[2] * s, r3 = om4[3] * s;
    double *rpm = &fc->rpm_obs[4 * i];
    rpm[0] = clip(rint_rpm(r0), 0.0, 32767.0);
    rpm[1] = clip(rint_rpm(r1), 0.0, 32767.0);
    rpm[2] = clip(rint_rpm(r2), 0.0, 32767.0);
    rpm[3] = clip(rint_rpm(r3), 0.0, 32767.0);
  }
  /* motion capture: the fix carries the state of hist_len - 1 ticks ago; INS pass-through */
  {
    const double z = pl->z[i], vz = pl->vz[i];
    const double u = vel[0], v = vel[1], w = vel[2], phi = att[0], theta = att[1], psi = att[2];
    fc->z_hist[i * L + k] = z;
    fc->vz_hist[i * L + k] = vz;
    b = &fc->body_hist[(i * L + k) * 6];
    b[0] = u;
    b[1] = v;
    b[2] = w;
    b[3] = phi;
    b[4] = theta;
    b[5] = psi;
  }
  if (tick % fc->mocap_period == 0) {
    const long old = i * L + next;
    const double speed_sigma = fc->speed_sigma;
    double m[9], u, v, w, phi, theta, psi, sps, cps;
    double *rm = &fc->ins_rmat[9 * i], *ia = &fc->ins_att[3 * i];
    int j;
    fc->ins_z[i] = fc->z_hist[old] + nz[6] * fc->pos_sigma;
    fc->ins_vz[i] = fc->vz_hist[old] + nz[7] * speed_sigma;
    b = &fc->body_hist[old * 6];
    u = b[0];
    v = b[1];
    w = b[2];
    phi = b[3];
    theta = b[4];
    psi = b[5];
    rmat_n2b(phi, theta, psi, m, &sps, &cps);
    sin_cos_keep(&fc->trig[9 * i + 6], psi, sps, cps);   /* for the speed hold (vehicle_step) */
    /* NED speed = R^T (u, v, w) */
    fc->ins_vn[2 * i] = ((m[0] * u + m[3] * v) + m[6] * w) + nz[8] * speed_sigma;
    fc->ins_vn[2 * i + 1] = ((m[1] * u + m[4] * v) + m[7] * w) + nz[9] * speed_sigma;
    ia[0] = phi;
    ia[1] = theta;
    ia[2] = psi;
    for (j = 0; j < 9; j++) {
      rm[j] = (double)(float)m[j];
    }
  }
  /* the hover wobble's disturbance torque of this tick */
  {
    const double da = fc->dist_a;
    const double d0 = dist[0] * da + nz[10] * fc->dist_b[0];
    const double d1 = dist[1] * da + nz[11] * fc->dist_b[1];
    const double d2 = dist[2] * da + nz[12] * fc->dist_b[2];
    dist[0] = d0;
    dist[1] = d1;
    dist[2] = d2;
  }
  fc->tick[i] = tick + 1;
}

/* one actuator (Butterworth2 section, as plant.c's sos_step) of rotor j: its new speed */
static inline double rotor_step(const cplant_sos_t *c, double in, double *x1, double *x2, double *y2, double *om)
{
  double y = in * c->b0 + *x1 * c->b1;
  y = y + *x2 * c->b0;
  y = y - *om * c->a0;
  y = y - *y2 * c->a1;
  *x2 = *x1;
  *x1 = in;
  *y2 = *om;
  *om = y;
  return y;
}

/* the true vehicle of vehicle i for one tick at throttle command cmd (ChainVehicle.step):
   horizontal speed hold, attitude PD, mixer, four actuators, Eq 5 and Eq 6, ground contact.
   Constants are read into locals first (a store through a double * may alias fc's doubles). */
static void vehicle_step(cfull_t *fc, cplant_t *pl, long i, double cmd)
{
  double *att = &fc->att[3 * i], *rt = &fc->rates[3 * i], *vel = &fc->vel[3 * i], *spec = &fc->spec[3 * i];
  double *om = &fc->omega4[4 * i], *x1 = &fc->act_x1[4 * i], *x2 = &fc->act_x2[4 * i], *y2 = &fc->act_y2[4 * i];
  const double *sp = &fc->att_sp[3 * i], *rb = &fc->rate_bfp[3 * i], *vn = &fc->ins_vn[2 * i];
  const double *dist = &fc->dist[3 * i];
  double *trig = &fc->trig[9 * i];
  const double psi_ins = fc->ins_att[3 * i + 2], dt = fc->dt, neg_k_g = fc->neg_k_g;
  const double cap = pl->omega_cap, k = fc->k, l = fc->l;
  const cplant_sos_t c = pl->act;
  const double phi0 = att[0], theta0 = att[1], psi0 = att[2];
  double set0, set1, ad0, ad1, ad2, c0, c1, c2, c3, t0, t1, t2, t3, ly0, ly1, ly2, ly3, o0, o1, o2, o3;
  double sps, cps, an, ae, om0, thrust, roll, pitch, yaw, sph, cph, sth, cth, inv_cth, tth, az;
  double p = rt[0], q = rt[1], r = rt[2], u = vel[0], v = vel[1], w = vel[2];
  double ud, vd, wd, pd, qd, rd, vz_ned, z_ned, s0, s1, s2, phi, theta, psi;

  /* horizontal loop (speed hold on the INS) -> attitude loop -> mixer */
  sin_cos(&trig[6], psi_ins, &sps, &cps);
  if (fc->vn_sp) {  /* a speed set-point (a wall task): -K (v - v_sp) */
    an = (vn[0] - fc->vn_sp[2 * i]) * neg_k_g;
    ae = (vn[1] - fc->vn_sp[2 * i + 1]) * neg_k_g;
  } else {
    an = vn[0] * neg_k_g;
    ae = vn[1] * neg_k_g;
  }
  set0 = sp[0] + (ae * cps - an * sps);
  set1 = sp[1] - (an * cps + ae * sps);
  /* rb * (1 / 4096) = rb / 4096, exactly */
  ad0 = ((set0 - phi0) * fc->kp[0] - rb[0] * (1.0 / 4096.0) * fc->kd[0]) * fc->mix[0];
  ad1 = ((set1 - theta0) * fc->kp[1] - rb[1] * (1.0 / 4096.0) * fc->kd[1]) * fc->mix[1];
  ad2 = ((sp[2] - psi0) * fc->kp[2] - rb[2] * (1.0 / 4096.0) * fc->kd[2]) * fc->mix[2];
  om0 = sqrt(cmd) * pl->map_scale;
  om0 = om0 > cap ? cap : om0;
  c0 = ((om0 + ad0) + ad1) + ad2;
  c1 = ((om0 - ad0) + ad1) - ad2;
  c2 = ((om0 - ad0) - ad1) + ad2;
  c3 = ((om0 + ad0) - ad1) - ad2;
  /* four actuators */
  o0 = rotor_step(&c, clip(c0, 0.0, cap), &x1[0], &x2[0], &y2[0], &om[0]);
  o1 = rotor_step(&c, clip(c1, 0.0, cap), &x1[1], &x2[1], &y2[1], &om[1]);
  o2 = rotor_step(&c, clip(c2, 0.0, cap), &x1[2], &x2[2], &y2[2], &om[2]);
  o3 = rotor_step(&c, clip(c3, 0.0, cap), &x1[3], &x2[3], &y2[3], &om[3]);
  t0 = o0 * o0;
  t1 = o1 * o1;
  t2 = o2 * o2;
  t3 = o3 * o3;
  ly0 = t0 * l;
  ly1 = t1 * l;
  ly2 = t2 * l;
  ly3 = t3 * l;
  t0 = t0 * k;
  t1 = t1 * k;
  t2 = t2 * k;
  t3 = t3 * k;
  thrust = ((t0 + t1) + t2) + t3;
  roll = ((t0 - t1) - t2) + t3;
  pitch = ((t0 + t1) - t2) - t3;
  yaw = ((ly0 - ly1) + ly2) - ly3;
  sin_cos(&trig[0], phi0, &sph, &cph);   /* kept by the last tick's step */
  sin_cos(&trig[3], theta0, &sth, &cth);
  /* specific force: thrust (1 + inflow w), F_ext, drag */
  s0 = u * fc->neg_mu - fabs(u) * u * fc->kd_x;
  s1 = v * fc->neg_mu - fabs(v) * v * fc->kd_y;
  az = thrust * -(w * pl->inflow + 1.0);
  if (pl->airflow) {
    az = az + pl->f_ext[i];
  }
  if (fc->wrench) {  /* a ceiling or wall world */
    s0 = s0 + fc->wrench[5 * i];
    s1 = s1 + fc->wrench[5 * i + 1];
    az = az + fc->wrench[5 * i + 2];
  }
  s2 = az - fabs(w) * w * pl->kd_z;
  /* Eq 5 (body frame), Eq 6 (per unit inertia) */
  ud = ((r * v - q * w) - sth * G) + s0;
  vd = ((p * w - r * u) + cth * G * sph) + s1;
  wd = ((q * u - p * v) + s2) + cth * G * cph;
  pd = (q * fc->c_p * r + roll * fc->arm_x_ixx) + dist[0];
  qd = (p * fc->c_q * r + pitch * fc->arm_y_iyy) + dist[1];
  rd = -yaw + dist[2];
  if (fc->wrench) {
    pd = pd + fc->wrench[5 * i + 3];
    qd = qd + fc->wrench[5 * i + 4];
  }
  /* semi-implicit Euler */
  p = p + pd * dt;
  q = q + qd * dt;
  r = r + rd * dt;
  u = u + ud * dt;
  v = v + vd * dt;
  w = w + wd * dt;
  inv_cth = 1.0 / cth;
  tth = sth * inv_cth;
  phi = phi0 + (p + (q * sph + r * cph) * tth) * dt;
  theta = theta0 + (q * cph - r * sph) * dt;
  psi = psi0 + (q * sph + r * cph) * inv_cth * dt;
  sph = sin_poly(phi);
  cph = cos_poly(phi);
  sth = sin_poly(theta);
  cth = cos_poly(theta);
  vz_ned = (-sth * u + sph * cth * v) + cph * cth * w;
  z_ned = pl->z_ned[i] + vz_ned * dt;
  if (z_ned >= 0.0) { /* ground contact: height 0, downward motion stopped, level on its legs */
    z_ned = 0.0;
    if (vz_ned > 0.0) {
      w = 0.0;
      wd = 0.0;
      vz_ned = 0.0;
    }
    s2 = s2 > -G ? -G : s2;
    phi = theta = psi = 0.0;
    p = q = r = u = v = 0.0;
    sph = sth = sin_poly(0.0);     /* the cache's values of the level attitude */
    cph = cth = cos_poly(0.0);
  }
  sin_cos_keep(&trig[0], phi, sph, cph);
  sin_cos_keep(&trig[3], theta, sth, cth);
  spec[0] = s0;
  spec[1] = s1;
  spec[2] = s2;
  att[0] = phi;
  att[1] = theta;
  att[2] = psi;
  rt[0] = p;
  rt[1] = q;
  rt[2] = r;
  vel[0] = u;
  vel[1] = v;
  vel[2] = w;
  pl->z_ned[i] = z_ned;
  pl->w[i] = w;
  pl->wd[i] = wd;
  pl->acc_z[i] = s2;
  pl->z[i] = -z_ned;
  pl->vz[i] = -vz_ned;
  pl->omega[i] = (((o0 + o1) + o2) + o3) * 0.25;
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
  if (fc->world) {   /* the obstacle's wrench from the state before the step (sim/chain_world.py) */
    cworld_update_one(fc->world, i, pl->z[i], &fc->att[3 * i], &fc->omega4[4 * i]);
  }
  vehicle_step(fc, pl, i, cmd);
  if (fc->world) {
    cworld_advance_one(fc->world, i, &fc->att[3 * i], &fc->vel[3 * i]);
  }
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
