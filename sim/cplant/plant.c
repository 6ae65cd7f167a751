/*
 * plant.c -- the batched closed-loop vertical plant (see plant.h).
 *
 * Each function mirrors the numpy code named in its comment, operation by operation:
 * numpy's elementwise ufuncs are correctly rounded IEEE double operations, so the same
 * operations in the same order give the same bits. Clips are written as numpy's clip
 * ufunc behaves (x < lo ? lo : x, then > hi; NaN passes, -0.0 stays -0.0).
 */
#include <math.h>
#include <string.h>

#include "plant.h"
#include "aoa_obstacle_law.h"  /* the rendered module's (sim.extension's include path) */

#define G 9.81
#define MAX_PPRZ 9600.0
#define CLIMB 0
#define HOVER 1
#define THROTTLE 2

/* sim/vertical_loop.py constants */
#define ZDD_MIN (-2.0 * G)
#define ZDD_MAX (0.8 * G)
#define ERR_Z_MAX 10.0
#define ERR_ZD_MAX 10.0
#define SUM_ERR_MAX (2000000 / 256.0)
#define FF_MAX 8640.0
#define ADAPT_P0 0.1
#define ADAPT_Q 5e-5
#define ADAPT_R_HOVER 50.0
#define ADAPT_R_ZD 100.0
#define ADAPT_MIN_CMD (0.1 * MAX_PPRZ)
#define ADAPT_MAX_CMD (0.9 * MAX_PPRZ)
#define ADAPT_MAX_ACCEL 4.0
#define ADAPT_X_MIN (G / (0.75 * MAX_PPRZ))
#define ADAPT_X_MAX (G / (0.2 * MAX_PPRZ))

static inline double clip(double x, double lo, double hi)
{
  x = x < lo ? lo : x;
  return x > hi ? hi : x;
}

static inline double in_at(cplant_in_t a, long i)
{
  const char *p = a.data + i * a.stride;
  return a.is_float ? (double)*(const float *)p : *(const double *)p;
}

/* THROTTLE command t = throttle * MAX_PPRZ, in the input's precision as numpy's multiply */
static inline double throttle_cmd(cplant_in_t a, long i)
{
  const char *p = a.data + i * a.stride;
  if (a.is_float) {
    return (double)(*(const float *)p * 9600.0f);
  }
  return *(const double *)p * MAX_PPRZ;
}

/* the state arrays in memo-row order (plant.h CPLANT_MEMO_FIELDS: these, then mode) */
#define CPLANT_STATE(X) X(z) X(vz) X(acc_z) X(f_ext) X(z_ned) X(w) X(wd) X(omega) X(act_x1) X(act_x2) \
  X(act_y2) X(spd_y) X(spd_x1) X(spd_x2) X(spd_y2) X(z_ref) X(zd_ref) X(zdd_ref) X(z_sp) X(sum_err) X(x) X(p) X(cmd)
enum { ROW_Z, ROW_VZ, ROW_ACC_Z, ROW_F_EXT, ROW_MODE = CPLANT_MEMO_FIELDS - 1 };

static void save_row(const cplant_t *pl, long i, double *row)
{
  int k = 0;
#define SAVE(f) row[k++] = pl->f[i];
  CPLANT_STATE(SAVE)
#undef SAVE
  row[ROW_MODE] = (double)pl->mode[i];
}

static void load_row(cplant_t *pl, long i, const double *row)
{
  int k = 0;
#define LOAD(f) pl->f[i] = row[k++];
  CPLANT_STATE(LOAD)
#undef LOAD
  pl->mode[i] = (int64_t)row[ROW_MODE];
}

static void own_state(cplant_t *pl, long i, int leave);   /* the memo section below */

/* Eq 18 (sim/groundeffect.py Eq18Batch.evaluate):
   F_ext,z/m = -g (1 / (1 - (R/4z)^2 - sum_k coef_k z / (c2_k + 4 z^2)^1.5) - 1) + e,
   one term of the sum: */
static inline double eq18_term(double z4, double zc, double c2, double coef)
{
  double t = z4 + c2;
  t = t * sqrt(t);
  return zc / t * coef;
}

