/*
 * aoa_estimator.c -- external forces and torques per unit mass / inertia (section III.B).
 * Every raw signal through its own Butterworth4 (filters.imu_cutoff, III.C;
 * coefficients in aoa_config.h), then Eq 12 (F_ext,z), Eq 13-14 (F_ext,x, F_ext,y) and Eq 15-17
 * (torques per inertia, the rate derivatives by the difference of the filtered rates); Eq 10
 * rotor-gain initialisation during INIT; or the injected state signal (paper mode). The actor's
 * state signal is one of them, AOA_STATE_SIGNAL. Copied by codegen; do not edit.
 *
 * Each filter runs on the signal minus its first good sample x0 and x0 is
 * added back: the same output as Paparazzi's filter started at x0 (its DC
 * gain is 1), but the float rounding scales with the deviation, not with e.g.
 * 7700 rpm. A bad sample (not a number inside +-AOA_SIGNAL_MAX, or a rotor
 * speed <= 0 rpm) is replaced by the last good one of its signal, and a filter
 * starts only at its signal's first good sample (reading 0 until then), so a
 * NaN or a 0 rpm first tick causes no start transient (docs/sensor_checks.md;
 * Python reference sim/estimator.py).
 *
 * The fixed core (AOA_FIXED, docs/fixed_point.md): each filter's state in its signal's format
 * AOA_QF_*, omega = rpm 2 pi / 60 in Q AOA_QR, sum omega^2 in Q AOA_QOM2, k/m in Q AOA_QKM (their
 * product in int64); Eq 10's ratio an int64 division (no float), its mean an exact int64 sum.
 * It computes Eq 12 only (Eq 13-17 read 0, AOA_STATE_SIGNAL must be 0): the Cortex-M budget.
 */
#include "aoa_core.h"
#include "aoa_filters.h"

/* a good sample: a number inside +-AOA_SIGNAL_MAX (NaN fails both comparisons,
   +-inf one of them), and for a rotor speed > 0 rpm */
static inline uint8_t aoa_est_good(aoa_real x, uint32_t i)
{
  aoa_real lo = i >= (uint32_t)AOA_SIG_RPM_1 ? AOA_R(0.0f) : -AOA_SIGNAL_MAX;
  return (uint8_t)(x < AOA_SIGNAL_MAX && x > lo);
}

/* the signals of Eq 10: acc_z, p, q, u, v, rpm_1..4 */
#define AOA_EQ10_SIGS ((1u << AOA_SIG_ACC_Z) | (1u << AOA_SIG_P) | (1u << AOA_SIG_Q) | (1u << AOA_SIG_U) | \
                       (1u << AOA_SIG_V) | (1u << AOA_SIG_RPM_1) | (1u << AOA_SIG_RPM_2) | \
                       (1u << AOA_SIG_RPM_3) | (1u << AOA_SIG_RPM_4))

#if AOA_FIXED
/* each signal's input format (the rotor speeds have their own) and its filter state's (AOA_SIG_ order) */
static const uint8_t aoa_qin[AOA_N_SIG] = {AOA_QR, AOA_QR, AOA_QR, AOA_QR, AOA_QR, AOA_QR, AOA_QR, AOA_QR, AOA_QR,
                                           AOA_QRPM, AOA_QRPM, AOA_QRPM, AOA_QRPM};
static const uint8_t aoa_qf[AOA_N_SIG] = {AOA_QF_ACC_X, AOA_QF_ACC_Y, AOA_QF_ACC_Z, AOA_QF_P, AOA_QF_Q, AOA_QF_R,
                                          AOA_QF_U, AOA_QF_V, AOA_QF_W, AOA_QF_RPM_1, AOA_QF_RPM_2,
                                          AOA_QF_RPM_3, AOA_QF_RPM_4};
#define AOA_KM_OF(x) AOA_Q_OF(x, AOA_QKM)
#define AOA_K_OVER_M_INIT AOA_KM_OF(AIRFLOW_OA_K_OVER_M)
#define AOA_RPM_TO_RAD_Q AOA_Q_OF(AOA_RPM_TO_RAD, 30)  /* 2 pi / 60 in Q30 */
#else
#define AOA_K_OVER_M_INIT AOA_K_OVER_M
#endif

