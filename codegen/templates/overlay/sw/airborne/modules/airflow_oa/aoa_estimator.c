/*
 * aoa_estimator.c -- external vertical force per unit mass (section III.B).
 * Every raw signal through its own Butterworth4 (filters.imu_cutoff, III.C;
 * coefficients in aoa_config.h), then Eq 12; Eq 10 rotor-gain initialisation during INIT; or the injected
 * state signal (paper mode). Copied by codegen; do not edit.
 *
 * Each filter runs on the signal minus its first sample x0 and x0 is added
 * back: the same output as Paparazzi's filter started at x0 (its DC gain is 1),
 * but the float rounding scales with the deviation, not with e.g. 7700 rpm.
 */
#include "aoa_core.h"
#include "aoa_filters.h"

/* a non-finite or absurd input is replaced by the previous input of its filter
   (NaN fails both comparisons, +-inf one of them) */
static inline aoa_real aoa_est_clean(aoa_real x, aoa_real prev)
{
  return (x < AOA_SIGNAL_MAX && x > -AOA_SIGNAL_MAX) ? x : prev;
}

void aoa_est_init(aoa_t *m)
{
  uint32_t i;
  for (i = 0; i < AOA_N_SIG; i++) {
    aoa_lp4_init(&m->filt[i], 0.0f);
    m->sig_f[i] = 0.0f;
  }
  m->est_primed = 0;
  m->k_over_m = AOA_K_OVER_M;
  m->km_sum = 0.0f;
  m->km_comp = 0.0f;
  m->km_count = 0;
  m->init_ticks = 0;
  m->f_inject_hold = 0.0f;
  m->f_ext_z = 0.0f;
}

aoa_real aoa_est_step(aoa_t *m, const aoa_sensors_t *in)
{
  aoa_real raw[AOA_N_SIG];
  aoa_real *f = m->sig_f;
  aoa_real om, sum_om2, drag, fz = 0.0f;
  uint32_t i;

  if (m->inject) {  /* paper mode: the state signal is given, the filters are not needed */
    aoa_real x = in->f_ext_inject;
    if (x < AOA_SIGNAL_MAX && x > -AOA_SIGNAL_MAX) {  /* not NaN, not +-inf */
      m->f_inject_hold = x;
    }
    m->f_ext_z = m->f_inject_hold;
    return m->f_ext_z;
  }
  raw[AOA_SIG_ACC_X] = in->acc_x;
  raw[AOA_SIG_ACC_Y] = in->acc_y;
  raw[AOA_SIG_ACC_Z] = in->acc_z;
  raw[AOA_SIG_P] = in->p;
  raw[AOA_SIG_Q] = in->q;
  raw[AOA_SIG_R] = in->r;
  raw[AOA_SIG_U] = in->u;
  raw[AOA_SIG_V] = in->v;
  raw[AOA_SIG_W] = in->w;
  raw[AOA_SIG_RPM_1] = in->rpm[0];
  raw[AOA_SIG_RPM_2] = in->rpm[1];
  raw[AOA_SIG_RPM_3] = in->rpm[2];
  raw[AOA_SIG_RPM_4] = in->rpm[3];
  if (!m->est_primed) {  /* filters start at the first sample (no start transient) */
    for (i = 0; i < AOA_N_SIG; i++) {
      m->sig_x0[i] = aoa_est_clean(raw[i], 0.0f);
      m->sig_prev[i] = m->sig_x0[i];
      aoa_lp4_init(&m->filt[i], 0.0f);
    }
    m->est_primed = 1;
  }
  for (i = 0; i < AOA_N_SIG; i++) {
    aoa_real x = aoa_est_clean(raw[i], m->sig_prev[i]);
    m->sig_prev[i] = x;
    f[i] = aoa_lp4_update(&m->filt[i], x - m->sig_x0[i]) + m->sig_x0[i];
  }

  /* sum_i omega_i^2, omega = rpm 2 pi / 60 */
  om = f[AOA_SIG_RPM_1] * AOA_RPM_TO_RAD;
  sum_om2 = om * om;
  om = f[AOA_SIG_RPM_2] * AOA_RPM_TO_RAD;
  sum_om2 = sum_om2 + om * om;
  om = f[AOA_SIG_RPM_3] * AOA_RPM_TO_RAD;
  sum_om2 = sum_om2 + om * om;
  om = f[AOA_SIG_RPM_4] * AOA_RPM_TO_RAD;
  sum_om2 = sum_om2 + om * om;

  {
    /* Eq 12: F_ext,z/m = wd_hat + p v - q u + (k/m) sum omega^2 - F_drag,z/m,
       F_drag,z/m = -kD_z w^2 if w > 0 (descending) else +kD_z w^2 */
    aoa_real wf = f[AOA_SIG_W];
    drag = AOA_KD_Z * wf * wf;
    if (wf > 0.0f) {
      drag = -drag;
    }
    fz = f[AOA_SIG_ACC_Z] + f[AOA_SIG_P] * f[AOA_SIG_V] - f[AOA_SIG_Q] * f[AOA_SIG_U]
         + m->k_over_m * sum_om2 - drag;
  }
  if (m->phase == AOA_PHASE_INIT && m->init_ticks < AOA_INIT_TICKS) {
    /* Eq 10: k/m = (-wd_hat - p v + q u) / sum_i omega_i^2, mean over the window */
    if (sum_om2 > 0.0f) {
      aoa_real ratio = (-f[AOA_SIG_ACC_Z] - f[AOA_SIG_P] * f[AOA_SIG_V] + f[AOA_SIG_Q] * f[AOA_SIG_U]) / sum_om2;
      aoa_real y = ratio - m->km_comp;  /* Kahan summation */
      aoa_real t = m->km_sum + y;
      m->km_comp = (t - m->km_sum) - y;
      m->km_sum = t;
      m->km_count++;
    }
    m->init_ticks++;
    if (m->init_ticks == AOA_INIT_TICKS && m->km_count > 0u) {  /* used from the next tick */
      aoa_real km = m->km_sum / (aoa_real)m->km_count;
      if (AOA_FINITE(km) && km > 0.0f) {
        m->k_over_m = km;
      }
    }
  }

  m->f_ext_z = fz;
  return fz;
}