static inline double eq18(const cplant_t *pl, double z)
{
  double zc = z < pl->ge_zmin ? pl->ge_zmin : z;   /* clamped below the pole */
  double z4 = zc * zc;
  double out = 1.0 - pl->ge_c1 / z4;
  z4 = z4 * 4.0;
  out = out - eq18_term(z4, zc, pl->ge_c2[0], pl->ge_coef[0]);
  out = out - eq18_term(z4, zc, pl->ge_c2[1], pl->ge_coef[1]);
  out = out - eq18_term(z4, zc, pl->ge_c2[2], pl->ge_coef[2]);
  return -G / out + pl->ge_g_e;
}

double cplant_eq18(const cplant_t *pl, double z)
{
  return eq18(pl, z);
}

/* the task's world (sim/task_world.py TaskWorld.force): the ceiling's Eq 2 for a level hover,
   -g quad_gain (1 / (1 - R^2/K1 / (c + K2)^2) - 1), c clamped at c_min; the wall's signal
   amp exp(-(d - d_ref)/lam), d clamped at d_min; the C of both laws is the module's
   aoa_obstacle_law.h (the NPS glue evaluates the same) */
#define WORLD_GROUND 0
#define WORLD_CEILING 1
#define WORLD_WALL 2

static inline double force(const cplant_t *pl, double d)
{
  if (pl->world == WORLD_GROUND) {
    return eq18(pl, d);
  }
  if (pl->world == WORLD_CEILING) {
    return aoa_ceiling_law(d, pl->cl_r2_k1, pl->cl_k2, pl->cl_neg_g_gain, pl->cl_cmin);
  }
  return aoa_wall_law(d, pl->wl_dref, pl->wl_neg_inv_lam, pl->wl_dmin, pl->wl_amp);
}

double cplant_force(const cplant_t *pl, double d)
{
  return force(pl, d);
}

/* the NED height of distance d in the vertical plant (ground: -d, as before; ceiling: d - ceil_z) */
static inline double ned_of(const cplant_t *pl, double d)
{
  return pl->world == WORLD_CEILING ? d - pl->ceil_z : -d;
}

double cplant_hover_sp(const cplant_t *pl, double z_sp)
{
  return pl->world == WORLD_WALL ? z_sp : ned_of(pl, z_sp);
}

/* VerticalPlant.reset: hover_state, VerticalLoop.reset, VerticalDynamics.reset, SosFilter.reset */
void cplant_reset(cplant_t *pl, const int64_t *idx, long m, const double *z0)
{
  long j;
  for (j = 0; j < m; j++) {
    long i = (long)idx[j];
    double z = z0[j];
    double zn = ned_of(pl, z);
    double f = pl->airflow ? force(pl, z) : 0.0;
    /* hover_state: wd = g - thrust + F_ext = 0 */
    double thrust = G + f;
    double om = sqrt(thrust / pl->k4);
    double hc = thrust / pl->hover_den * MAX_PPRZ;
    double ff;
    /* loop: reference at (z, 0, 0), climb mode, adaptive estimate converged */
    pl->z_ref[i] = zn;
    pl->z_sp[i] = pl->world == WORLD_WALL ? z : zn;
    pl->zd_ref[i] = 0.0;
    pl->zdd_ref[i] = 0.0;
    pl->mode[i] = CLIMB;
    pl->p[i] = ADAPT_P0;
    pl->cmd[i] = hc;
    if (pl->adapt) {
      pl->x[i] = clip(G / hc, ADAPT_X_MIN, ADAPT_X_MAX);
      ff = G / pl->x[i];
      ff = ff > FF_MAX ? FF_MAX : ff;
    } else {
      pl->x[i] = pl->x_nominal;
      ff = pl->ff_nominal;
    }
    pl->sum_err[i] = pl->ki_pos ? clip(-(hc - ff) / pl->ki256, -SUM_ERR_MAX, SUM_ERR_MAX) : 0.0;
    pl->spd_y[i] = pl->spd_x1[i] = pl->spd_x2[i] = pl->spd_y2[i] = 0.0;
    /* dynamics: at rest, actuator filter at steady state */
    pl->z_ned[i] = zn;
    pl->w[i] = 0.0;
    pl->wd[i] = 0.0;
    pl->omega[i] = pl->act_x1[i] = pl->act_x2[i] = pl->act_y2[i] = om;
    pl->acc_z[i] = pl->world == WORLD_WALL ? -G : pl->neg_k4 * (om * om);
    pl->z[i] = z;
    pl->vz[i] = 0.0;
    pl->f_ext[i] = pl->airflow ? force(pl, z) : 0.0;
    if (pl->memo_len) {   /* row 0 is this reset at memo_z0; off any chain */
      int64_t *at = pl->memo_at + 4 * i;
      at[0] = z == pl->memo_z0 ? 0 : -1;
      at[1] = -1;
      at[2] = at[3] = 0;
    }
  }
}