#if AOA_FIXED && AIRFLOW_OA_STATE_SIGNAL != 0
#error "the fixed core computes Eq 12 only: AIRFLOW_OA_STATE_SIGNAL must be 0 (F_ext,z/m)"
#endif
#if AIRFLOW_OA_STATE_SIGNAL > 5
#error "AIRFLOW_OA_STATE_SIGNAL: 0 F_ext,z, 1 F_ext,x, 2 F_ext,y, 3 tau_x, 4 tau_y, 5 tau_z"
#endif

void aoa_est_init(aoa_t *m)
{
  uint32_t i;
  for (i = 0; i < AOA_N_SIG; i++) {
    aoa_lp4_init(&m->filt[i], AOA_R(0.0f));
    m->sig_f[i] = AOA_R(0.0f);
  }
  m->sig_primed = 0u;
  m->k_over_m = AOA_K_OVER_M_INIT;
  m->km_default = 0;
  m->km_sum = 0;
  m->km_comp = 0;
  m->km_count = 0;
  m->init_ticks = 0;
  m->f_ext_z = AOA_R(0.0f);
  m->f_ext_x = AOA_R(0.0f);
  m->f_ext_y = AOA_R(0.0f);
  m->tau_x = AOA_R(0.0f);
  m->tau_y = AOA_R(0.0f);
  m->tau_z = AOA_R(0.0f);
#if !AOA_FIXED
  m->rate_prev[0] = m->rate_prev[1] = m->rate_prev[2] = 0.0f;
  m->rate_have = 0u;
#endif
  m->state_sig = AOA_R(0.0f);
}

#if !AOA_FIXED
/* Eq 13-17 from this tick's filtered signals f and the rotor gain k (every rotor alike, Eq 10):
   F_drag/m = -kD v|v| per axis; pd = (p_f[t] - p_f[t-1]) * freq, 0 on the estimator's first tick */
static void aoa_est_eq13_17(aoa_t *m, const aoa_real *f)
{
  aoa_real om, o1, o2, o3, o4, pd = 0.0f, qd = 0.0f, rd = 0.0f;
  aoa_real u = f[AOA_SIG_U], v = f[AOA_SIG_V], w = f[AOA_SIG_W];
  aoa_real p = f[AOA_SIG_P], q = f[AOA_SIG_Q], r = f[AOA_SIG_R];
  aoa_real au = u < 0.0f ? -u : u, av = v < 0.0f ? -v : v;
  om = f[AOA_SIG_RPM_1] * AOA_RPM_TO_RAD;
  o1 = om * om;
  om = f[AOA_SIG_RPM_2] * AOA_RPM_TO_RAD;
  o2 = om * om;
  om = f[AOA_SIG_RPM_3] * AOA_RPM_TO_RAD;
  o3 = om * om;
  om = f[AOA_SIG_RPM_4] * AOA_RPM_TO_RAD;
  o4 = om * om;
  if (m->rate_have) {
    pd = (p - m->rate_prev[0]) * (aoa_real)AOA_FREQ;
    qd = (q - m->rate_prev[1]) * (aoa_real)AOA_FREQ;
    rd = (r - m->rate_prev[2]) * (aoa_real)AOA_FREQ;
  }
  m->rate_prev[0] = p;
  m->rate_prev[1] = q;
  m->rate_prev[2] = r;
  m->rate_have = 1u;
  m->f_ext_x = f[AOA_SIG_ACC_X] + q * w - r * v + AOA_KD_X * u * au;                        /* Eq 13 */
  m->f_ext_y = f[AOA_SIG_ACC_Y] + r * u - p * w + AOA_KD_Y * v * av;                        /* Eq 14 */
  m->tau_x = pd - m->k_over_m * (((o1 - o2) - o3) + o4) * AOA_ROLL_ARM_GAIN;                 /* Eq 15 */
  m->tau_y = qd - m->k_over_m * (((o1 + o2) - o3) - o4) * AOA_PITCH_ARM_GAIN;                /* Eq 16 */
  m->tau_z = rd + AOA_L_OVER_IZZ * (((o1 - o2) + o3) - o4);                                  /* Eq 17 */
}
#endif