/* guidance_v_adapt.c (VerticalLoop._adapt): 1-D Kalman filter on X = inv_m with the
   previous command; K quantised down to 1/4096 as Paparazzi's integer gain */
static inline void adapt(cplant_t *pl, long i, double zdd)
{
  double thrust = pl->cmd[i];
  double p = pl->p[i];
  double k, u, x;
  int ok = thrust >= ADAPT_MIN_CMD && thrust <= ADAPT_MAX_CMD && fabs(zdd) <= ADAPT_MAX_ACCEL;
  thrust = thrust < ADAPT_MIN_CMD ? ADAPT_MIN_CMD : thrust;
  p = p + (ok ? ADAPT_Q : 0.0);
  /* K = floor(4096 P / E) / 4096, E = P + 50 + 100 |zd_ref| */
  k = fabs(pl->zd_ref[i]) * ADAPT_R_ZD + ADAPT_R_HOVER + p;
  k = floor(p / k * 4096.0) * (1.0 / 4096.0);
  k = ok ? k : k * 0.0;
  /* P -= K P, capped at P0 */
  p = p - k * p;
  pl->p[i] = p > ADAPT_P0 ? ADAPT_P0 : p;
  /* X += K (X_meas - X), X_meas = (g - zdd) / thrust */
  x = pl->x[i];
  u = ((G - zdd) / thrust - x) * k;
  pl->x[i] = clip(x + u, ADAPT_X_MIN, ADAPT_X_MAX);
}

/* Paparazzi second-order low-pass section (filters/low_pass_filter.h, SosFilter.step) */
static inline double sos_step(const cplant_sos_t *c, double in, double *x1, double *x2, double *y1,
                              double *y2)
{
  double y = in * c->b0;
  y = y + *x1 * c->b1;
  y = y + *x2 * c->b0;
  y = y - *y1 * c->a0;
  y = y - *y2 * c->a1;
  *x2 = *x1;
  *x1 = in;
  *y2 = *y1;
  *y1 = y;
  return y;
}

/* VerticalLoop.run for vehicle i on the measured NED height, speed and acceleration;
   returns the throttle command (also in pl->cmd[i]) */
static inline double guidance(cplant_t *pl, long i, int64_t mode, double zd_sp, cplant_in_t throttle,
                              double z_ned, double w, double zdd_meas)
{
  double z_ref, zd_ref, zdd, ff, t, cmd;

  /* mode change (guidance_v_mode_changed, VerticalLoop.enter) */
  if (mode != pl->mode[i]) {
    pl->mode[i] = mode;
    pl->sum_err[i] = 0.0;
    pl->z_ref[i] = z_ned;
    pl->z_sp[i] = z_ned;
    pl->zd_ref[i] = mode == HOVER ? 0.0 : w;
    pl->zdd_ref[i] = 0.0;
  }
  if (pl->adapt) {
    adapt(pl, i, zdd_meas);
  }

  /* reference model (guidance_v_ref.c): integrate, then the new acceleration */
  z_ref = pl->z_ref[i] + pl->zd_ref[i] * pl->dt;
  zd_ref = pl->zd_ref[i] + pl->zdd_ref[i] * pl->dt;
  if (pl->authors) {
    zd_sp = clip(zd_sp, pl->zd_lo, pl->zd_hi);
  }
  zdd = (zd_ref - zd_sp) * pl->neg_inv_tau;
  if (mode == HOVER) {
    zdd = zd_ref * pl->ref_damp + (pl->z_sp[i] - z_ref) * pl->ref_omega2;
  }
  zdd = clip(zdd, ZDD_MIN, ZDD_MAX);
  {
    int lo = zd_ref <= pl->zd_lo, hi = zd_ref >= pl->zd_hi;
    if (lo) {
      zd_ref = pl->zd_lo;
    }
    if (hi) {
      zd_ref = pl->zd_hi;
    }
    if ((lo && zdd < 0) || (hi && zdd > 0)) {
      zdd = 0.0;
    }
  }
  pl->z_ref[i] = z_ref;
  pl->zd_ref[i] = zd_ref;
  pl->zdd_ref[i] = zdd;

  /* feed-forward (g - zdd_ref) / inv_m, bounded to 0.9 MAX_PPRZ */
  ff = G - zdd;
  ff = pl->adapt ? ff / pl->x[i] : ff * pl->inv_x_nominal;
  ff = clip(ff, 0.0, FF_MAX);

  /* feedback -8 KD e_zd - 2 KP e_z - KI/256 sum(e_z); the authors' D acts on filtered speed */
  t = pl->authors ? sos_step(&pl->spd, w, &pl->spd_x1[i], &pl->spd_x2[i], &pl->spd_y[i], &pl->spd_y2[i]) : w;
  t = clip(zd_ref - t, -ERR_ZD_MAX, ERR_ZD_MAX);
  cmd = ff + t * pl->neg_kd8;
  if (pl->pi) {
    double s;
    t = clip(z_ref - z_ned, -ERR_Z_MAX, ERR_Z_MAX);
    s = clip(pl->sum_err[i] + t, -SUM_ERR_MAX, SUM_ERR_MAX);
    pl->sum_err[i] = s;
    cmd = cmd + t * pl->neg_kp2;
    cmd = cmd + s * pl->neg_ki256;
  }
  cmd = clip(cmd, 0.0, MAX_PPRZ);
  if (mode == THROTTLE) {
    cmd = clip(throttle_cmd(throttle, i), 0.0, MAX_PPRZ);
  }
  pl->cmd[i] = cmd;
  return cmd;
}

/* the true vehicle for one tick at throttle command cmd (VerticalPlant.step after the loop) */
static inline void dynamics(cplant_t *pl, long i, double cmd)
{
  double z_ned = pl->z_ned[i], w = pl->w[i];
  double om_cmd, om, acc, wd;

  /* ThrottleMap.omega: omega = omega_max sqrt(cmd / 9600), capped at rpm_max */
  om_cmd = sqrt(cmd) * pl->map_scale;
  om_cmd = om_cmd > pl->omega_cap ? pl->omega_cap : om_cmd;

  /* VerticalDynamics.step: actuator Butterworth2, then Eq 5 z row in level flight,
     wd = g - sum k/m omega^2 + F_ext,z/m - kD w|w|, semi-implicit Euler */
  om = sos_step(&pl->act, om_cmd, &pl->act_x1[i], &pl->act_x2[i], &pl->omega[i], &pl->act_y2[i]);
  acc = om * om * pl->neg_k4;
  if (pl->inflow != 0.0) {   /* full chain: thrust per omega^2 grows in descent (sim/fullchain.py) */
    acc = acc * (w * pl->inflow + 1.0);
  }
  if (pl->airflow) {
    acc = acc + pl->f_ext[i];
  }
  acc = acc - fabs(w) * w * pl->kd_z;
  wd = acc + G;
  w = w + wd * pl->dt;
  z_ned = z_ned + w * pl->dt;

  /* ground contact (VerticalPlant._ground): height clamped at 0, downward motion stopped */
  if (z_ned >= 0.0) {
    z_ned = 0.0;
    if (w > 0.0) {
      w = 0.0;
      wd = 0.0;
    }
    acc = acc > -G ? -G : acc;   /* np.minimum(acc, -g) */
  }
  if (pl->world == WORLD_CEILING) {
    /* ceiling contact (VerticalPlant.ceiling_contact): height clamped at ceil_z, upward motion stopped */
    if (z_ned <= -pl->ceil_z) {
      z_ned = -pl->ceil_z;
      if (w < 0.0) {
        w = 0.0;
        wd = 0.0;
      }
    }
    pl->acc_z[i] = acc;
    pl->wd[i] = wd;
    pl->w[i] = w;
    pl->z_ned[i] = z_ned;
    pl->z[i] = z_ned + pl->ceil_z;   /* the distance below the ceiling, and its rate */
    pl->vz[i] = w;
    return;
  }
  pl->acc_z[i] = acc;
  pl->wd[i] = wd;
  pl->w[i] = w;
  pl->z_ned[i] = z_ned;
  pl->z[i] = -z_ned;
  pl->vz[i] = -w;
}