/* the actor's state signal of this tick (AOA_STATE_SIGNAL) */
static aoa_real aoa_est_signal(const aoa_t *m)
{
  switch (AOA_STATE_SIGNAL) {
    case 1u: return m->f_ext_x;
    case 2u: return m->f_ext_y;
    case 3u: return m->tau_x;
    case 4u: return m->tau_y;
    case 5u: return m->tau_z;
    default: return m->f_ext_z;
  }
}

aoa_real aoa_est_step(aoa_t *m, const aoa_sensors_t *in)
{
  aoa_real raw[AOA_N_SIG];
  aoa_real *f = m->sig_f;
#if AOA_FIXED
  int64_t sum_om2 = 0;
  aoa_real drag, fz = 0;
#else
  aoa_real om, sum_om2, drag, fz = 0.0f;
#endif
  uint32_t i, good = 0u;

  if (m->inject) {  /* paper mode: the state signal is given, the filters are not needed;
                       an unknown one (NaN, inf, absurd) is kept as it is: aoa_bin puts it in bin 0 */
    m->f_ext_z = in->f_ext_inject;
    m->state_sig = in->f_ext_inject;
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
  for (i = 0; i < AOA_N_SIG; i++) {
    uint32_t bit = 1u << i;
    if (aoa_est_good(raw[i], i)) {
      good |= bit;
      if (!(m->sig_primed & bit)) {  /* the filter starts at its first good sample */
        m->sig_x0[i] = raw[i];
        aoa_lp4_init(&m->filt[i], AOA_R(0.0f));
        m->sig_primed |= bit;
      }
      m->sig_prev[i] = raw[i];
    }
    if (m->sig_primed & bit) {  /* a bad sample: the last good one is held */
#if AOA_FIXED  /* the deviation into the filter's format and back */
      aoa_real dx = aoa_q_conv(AOA_SUB(m->sig_prev[i], m->sig_x0[i]), aoa_qin[i], aoa_qf[i]);
      f[i] = AOA_ADD(aoa_q_conv(aoa_lp4_update(&m->filt[i], dx), aoa_qf[i], aoa_qin[i]), m->sig_x0[i]);
#else
      f[i] = aoa_lp4_update(&m->filt[i], m->sig_prev[i] - m->sig_x0[i]) + m->sig_x0[i];
#endif
    } else {
      f[i] = AOA_R(0.0f);
    }
  }

#if AOA_FIXED
  /* sum_i omega_i^2, omega = rpm 2 pi / 60 (Q AOA_QRPM), omega^2 in Q 2 AOA_QRPM, the sum to Q AOA_QOM2 */
  for (i = AOA_SIG_RPM_1; i <= AOA_SIG_RPM_4; i++) {
    int64_t om = aoa_q_mul(f[i], AOA_RPM_TO_RAD_Q, 30u);
    sum_om2 += om * om;
  }
  sum_om2 = aoa_q_rshift(sum_om2, 2u * AOA_QRPM - AOA_QOM2);
  {
    /* Eq 12 as below; (k/m) sum omega^2: Q AOA_QKM times Q AOA_QOM2, to Q AOA_QR */
    aoa_real wf = f[AOA_SIG_W];
    drag = AOA_MUL(AOA_MUL(AOA_KD_Z, wf), wf);
    if (wf > 0) {
      drag = -drag;
    }
    fz = AOA_ADD(f[AOA_SIG_ACC_Z], AOA_MUL(f[AOA_SIG_P], f[AOA_SIG_V]));
    fz = AOA_SUB(fz, AOA_MUL(f[AOA_SIG_Q], f[AOA_SIG_U]));
    fz = AOA_ADD(fz, aoa_q_sat(aoa_q_rshift((int64_t)m->k_over_m * sum_om2, AOA_QKM + AOA_QOM2 - AOA_QR)));
    fz = AOA_SUB(fz, drag);
  }
  if (m->phase == AOA_PHASE_INIT && m->init_ticks < AOA_INIT_TICKS) {
    /* Eq 10 as below: the ratio in Q AOA_QKM by an exact int64 division (aoa_q_div), its mean an exact int64 sum */
    if (m->init_ticks >= AOA_INIT_SETTLE_TICKS && (good & AOA_EQ10_SIGS) == AOA_EQ10_SIGS && sum_om2 > 0) {
      int64_t num = (int64_t)AOA_SUB(AOA_SUB(-f[AOA_SIG_ACC_Z], AOA_MUL(f[AOA_SIG_P], f[AOA_SIG_V])),
                                     -AOA_MUL(f[AOA_SIG_Q], f[AOA_SIG_U]));
      const int64_t lim = (int64_t)1 << (62 - (AOA_QKM + AOA_QOM2 - AOA_QR));  /* the shift stays in int64 */
      num = num > lim ? lim : (num < -lim ? -lim : num);
      m->km_sum += aoa_q_sat(aoa_q_div(num * ((int64_t)1 << (AOA_QKM + AOA_QOM2 - AOA_QR)), sum_om2));
      m->km_count++;
    }
    m->init_ticks++;
    if (m->init_ticks == AOA_INIT_TICKS) {  /* used from the next tick */
      int32_t km = m->km_count > 0u ? (int32_t)aoa_q_div(m->km_sum, (int64_t)m->km_count) : 0;
      if (2u * m->km_count >= AOA_INIT_TICKS - AOA_INIT_SETTLE_TICKS &&
          km >= AOA_KM_OF((double)AIRFLOW_OA_K_OVER_M * (1.0 - (double)AIRFLOW_OA_K_OVER_M_TOL)) &&
          km <= AOA_KM_OF((double)AIRFLOW_OA_K_OVER_M * (1.0 + (double)AIRFLOW_OA_K_OVER_M_TOL))) {
        m->k_over_m = km;
      } else {
        m->km_default = 1;  /* reported in RL_STATUS.flags */
      }
    }
  }
#else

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
  aoa_est_eq13_17(m, f);  /* before Eq 10's update: this tick's gain, as Eq 12 */
  if (m->phase == AOA_PHASE_INIT && m->init_ticks < AOA_INIT_TICKS) {
    /* Eq 10: k/m = (-wd_hat - p v + q u) / sum_i omega_i^2, mean over the good ticks of
       the window (every Eq 10 signal good on this tick) after the first AOA_INIT_SETTLE_TICKS,
       which carry the filters' start transient (their first sample's full sensor noise) */
    if (m->init_ticks >= AOA_INIT_SETTLE_TICKS && (good & AOA_EQ10_SIGS) == AOA_EQ10_SIGS && sum_om2 > 0.0f) {
      aoa_real ratio = (-f[AOA_SIG_ACC_Z] - f[AOA_SIG_P] * f[AOA_SIG_V] + f[AOA_SIG_Q] * f[AOA_SIG_U]) / sum_om2;
      if (AOA_FINITE(ratio)) {
        aoa_real y = ratio - m->km_comp;  /* Kahan summation */
        aoa_real t = m->km_sum + y;
        m->km_comp = (t - m->km_sum) - y;
        m->km_sum = t;
        m->km_count++;
      }
    }
    m->init_ticks++;
    if (m->init_ticks == AOA_INIT_TICKS) {  /* used from the next tick */
      /* kept only from at least half the averaged window, within the profile's band */
      aoa_real km = m->km_count > 0u ? m->km_sum / (aoa_real)m->km_count : 0.0f;
      if (2u * m->km_count >= AOA_INIT_TICKS - AOA_INIT_SETTLE_TICKS &&
          km >= AOA_K_OVER_M * (1.0f - AOA_K_OVER_M_TOL) && km <= AOA_K_OVER_M * (1.0f + AOA_K_OVER_M_TOL)) {
        m->k_over_m = km;
      } else {
        m->km_default = 1;  /* reported in RL_STATUS.flags */
      }
    }
  }
#endif

  m->f_ext_z = fz;
  m->state_sig = aoa_est_signal(m);
  return fz;
}