/* the wall world's tick (VerticalPlant._wall_step): distance d = z, its rate v = vz; the speed
   set-point vz_sp (CLIMB), a P loop on the distance held since HOVER was entered (z_sp), 0 else;
   v' = (v_sp - v) / tau + push f_ext, semi-implicit Euler; a contact stops at the wall */
static inline void wall_step(cplant_t *pl, long i, int64_t mode, double vz_sp)
{
  double d = pl->z[i], v = pl->vz[i], v_sp = 0.0, a;
  if (mode != pl->mode[i]) {
    pl->mode[i] = mode;
    pl->z_sp[i] = d;
  }
  if (mode == CLIMB) {
    v_sp = vz_sp;
  } else if (mode == HOVER) {
    v_sp = (pl->z_sp[i] - d) * pl->wl_kp;
  }
  a = (v_sp - v) * pl->wl_inv_tau;
  a = a + pl->f_ext[i] * pl->wl_push;
  v = v + a * pl->dt;
  d = d + v * pl->dt;
  if (d <= 0.0) {
    d = 0.0;
    v = v < 0.0 ? 0.0 : v;
  }
  pl->wd[i] = a;
  pl->z[i] = d;
  pl->vz[i] = v;
}

/* VerticalPlant.step for vehicle i: the loop on the true state, then the dynamics */
static inline void step_one(cplant_t *pl, long i, int64_t mode, double zd_sp, cplant_in_t throttle)
{
  if (pl->world != WORLD_GROUND) {
    if (pl->world == WORLD_WALL) {
      wall_step(pl, i, mode, -zd_sp);
      return;
    }
    zd_sp = -zd_sp;   /* ceiling: away from it is down, NED + */
  }
  dynamics(pl, i, guidance(pl, i, mode, zd_sp, throttle, pl->z_ned[i], pl->w[i], pl->wd[i]));
}

double cplant_guidance(cplant_t *pl, long i, int64_t mode, double zd_sp, const cplant_in_t *throttle,
                       double z_ned, double zd_ned, double zdd_ned)
{
  own_state(pl, i, 1);
  return guidance(pl, i, mode, zd_sp, *throttle, z_ned, zd_ned, zdd_ned);
}

void cplant_dynamics(cplant_t *pl, long i, double cmd)
{
  own_state(pl, i, 1);
  dynamics(pl, i, cmd);
  if (pl->airflow) {
    pl->f_ext[i] = force(pl, pl->z[i]);
  }
}

/* ---- the trajectory memo (plant.h): the descent, and the chains that leave it ---------- */

enum { CH_Z, CH_VZ, CH_ACC_Z, CH_F_EXT, CH_MODE, CH_CMD_MODE, CH_CMD_VZ, CH_CMD_THR, CH_CMD_F32 };

/* a command as cplant_step_one gets it; the throttle only counts in THROTTLE mode */
typedef struct {
  int64_t mode;
  double vz, thr;   /* vz_sp (up); the throttle input's element, as stored (a float widened) */
  int f32;
} command_t;

static inline command_t command_of(int64_t mode, double vz_sp, const cplant_in_t *throttle, long i)
{
  command_t c = {mode, vz_sp, 0.0, 0};
  if (mode == THROTTLE) {
    const char *p = throttle->data + i * throttle->stride;
    c.f32 = throttle->is_float;
    c.thr = c.f32 ? (double)*(const float *)p : *(const double *)p;
  }
  return c;
}

static inline int same_command(const double *node, command_t c)
{
  return (int64_t)node[CH_CMD_MODE] == c.mode && memcmp(&node[CH_CMD_VZ], &c.vz, sizeof c.vz) == 0 &&
         (c.mode != THROTTLE || (memcmp(&node[CH_CMD_THR], &c.thr, sizeof c.thr) == 0 &&
                                 (int)node[CH_CMD_F32] == c.f32));
}

static inline double *chain_node(const cplant_t *pl, int64_t c, int64_t k)
{
  return pl->chain + (c * pl->chain_nodes + k) * CPLANT_CHAIN_FIELDS;
}

/* what a tick reads, from a descent row or a chain node */
static inline void show(cplant_t *pl, long i, const double *z_vz_acc_f, int64_t mode)
{
  pl->z[i] = z_vz_acc_f[0];
  pl->vz[i] = z_vz_acc_f[1];
  pl->acc_z[i] = z_vz_acc_f[2];
  pl->f_ext[i] = z_vz_acc_f[3];
  pl->mode[i] = mode;
}

/* one tick of vehicle i on its own state arrays */
static inline void step_own(cplant_t *pl, long i, command_t c, const cplant_in_t *throttle)
{
  step_one(pl, i, c.mode, -c.vz, *throttle);
  if (pl->airflow) {
    pl->f_ext[i] = force(pl, pl->z[i]);
  }
}

/* vehicle i's full state at depth k of chain c: its descent row, then the chain's k commands */
static void rebuild(cplant_t *pl, long i, int64_t c, int64_t k)
{
  int64_t j;
  load_row(pl, i, pl->memo + pl->chain_root[c] * CPLANT_MEMO_FIELDS);
  for (j = 0; j < k; j++) {
    const double *nd = chain_node(pl, c, j);
    const float thr32 = (float)nd[CH_CMD_THR];
    const command_t cmd = {(int64_t)nd[CH_CMD_MODE], nd[CH_CMD_VZ], nd[CH_CMD_THR], (int)nd[CH_CMD_F32]};
    const cplant_in_t thr = {cmd.f32 ? (const char *)&thr32 : (const char *)&nd[CH_CMD_THR], 0, cmd.f32};
    step_own(pl, i, cmd, &thr);
  }
}

/* vehicle i's state arrays made current: a descent row or chain node written out; leave: it also
   leaves the memo (its arrays are about to be written by someone else) */
static void own_state(cplant_t *pl, long i, int leave)
{
  int64_t *at;
  if (!pl->memo_len) {
    return;
  }
  at = pl->memo_at + 4 * i;
  if (at[0] >= 0) {
    load_row(pl, i, pl->memo + at[0] * CPLANT_MEMO_FIELDS);
  } else if (at[1] >= 0 && !at[3]) {
    rebuild(pl, i, at[1], at[2]);
  }
  if (leave) {
    at[0] = at[1] = -1;
    at[2] = at[3] = 0;
  }
}

void cplant_step_one(cplant_t *pl, long i, int64_t mode, double vz_sp, const cplant_in_t *throttle)
{
  const command_t c = command_of(mode, vz_sp, throttle, i);
  int64_t *at = pl->memo_len ? pl->memo_at + 4 * i : NULL;
  if (at && at[0] >= 0) {                         /* on the descent */
    const int64_t t = at[0];
    int64_t ch;
    if (mode == CLIMB && memcmp(&vz_sp, &pl->memo_vz, sizeof vz_sp) == 0 && t + 1 < pl->memo_len) {
      at[0] = t + 1;
      show(pl, i, pl->memo + (t + 1) * CPLANT_MEMO_FIELDS, CLIMB);
      return;
    }
    ch = pl->chain_of_row[t];                     /* leaves it: along its chain, if recorded */
    if (ch >= 0 && pl->chain_len[ch] > 0 && same_command(chain_node(pl, ch, 0), c)) {
      const double *nd = chain_node(pl, ch, 0);
      at[0] = -1;
      at[1] = ch;
      at[2] = 1;
      show(pl, i, nd, (int64_t)nd[CH_MODE]);
      return;
    }
    load_row(pl, i, pl->memo + t * CPLANT_MEMO_FIELDS);
    at[0] = -1;
    if (ch < 0 && pl->n_chains < pl->chain_max) {  /* the first to leave from row t records its chain */
      ch = pl->n_chains++;
      pl->chain_of_row[t] = ch;
      pl->chain_root[ch] = t;
      pl->chain_len[ch] = 0;
      at[1] = ch;
      at[2] = 0;
      at[3] = 1;
    }
  } else if (at && at[1] >= 0 && !at[3]) {        /* following a chain */
    const int64_t ch = at[1], k = at[2];
    if (k < pl->chain_len[ch] && same_command(chain_node(pl, ch, k), c)) {
      const double *nd = chain_node(pl, ch, k);
      at[2] = k + 1;
      show(pl, i, nd, (int64_t)nd[CH_MODE]);
      return;
    }
    rebuild(pl, i, ch, k);                        /* off it: stepped from here on */
    at[1] = -1;
    at[2] = 0;
  }
  step_own(pl, i, c, throttle);
  if (at && at[3]) {                              /* recording: this tick is the chain's next node */
    const int64_t ch = at[1], k = at[2];
    if (k == pl->chain_len[ch] && k < pl->chain_nodes) {
      double *nd = chain_node(pl, ch, k);
      nd[CH_Z] = pl->z[i];
      nd[CH_VZ] = pl->vz[i];
      nd[CH_ACC_Z] = pl->acc_z[i];
      nd[CH_F_EXT] = pl->f_ext[i];
      nd[CH_MODE] = (double)pl->mode[i];
      nd[CH_CMD_MODE] = (double)c.mode;
      nd[CH_CMD_VZ] = c.vz;
      nd[CH_CMD_THR] = c.thr;
      nd[CH_CMD_F32] = c.f32;
      pl->chain_len[ch] = k + 1;
      at[2] = k + 1;
    } else {
      at[1] = -1;
      at[2] = at[3] = 0;
    }
  }
}

void cplant_memo_build(cplant_t *pl, double *memo, long len, int64_t *memo_at, double z0, double vz_sp,
                       double *chain, long chain_max, long chain_nodes, int64_t *chain_len, int64_t *chain_root,
                       int64_t *chain_of_row)
{
  double keep[CPLANT_MEMO_FIELDS];
  const double th = 0.0;
  const cplant_in_t none = {(const char *)&th, 0, 0};   /* CLIMB reads no throttle */
  const int64_t zero = 0;
  long t;
  pl->memo_len = 0;       /* off while it is built */
  save_row(pl, 0, keep);
  cplant_reset(pl, &zero, 1, &z0);
  for (t = 0; t < len; t++) {
    save_row(pl, 0, memo + t * CPLANT_MEMO_FIELDS);
    cplant_step_one(pl, 0, CLIMB, vz_sp, &none);
    chain_of_row[t] = -1;
  }
  load_row(pl, 0, keep);
  for (t = 0; t < pl->n; t++) {
    memo_at[4 * t] = memo_at[4 * t + 1] = -1;
    memo_at[4 * t + 2] = memo_at[4 * t + 3] = 0;
  }
  pl->memo = memo;
  pl->memo_at = memo_at;
  pl->memo_z0 = z0;
  pl->memo_vz = vz_sp;
  pl->chain = chain;
  pl->chain_max = chain_max;
  pl->chain_nodes = chain_nodes;
  pl->chain_len = chain_len;
  pl->chain_root = chain_root;
  pl->chain_of_row = chain_of_row;
  pl->n_chains = 0;
  pl->memo_len = len;
}

void cplant_memo_release(cplant_t *pl)
{
  long i;
  for (i = 0; i < pl->n; i++) {
    own_state(pl, i, 1);
  }
}

void cplant_memo_sync(cplant_t *pl)
{
  long i;
  for (i = 0; i < pl->n; i++) {
    own_state(pl, i, 0);
  }
}

void cplant_step(cplant_t *pl, const int64_t *mode, const cplant_in_t *vz_sp, const cplant_in_t *throttle)
{
  const cplant_in_t vz = *vz_sp, thr = *throttle;
  long i;
  for (i = 0; i < pl->n; i++) {
    own_state(pl, i, 1);
    step_one(pl, i, mode[i], -in_at(vz, i), thr);
  }
  /* Eq 18 at the new heights, for the next tick (a separate, branch-free loop) */
  if (pl->airflow && pl->world != WORLD_GROUND) {
    for (i = 0; i < pl->n; i++) {
      pl->f_ext[i] = force(pl, pl->z[i]);
    }
  } else if (pl->airflow) {
    const cplant_t c = *pl;
    double *restrict f = pl->f_ext;
    const double *restrict z = pl->z;
    for (i = 0; i < c.n; i++) {
      f[i] = eq18(&c, z[i]);
    }
  }
}
