/*
 * aoa_safety.c -- safety controller and episode state machine (section VI.A.1):
 * the state machine's part of the tick (aoa_safety_tick; aoa_step.c runs it). Always active, also during hover and save; it alone sees the
 * height, ends episodes (save end, crash z <= z_term, timeout, bad height
 * data) and returns the vehicle to the start point. docs/episode.md and
 * docs/sensor_checks.md: a height is trusted only when valid, inside
 * [HEIGHT_MIN, HEIGHT_MAX], within the rate bound of the last trusted one, not
 * frozen, and (estimate mode) consistent with the accelerometer and with the
 * thrust-force balance; z <= z_term commands a climb in every phase. Copied by codegen; do not edit.
 */
#include "aoa_core.h"
#include "aoa_rng.h"

/* the tick length, a division by g, a real times a tick count: the fixed core's forms (AOA_FIXED) */
#if AOA_FIXED
#define AOA_TICK_DT AOA_R(1.0 / (double)AOA_FREQ)
#define AOA_DIV_G(a) AOA_MUL((a), AOA_R(1.0 / (double)AIRFLOW_OA_G))
#define AOA_TIMES_TICKS(x, n) aoa_q_sat((int64_t)(x) * (int64_t)(n))
#define AOA_KNOWN_LT(x, c) (AOA_FINITE(x) && (x) < (c))  /* an unknown value is below nothing (NaN) */
#define AOA_REW(name) AOA_Q_OF(AIRFLOW_OA_##name, AOA_QREW)  /* a reward constant, Q AOA_QREW */
#else
#define AOA_TICK_DT (AOA_R(1.0f) / (aoa_real)AOA_FREQ)
#define AOA_DIV_G(a) ((a) / AOA_G)
#define AOA_TIMES_TICKS(x, n) ((x) * (aoa_real)(n))
#define AOA_KNOWN_LT(x, c) ((x) < (c))
#define AOA_REW(name) AOA_##name
#endif

static void aoa_cmd_set(aoa_t *m, int32_t mode, aoa_real vz, aoa_real z, aoa_real thr)
{
  m->cmd.mode = mode;
  m->cmd.vz_sp = vz;
  m->cmd.z_sp = z;
  m->cmd.throttle = thr;
}

static void aoa_cmd_climb(aoa_t *m, aoa_real vz)
{
  aoa_cmd_set(m, AOA_CMD_CLIMB, vz, m->z_good, AOA_R(-1.0f));
}

static void aoa_cmd_hover(aoa_t *m, aoa_real z)
{
  aoa_cmd_set(m, AOA_CMD_HOVER, AOA_R(0.0f), z, AOA_R(-1.0f));
}

/* the task's distance axis (docs/sensor_checks.md "Per task"): AOA_DIST_AXIS 0 vertical, 1 / 2 the
   level direction of body x / y (a wall ahead / on the right); AOA_DIST_SIGN the distance's
   acceleration per acceleration along it (ground +1: up; ceiling -1: down is away; wall -1: the
   distance shrinks as the vehicle moves toward it). The ground's code is the one it always was */
#define AOA_DIST_GROUND (AOA_DIST_AXIS == 0u && AOA_DIST_SIGN > 0)

/* the level acceleration along body x (AOA_DIST_AXIS 1) or y (2) from the specific force, to second
   order in the attitude: x = cos th ax + sin ph sin th ay + cos ph sin th az, y = cos ph ay - sin ph az
   (gravity has no level part) */
static aoa_real aoa_level_acc(aoa_real ax, aoa_real ay, aoa_real az, aoa_real ph, aoa_real th)
{
  if (AOA_DIST_AXIS == 1u) {
    return AOA_ADD(AOA_ADD(AOA_MUL(ax, AOA_SUB(AOA_R(1.0f), AOA_MUL(AOA_MUL(AOA_R(0.5f), th), th))),
                           AOA_MUL(AOA_MUL(ph, th), ay)), AOA_MUL(th, az));
  }
  return AOA_SUB(AOA_MUL(ay, AOA_SUB(AOA_R(1.0f), AOA_MUL(AOA_MUL(AOA_R(0.5f), ph), ph))), AOA_MUL(ph, az));
}

/* the distance's acceleration (away positive) of this tick from the accelerometer: vertical, the
   specific force rotated to NED (small angles, no libm: sin x = x, cos x = 1 - x^2/2; < 2e-4 of g
   below 5 deg) plus gravity, or level (aoa_level_acc), times AOA_DIST_SIGN. Not finite (a bad IMU
   sample): 0, the speed is held */
static aoa_real aoa_accel_dist(const aoa_sensors_t *in)
{
  aoa_real a;
  if (AOA_DIST_AXIS == 0u) {
    aoa_real cphi = AOA_SUB(AOA_R(1.0f), AOA_MUL(AOA_MUL(AOA_R(0.5f), in->phi), in->phi));
    aoa_real cth = AOA_SUB(AOA_R(1.0f), AOA_MUL(AOA_MUL(AOA_R(0.5f), in->theta), in->theta));
    a = AOA_SUB(-AOA_ADD(AOA_ADD(AOA_MUL(-in->theta, in->acc_x), AOA_MUL(AOA_MUL(in->phi, cth), in->acc_y)),
                         AOA_MUL(AOA_MUL(cphi, cth), in->acc_z)), AOA_G);
  } else {
    a = aoa_level_acc(in->acc_x, in->acc_y, in->acc_z, in->phi, in->theta);
  }
  if (AOA_DIST_SIGN < 0) {
    a = -a;
  }
#if AOA_FIXED  /* an unknown input: unknown (the float core's NaN) */
  if (!AOA_FINITE(in->phi) || !AOA_FINITE(in->theta) || !AOA_FINITE(in->acc_x) || !AOA_FINITE(in->acc_y) ||
      !AOA_FINITE(in->acc_z)) {
    return AOA_R(0.0f);
  }
#endif
  return AOA_FINITE(a) ? a : AOA_R(0.0f);
}

/* the height at which a climb at speed vz must stop climbing to stay below CLIMB_HEIGHT_MAX:
   the ceiling minus the stopping distance vz^2 / (2 a), a = CLIMB_STOP_ACCEL */
static uint8_t aoa_at_ceiling(aoa_real z, aoa_real vz)
{
  aoa_real up = vz > AOA_R(0.0f) ? vz : AOA_R(0.0f);
  return (uint8_t)(AOA_ADD(z, AOA_MUL(AOA_MUL(up, up), AOA_CLIMB_STOP_DIST)) >= AOA_CLIMB_HEIGHT_MAX);
}

/* the blind climb of a frozen height (the vehicle may be moving while its height reads still):
   Paparazzi's guidance would close its loop on the same frozen height and speed (a climb set-point
   never reached: the reference and the integrator run away), so the core flies the throttle itself
   (AOA_CMD_THROTTLE) on the accelerometer: a PI loop on frz_vz, the speed integrated from the
   accelerometer since the frozen-check window started at the INS speed, about the nominal hover
   throttle. Time bound: BLIND_CLIMB_SPEED (RETURN_SPEED, at most CLIMB_SPEED_MAX) for
   FROZEN_CLIMB_TICKS, then zero speed; height bound: the accelerometer's height frz_ref + frz_dz
   stops climbing below CLIMB_HEIGHT_MAX. Until the height moves again (then trusted: guidance) */
static void aoa_cmd_blind(aoa_t *m)
{
  const aoa_real dt = AOA_TICK_DT;
  aoa_real vt = AOA_R(0.0f), e, a;
  if (m->frz_climb < AOA_FROZEN_CLIMB_TICKS) {
    m->frz_climb++;
    vt = AOA_BLIND_CLIMB_SPEED;
  }
  if (aoa_at_ceiling(AOA_ADD(m->frz_ref, m->frz_dz), m->frz_vz)) {
    vt = AOA_R(0.0f);
  }
  e = AOA_SUB(vt, m->frz_vz);
  m->frz_int = AOA_ADD(m->frz_int, AOA_MUL(AOA_MUL(AOA_BLIND_KI, e), dt));
  m->frz_int = m->frz_int > AOA_BLIND_ACCEL_MAX ? AOA_BLIND_ACCEL_MAX
               : (m->frz_int < -AOA_BLIND_ACCEL_MAX ? -AOA_BLIND_ACCEL_MAX : m->frz_int);
  a = AOA_ADD(AOA_MUL(AOA_BLIND_KP, e), m->frz_int);
  a = a > AOA_BLIND_ACCEL_MAX ? AOA_BLIND_ACCEL_MAX : (a < -AOA_BLIND_ACCEL_MAX ? -AOA_BLIND_ACCEL_MAX : a);
  if (!AOA_DIST_GROUND) {  /* a ceiling or a wall: a throttle only pushes up (the glue has no throttle
                              command there); its guidance flies the blind speed set-point */
    aoa_cmd_climb(m, vt);
    return;
  }
  aoa_cmd_set(m, AOA_CMD_THROTTLE, AOA_R(0.0f), m->z_good, AOA_MUL(AOA_BLIND_THROTTLE, AOA_ADD(AOA_R(1.0f), AOA_DIV_G(a))));
}

/* no trusted height: hold it at the last trusted one; a frozen height climbs blind (aoa_cmd_blind);
   an inconsistent one (drifting: the vehicle may be lower than it reads, its speed still moves)
   climbs at RETURN_SPEED for FROZEN_CLIMB_TICKS, then holds zero vertical speed, until the
   height is trusted again */
static void aoa_cmd_no_height(aoa_t *m)
{
  if (m->frozen) {
    aoa_cmd_blind(m);
  } else if (!m->z_suspect) {
    aoa_cmd_set(m, AOA_CMD_HOVER, AOA_R(0.0f), m->z_good, AOA_R(-1.0f));
  } else if (m->frz_climb < AOA_FROZEN_CLIMB_TICKS) {
    m->frz_climb++;
    aoa_cmd_climb(m, AOA_RETURN_SPEED);
  } else {
    aoa_cmd_climb(m, AOA_R(0.0f));
  }
}

/* the save (SAVE_MODE: THROTTLE SAVE_THROTTLE, or CLIMB at SAVE_CLIMB_SPEED) under the climb limit
   (flight.climb_height_max, climb_speed_max). The INS height and speed are CLIMB_LEAD_TIME late
   (motion capture, the rotors' lag): the limit looks ahead by that time with the accelerometer,
   vz + a CLIMB_LEAD_TIME and z + vz CLIMB_LEAD_TIME. From the tick the climb speed reaches
   CLIMB_SPEED_MAX (or a speed is not a number) the rest of the save climbs at CLIMB_SPEED_MAX in
   climb mode; from the tick the height plus the stopping distance reaches CLIMB_HEIGHT_MAX it hovers
   at CLIMB_HEIGHT_MAX; both hold to the save's end (no switching back and forth) */
static void aoa_cmd_save(aoa_t *m, aoa_real z)
{
  aoa_real a = m->az_in > AOA_R(0.0f) ? m->az_in : AOA_R(0.0f);
#if AOA_FIXED  /* an unknown speed stays unknown */
  aoa_real vz = AOA_FINITE(m->vz_in) ? AOA_ADD(m->vz_in, AOA_MUL(a, AOA_CLIMB_LEAD_TIME)) : m->vz_in;
#else
  aoa_real vz = m->vz_in + a * AOA_CLIMB_LEAD_TIME;
#endif
  uint8_t vz_ok = (uint8_t)AOA_FINITE(vz);
  if (m->save_limit == 2u || z >= AOA_CLIMB_HEIGHT_MAX ||
      (vz_ok && aoa_at_ceiling(AOA_ADD(z, AOA_MUL(vz > AOA_R(0.0f) ? vz : AOA_R(0.0f), AOA_CLIMB_LEAD_TIME)), vz))) {
    m->save_limit = 2u;
    aoa_cmd_hover(m, AOA_CLIMB_HEIGHT_MAX);
    return;
  }
  if (!vz_ok || vz >= AOA_CLIMB_SPEED_MAX) {
    m->save_limit = 1u;
  }
  if (AOA_SAVE_MODE == AOA_CMD_THROTTLE && m->save_limit == 0u) {
    aoa_cmd_set(m, AOA_CMD_THROTTLE, AOA_R(0.0f), m->z_good, AOA_SAVE_THROTTLE);
  } else if (AOA_SAVE_MODE == AOA_CMD_THROTTLE || AOA_SAVE_CLIMB_SPEED > AOA_CLIMB_SPEED_MAX) {
    aoa_cmd_climb(m, AOA_CLIMB_SPEED_MAX);
  } else {
    aoa_cmd_climb(m, AOA_SAVE_CLIMB_SPEED);
  }
}

void aoa_init(aoa_t *m, uint8_t ac_id, uint32_t seed, uint8_t inject)
{
  uint8_t *b = (uint8_t *)m;
  uint32_t i;
  for (i = 0; i < (uint32_t)sizeof(*m); i++) {  /* no libc: plain clear */
    b[i] = 0;
  }
  m->ac_id = ac_id;
  m->config_hash = aoa_config_hash();
  m->inject = inject ? 1 : 0;
  m->log_on = 1;
  m->phase = AOA_PHASE_IDLE;
  m->rng = aoa_rng_seed(seed);
  m->state = -1;
  m->z_good = AOA_START_HEIGHT;
  m->z_hold = AOA_START_HEIGHT;
  aoa_est_init(m);
  aoa_cmd_set(m, AOA_CMD_NONE, AOA_R(0.0f), m->z_good, AOA_R(-1.0f));
}

/* the accelerometer's speed and height from the start of a frozen-check window (at the INS speed) */
static void aoa_blind_start(aoa_t *m, const aoa_sensors_t *in)
{
  m->frz_vz = AOA_FINITE(in->vz) ? in->vz : AOA_R(0.0f);
  m->frz_dz = AOA_R(0.0f);
  m->frz_int = AOA_R(0.0f);
}

static void aoa_blind_integrate(aoa_t *m, const aoa_sensors_t *in)
{
  const aoa_real dt = AOA_TICK_DT;
  m->frz_vz = AOA_ADD(m->frz_vz, AOA_MUL(aoa_accel_dist(in), dt));
  m->frz_dz = AOA_ADD(m->frz_dz, AOA_MUL(m->frz_vz, dt));
}

/* the accelerometer's acceleration of the distance (m/s^2, away positive): vertical, the specific
   force rotated to the vertical (NED-to-body third column -sin(theta), sin(phi) cos(theta),
   cos(phi) cos(theta), to second order: no libm in the tick) plus gravity, or level along the task's
   body axis (aoa_level_acc), times AOA_DIST_SIGN; a bad sample holds the last good one */
static aoa_real aoa_drift_acc(aoa_t *m, const aoa_sensors_t *in)
{
  aoa_real ax = in->acc_x, ay = in->acc_y, az = in->acc_z, ph = in->phi, th = in->theta, a;
  if (ax < AOA_SIGNAL_MAX && ax > -AOA_SIGNAL_MAX && ay < AOA_SIGNAL_MAX && ay > -AOA_SIGNAL_MAX &&
      az < AOA_SIGNAL_MAX && az > -AOA_SIGNAL_MAX && ph < AOA_R(1.0f) && ph > AOA_R(-1.0f) && th < AOA_R(1.0f) && th > AOA_R(-1.0f)) {
    if (AOA_DIST_AXIS == 0u) {
      aoa_real f_down = AOA_ADD(AOA_SUB(AOA_MUL(az, AOA_SUB(AOA_R(1.0f), AOA_MUL(AOA_R(0.5f), AOA_ADD(AOA_MUL(ph, ph),
                                                                                          AOA_MUL(th, th))))),
                                        AOA_MUL(th, ax)), AOA_MUL(ph, ay));
      a = -AOA_ADD(f_down, AOA_G);
    } else {
      a = aoa_level_acc(ax, ay, az, ph, th);
    }
    m->drift_a = AOA_DIST_SIGN < 0 ? -a : a;
  }
  return m->drift_a;
}

/* the inertial check starts at an episode's first tick: the filter at this height and speed */
void aoa_drift_seed(aoa_t *m, const aoa_sensors_t *in)
{
  aoa_real vz = in->vz;
  m->drift_z = in->z;
  m->drift_v = (vz < AOA_SIGNAL_MAX && vz > -AOA_SIGNAL_MAX) ? vz : AOA_R(0.0f);
  m->drift_on = (uint8_t)!m->inject;
  m->drift_bad = 0;
}

/* drift and consistency checks (estimate mode: the module's own accelerometer and thrust balance;
   paper mode injects its state signal and has no IMU). 1: this tick's height is not trusted.
   - inertial: during an episode, the height against a critically damped complementary filter
     driven by the accelerometer (z'' = a, corrected by the height with gains 2w, w^2): a height
     more than DRIFT_RESIDUAL from it is refused until the episode ends (it is aborted);
   - force balance: while the vehicle is not climbing (not SAVING, no positive climb command: the
     Butterworth4 estimate lags a climb out of ground effect), the task's state signal (Eq 12-17,
     AOA_STATE_SIGNAL; the ground's F_ext,z/m) times GE_CHECK_SIGN below GE_CHECK_FORCE for
     GE_CHECK_TICKS ticks says deep in the obstacle's effect (Eq 18: a few cm), which a distance
     reading above GE_CHECK_HEIGHT contradicts */
static uint8_t aoa_consistency_check(aoa_t *m, const aoa_sensors_t *in, uint8_t ok)
{
  uint8_t bad = 0;
  if (m->inject) {
    m->z_suspect = 0;
    return 0;
  }
  if (m->drift_on) {
    aoa_real a = aoa_drift_acc(m, in), e;
    m->drift_v = AOA_ADD(m->drift_v, AOA_MUL(a, AOA_DT));
    m->drift_z = AOA_ADD(m->drift_z, AOA_MUL(m->drift_v, AOA_DT));
    if (ok) {
      e = AOA_SUB(in->z, m->drift_z);
      if (e > AOA_DRIFT_RESIDUAL || e < -AOA_DRIFT_RESIDUAL) {
        m->drift_bad = 1;
      }
      m->drift_z = AOA_ADD(m->drift_z, AOA_MUL(AOA_DRIFT_K1, e));
      m->drift_v = AOA_ADD(m->drift_v, AOA_MUL(AOA_DRIFT_K2, e));
    }
    bad = m->drift_bad;
  } else {
    (void)aoa_drift_acc(m, in);
  }
  if (m->phase != AOA_PHASE_IDLE && m->phase != AOA_PHASE_INIT && m->phase != AOA_PHASE_SAVING &&
      !(m->cmd.mode == AOA_CMD_CLIMB && m->cmd.vz_sp > AOA_R(0.0f)) && in->z_valid &&
      in->z > AOA_GE_CHECK_HEIGHT && AOA_KNOWN_LT(AOA_GE_CHECK_SIGN < 0 ? -m->state_sig : m->state_sig,
                                                 AOA_GE_CHECK_FORCE)) {  /* NaN height or estimate: no */
    if (m->ge_count < AOA_GE_CHECK_TICKS) {
      m->ge_count++;
    }
  } else {
    m->ge_count = 0;
  }
  if (m->ge_count >= AOA_GE_CHECK_TICKS) {
    bad = 1;
  }
  if (bad && !m->z_suspect) {
    m->frz_climb = 0;  /* a new blind climb */
  }
  m->z_suspect = bad;
  return bad;
}

/* a trusted height this tick? valid flag, range, rate since the last trusted one, not frozen
   (unchanged within FROZEN_TOL for FROZEN_TICKS while the last command was a climb or descent) */
uint8_t aoa_height_check(aoa_t *m, const aoa_sensors_t *in)
{
  aoa_real z = in->z, d;
  uint8_t ok = (uint8_t)(in->z_valid && z >= AOA_HEIGHT_MIN && z <= AOA_HEIGHT_MAX);  /* NaN fails */
  m->z_flags = 0;
  if (ok && m->z_have) {  /* rate check */
    d = AOA_SUB(z, m->z_good);
    d = d < AOA_R(0.0f) ? -d : d;
    ok = (uint8_t)(d <= AOA_ADD(AOA_HEIGHT_JUMP, AOA_TIMES_TICKS(AOA_HEIGHT_RATE_TICK, m->z_age)));
  }
  if (!ok && in->z_valid) {
    m->z_flags |= AOA_STATUS_HEIGHT_REJECTED;
  }
  if (ok) {  /* frozen check */
    uint8_t moving = (uint8_t)(m->cmd.mode == AOA_CMD_CLIMB &&
                               (m->cmd.vz_sp >= AOA_FROZEN_MIN_SPEED || m->cmd.vz_sp <= -AOA_FROZEN_MIN_SPEED));
    d = AOA_SUB(z, m->frz_ref);
    d = d < AOA_R(0.0f) ? -d : d;
    if (d > AOA_FROZEN_TOL || !m->z_have) {  /* it moves: a new window */
      m->frz_ref = z;
      m->frz_count = 0;
      m->frozen = 0;
      m->frz_climb = 0;
      aoa_blind_start(m, in);
    } else if (moving || m->frozen) {
      if (m->frz_count < AOA_FROZEN_TICKS) {
        m->frz_count++;
      }
      if (m->frz_count >= AOA_FROZEN_TICKS) {
        m->frozen = 1;
      }
      aoa_blind_integrate(m, in);  /* the speed and height the blind climb flies on */
    } else {
      m->frz_count = 0;
      aoa_blind_start(m, in);
    }
    if (m->frozen) {
      m->z_flags |= AOA_STATUS_HEIGHT_FROZEN;
      ok = 0;
    }
  }
  if (aoa_consistency_check(m, in, ok)) {  /* drift and ground effect (estimate mode) */
    m->z_flags |= AOA_STATUS_HEIGHT_INCONSISTENT;
    ok = 0;
  }
  if (ok && (z != m->z_good || !m->z_have)) {  /* a new trusted value: the rate bound restarts */
    m->z_good = z;
    m->z_have = 1;
    m->z_age = 1;
  } else if (ok) {  /* the same value again (a positioning system slower than the tick) */
    if (m->z_age < AOA_FROZEN_TICKS) {
      m->z_age++;
    }
  } else if (m->z_age < 0x40000000u) {  /* none trusted: the allowed change grows without bound,
                                           so any height in range is trusted again in the end */
    m->z_age++;
  }
  return ok;
}

/* Eq 20: R_a of a decision at height z (the critic's rewards, in float32) */
static aoa_real aoa_decision_reward(int32_t a, aoa_real z)
{
  if (a == AOA_ACTION_SAVE) {
    aoa_real frac;
    if (z > AOA_Z_GE) {
      return AOA_REW(REWARD_SAVE_HIGH);
    }
    frac = AOA_MUL(AOA_SUB(AOA_Z_GE, z), AOA_REWARD_SAVE_SCALE);
    frac = frac < AOA_R(0.0f) ? AOA_R(0.0f) : (frac > AOA_R(1.0f) ? AOA_R(1.0f) : frac);
    return AOA_MUL(AOA_REW(REWARD_SAVE_LOW), frac);
  }
  if (a == AOA_ACTION_HOVER) {
    return z > AOA_Z_GE ? AOA_REW(REWARD_HOVER_HIGH) : AOA_REW(REWARD_HOVER_LOW);
  }
  return AOA_R(0.0f);
}

static void aoa_episode_end(aoa_t *m, int32_t outcome, aoa_real z)
{
  m->summary.episode = (uint16_t)m->episode;
  m->summary.outcome = (uint8_t)outcome;
  m->summary.ticks = (uint16_t)m->ep_tick;
  m->summary.z_end = z;
  m->summary.policy_seq = m->policy.seq;
  m->summary.log_index = (uint16_t)m->episode;  /* AOA_LOG_INDEX_NONE after a log fault: aoa_episode_pending */
  m->summary_pending = 1;
  if (outcome == AOA_OUTCOME_CRASH) {
    m->ep_reward = AOA_ADD(m->ep_reward, AOA_REW(REWARD_CRASH));  /* Eq 19 */
#ifdef AOA_ACTOR_HOOK
    m->hook.reward = AOA_ADD(m->hook.reward, AOA_REW(REWARD_CRASH));
#endif
  }
  m->trailer.episode = m->episode;
  m->trailer.policy_seq = m->policy.seq;
  m->trailer.outcome = (uint8_t)outcome;
  m->trailer.reward = m->ep_reward;
  m->trailer.pending = 1;
  m->log_mark |= AOA_MARK_LAST;  /* this tick's record is the episode's last row */
  m->drift_on = 0;  /* the inertial check ends with the episode */
  m->drift_bad = 0;
  m->phase = AOA_PHASE_RETURN;
  m->settle = 0;
}

/* RETURN: climb (or descend) to start_height, then hover there until settled */
static void aoa_return(aoa_t *m, uint8_t z_ok, aoa_real z)
{
  aoa_real err;
  if (!z_ok) {
    m->settle = 0;
    aoa_cmd_no_height(m);
    return;
  }
  err = AOA_SUB(AOA_START_HEIGHT, z);
  if (err > AOA_RETURN_TOL) {
    m->settle = 0;
    aoa_cmd_climb(m, AOA_RETURN_SPEED);
  } else if (err < -AOA_RETURN_TOL) {
    m->settle = 0;
    aoa_cmd_climb(m, -AOA_RETURN_SPEED);
  } else {
    aoa_cmd_hover(m, AOA_START_HEIGHT);
    m->settle++;
    if (m->settle >= AOA_SETTLE_TICKS) {
      m->phase = AOA_PHASE_WAIT_POLICY;
    }
  }
}

/* the episode tick on which a hover or save decided on tick t is executed (docs/episode.md). The authors' module (rl_obstacle_avoidance.c, geartvd/paparazzi 7fb7304)
   decides at every 512 Hz tick but only raises rl_intervention_hover / _save; Paparazzi's
   flight-plan exceptions, evaluated at NAV_FREQ (16 Hz), execute it 0-62.5 ms later:
   EXEC_AT_PERIOD with EXEC_DELAY_TICKS 32. EXEC_DELAY_TICKS 0: at once (the paper). */
static uint32_t aoa_exec_tick(uint32_t t)
{
  const uint32_t n = AOA_EXEC_DELAY_TICKS > 0u ? AOA_EXEC_DELAY_TICKS : 1u;  /* never a division by 0 */
  if (AOA_EXEC_DELAY_TICKS == 0u) {
    return t;
  }
  if (AOA_EXEC_AT_PERIOD) {
    return (t + n - 1u) / n * n;
  }
  return t + n;
}

/* the decision of action a at height z: Eq 20 into the episode's reward; a hover or save freezes
   the agent (semi-Markov step) */
static void aoa_decision(aoa_t *m, int32_t a, aoa_real z)
{
  const aoa_real r = aoa_decision_reward(a, z);
#if AOA_STEPS_MAX > 0
  if (m->n_steps < AOA_STEPS_MAX) {  /* kept for RL_STEPS */
    aoa_step_rec_t *s = &m->steps[m->n_steps++];
    s->state = (uint8_t)m->state;
    s->code = (uint8_t)((uint32_t)a | ((uint32_t)m->explore << 6));  /* explore 0-2, a code 1-3 */
    s->ep_tick = (uint16_t)m->ep_tick;
    s->z = z;
  } else {
    m->steps_over = 1;
  }
#else
  m->steps_over = 1;
#endif
  m->frozen_until = m->ep_tick + AOA_DECISION_TICKS;
  m->ep_reward = AOA_ADD(m->ep_reward, r);
#ifdef AOA_ACTOR_HOOK
  m->hook.reward = r;  /* the step's reward; Eq 19 added by aoa_episode_end on a crash */
#endif
  if (a == AOA_ACTION_HOVER || a == AOA_ACTION_SAVE) {
    /* decided now (reward and z_save of this tick, the agent frozen), executed at exec_tick:
       its hover_ticks / save_ticks count from there */
    m->exec_tick = aoa_exec_tick(m->ep_tick);
  }
  if (a == AOA_ACTION_HOVER) {
    m->phase = AOA_PHASE_HOVERING;
    m->frozen_until = m->exec_tick + AOA_HOVER_TICKS;
  } else if (a == AOA_ACTION_SAVE) {
    m->phase = AOA_PHASE_SAVING;
    m->frozen_until = m->exec_tick + AOA_SAVE_TICKS;
    m->z_save = z;
    m->save_limit = 0u;
  }
}

/* the episode tick's command (the phase's; the save's climb limit needs the height z), then the
   episode tick counted */
static void aoa_episode_cmd(aoa_t *m, aoa_real z)
{
  if (m->phase != AOA_PHASE_ACTIVE && m->phase != AOA_PHASE_DESCEND && m->ep_tick < m->exec_tick) {
    aoa_cmd_climb(m, -AOA_DESCENT_SPEED);  /* decided, not yet executed: the flight plan goes on */
  } else if (m->phase == AOA_PHASE_HOVERING) {
    aoa_cmd_climb(m, AOA_R(0.0f));  /* hover action: climb mode at 0 m/s */
  } else if (m->phase == AOA_PHASE_SAVING) {
    aoa_cmd_save(m, z);
  } else {
    aoa_cmd_climb(m, -AOA_DESCENT_SPEED);  /* flight plan descent / no-action */
  }
  m->ep_tick++;
}

/* episode tick: safety first, then the agent (same tick as its decision) */
static void aoa_episode_tick(aoa_t *m, uint8_t z_ok, aoa_real z)
{
  if (!z_ok) {  /* no trusted height: abort, hold the last trusted height (frozen: climb) */
    m->action = AOA_ACTION_ABORTED;
    aoa_episode_end(m, AOA_OUTCOME_ABORTED, m->z_good);
    aoa_cmd_no_height(m);
    return;
  }
  if (z <= AOA_Z_TERM) {  /* crash (Eq 19): the safety controller ends the episode */
    m->action = AOA_ACTION_ABORTED;
    aoa_episode_end(m, AOA_OUTCOME_CRASH, z);
    aoa_return(m, z_ok, z);
    return;
  }
  if ((m->phase == AOA_PHASE_SAVING && m->ep_tick >= m->frozen_until) || m->ep_tick >= AOA_TIMEOUT_TICKS) {
    /* save over, or timeout (a save under way keeps its outcome) */
    int32_t outcome = AOA_OUTCOME_TIMEOUT;
    if (m->phase == AOA_PHASE_SAVING) {
      outcome = m->z_save <= AOA_Z_GE ? AOA_OUTCOME_CORRECT_SAVE : AOA_OUTCOME_FALSE_SAVE;
    }
    aoa_episode_end(m, outcome, z);
    aoa_return(m, z_ok, z);
    return;
  }
  if (m->phase == AOA_PHASE_DESCEND && ((m->policy.flags & 1u) || z <= m->z_expl)) {
    m->phase = AOA_PHASE_ACTIVE;  /* exploring start reached (evaluation: tick 0) */
  }
  if (m->phase == AOA_PHASE_HOVERING && m->ep_tick >= m->frozen_until) {
    m->phase = AOA_PHASE_ACTIVE;
  }
  if (m->phase == AOA_PHASE_ACTIVE && m->ep_tick >= m->frozen_until) {
    /* a decision; a no-action holds the flight plan for AOA_DECISION_TICKS ticks (one semi-Markov step) */
#ifdef AOA_ACTOR_HOOK
    if (m->hook.on) {  /* the caller's actor: the tick stops here, aoa_safety_act goes on */
      m->state = aoa_actor_state(m);
      m->hook.z = z;
      m->hook.wait = 1;
      return;
    }
#endif
    aoa_decision(m, aoa_actor_decide(m), z);
  }
  aoa_episode_cmd(m, z);
}

static void aoa_episode_start(aoa_t *m)
{
  m->policy = m->pending;
  m->has_pending = 0;
  m->episode = m->policy.episode;
  m->ep_tick = 0;
  m->frozen_until = 0;
  m->exec_tick = 0;
  m->prev_index = 0;
  m->last_state = -1;
  m->z_save = AOA_R(0.0f);
  m->ep_reward = AOA_R(0.0f);
  m->n_steps = 0;
  m->steps_over = 0;
  m->ep_log_faults = m->log_faults;
  m->log_mark = AOA_MARK_FIRST;  /* this tick's record is the episode's first row */
  m->z_expl = aoa_actor_z_expl(m);  /* drawn in evaluation episodes too */
  m->phase = AOA_PHASE_DESCEND;
}

/* the crash height in any phase (INIT, RETURN, WAIT_POLICY too): climb; an episode starts only
   after a new return to the start point */
static void aoa_low_climb(aoa_t *m, uint8_t z_ok, aoa_real z)
{
  if (z_ok && z <= AOA_Z_TERM && m->phase != AOA_PHASE_IDLE) {
    if (m->phase == AOA_PHASE_WAIT_POLICY) {
      m->phase = AOA_PHASE_RETURN;
      m->settle = 0;
    }
    aoa_cmd_climb(m, AOA_RETURN_SPEED);
  }
}

/* the state machine's part of a tick: height check, phase changes, estimator (Eq 12), the
   episode tick (actor and safety), and the crash-height climb in every phase; the command is
   left in m->cmd (aoa_step.c hands it out and logs the tick) */
void aoa_safety_tick(aoa_t *m, const aoa_sensors_t *in)
{
  aoa_real z = in->z;
  /* z_valid = 0 when the positioning fix is invalid or lost (stale): the glue knows;
     range, rate and frozen checks here */
  uint8_t z_ok;
  m->vz_in = in->vz;
  m->az_in = aoa_accel_dist(in);
  z_ok = aoa_height_check(m, in);

  m->state = -1;
  m->action = AOA_ACTION_NONE;
  m->explore = AOA_EXPLORE_GREEDY;

  if (m->phase == AOA_PHASE_IDLE && z_ok) {
    m->z_hold = z;
    m->phase = m->inject ? AOA_PHASE_RETURN : AOA_PHASE_INIT;
  } else if (m->phase == AOA_PHASE_INIT && z_ok && !m->z_trusted) {
    /* trusted again after rejected heights: the held one may have been the bad sample (a first
       height 0.38 m low held the hover there and flew the vehicle into the ground) */
    m->z_hold = z;
  }
  m->z_trusted = z_ok;
  if (m->phase == AOA_PHASE_INIT && m->init_ticks >= AOA_INIT_TICKS) {  /* Eq 10 window over */
    m->phase = AOA_PHASE_RETURN;
    m->settle = 0;
  }
  (void)aoa_est_step(m, in);

  switch (m->phase) {
    case AOA_PHASE_IDLE:
      aoa_cmd_set(m, AOA_CMD_NONE, AOA_R(0.0f), m->z_good, AOA_R(-1.0f));
      break;
    case AOA_PHASE_INIT:
      aoa_cmd_hover(m, m->z_hold);
      break;
    case AOA_PHASE_RETURN:
      aoa_return(m, z_ok, z);
      break;
    case AOA_PHASE_WAIT_POLICY:
      if (m->has_pending && z_ok) {
        aoa_episode_start(m);
        aoa_drift_seed(m, in);
        aoa_episode_tick(m, z_ok, z);
      } else {
        aoa_cmd_hover(m, AOA_START_HEIGHT);
      }
      break;
    default:  /* DESCEND, ACTIVE, HOVERING, SAVING */
      aoa_episode_tick(m, z_ok, z);
      break;
  }
#ifdef AOA_ACTOR_HOOK
  if (m->hook.wait) {
    return;  /* stopped at a decision (the caller's actor): aoa_safety_act goes on */
  }
#endif
  aoa_low_climb(m, z_ok, z);
}

#ifdef AOA_ACTOR_HOOK
/* the rest of a tick stopped at a decision (hook.on): the decision with the caller's action code
   (Action: no-action, save, hover) in place of the policy's, the command, the crash-height climb */
void aoa_safety_act(aoa_t *m, int32_t action)
{
  const aoa_real z = m->hook.z;
  m->hook.wait = 0;
  aoa_decision(m, aoa_actor_act(m, action), z);
  aoa_episode_cmd(m, z);
  aoa_low_climb(m, 1, z);
}
#endif

uint8_t aoa_episode_pending(const aoa_t *m, aoa_episode_t *out)
{
  if (!m->summary_pending) {
    return 0;
  }
  *out = m->summary;
  if (AOA_LOG_RING == 0 || m->log_faults != m->ep_log_faults) {  /* no ring, or a write failed or rows were
                                                                    lost since the episode started */
    out->log_index = (uint16_t)AOA_LOG_INDEX_NONE;
  }
  return 1;
}

void aoa_episode_consume(aoa_t *m)
{
  m->summary_pending = 0;
}

void aoa_status(const aoa_t *m, aoa_status_t *out)
{
  out->phase = (uint8_t)m->phase;
  out->episode = (uint16_t)m->episode;
  out->f_ext_z = AOA_FINITE(m->f_ext_z) ? m->f_ext_z : AOA_R(0.0f);  /* unknown (bin 0): 0 on the wire */
  out->state = (int8_t)m->state;
  out->k_over_m = m->k_over_m;
  out->log_errors = m->log_errors;
  out->log_dropped = m->log_dropped;
  out->uplink_rejected = m->uplink_rejected;
  out->flags = (uint8_t)((m->km_default ? AOA_STATUS_K_OVER_M_DEFAULT : 0) | m->z_flags);
  out->config_hash = m->config_hash;
}

/* RL_STEPS: the kept decisions, packed little-endian as pprzlink packs a message (docs/wire.md) */
uint32_t aoa_steps_pack(const aoa_t *m, uint32_t first, uint32_t n, uint32_t end_tick, uint8_t *out)
{
  uint32_t k, o = 0u;
#if AOA_STEPS_MAX > 0
  for (k = first; k < first + n && k < m->n_steps && k < AOA_STEPS_MAX; k++) {
    const aoa_step_rec_t *s = &m->steps[k];
    const uint32_t next = (k + 1u < m->n_steps) ? m->steps[k + 1u].ep_tick : end_tick;
    uint32_t d = next - s->ep_tick;
#if AOA_FIXED
    const uint32_t zb = aoa_q_to_f32_bits(s->z, AOA_QR);  /* the float32 nearest the Q AOA_QR height */
#else
    union { float f; uint32_t u; } zf;
    uint32_t zb;
    zf.f = (float)s->z;  /* IEEE 754 float32, written little-endian as pprzlink does */
    zb = zf.u;
#endif
    d = d > 0xFFFFu ? 0xFFFFu : d;
    out[o++] = s->state;
    out[o++] = (uint8_t)(s->code & 0x3Fu);
    out[o++] = (uint8_t)(s->code >> 6);
    out[o++] = (uint8_t)(d & 0xFFu);
    out[o++] = (uint8_t)(d >> 8);
    out[o++] = (uint8_t)(zb & 0xFFu);
    out[o++] = (uint8_t)((zb >> 8) & 0xFFu);
    out[o++] = (uint8_t)((zb >> 16) & 0xFFu);
    out[o++] = (uint8_t)(zb >> 24);
  }
#else
  (void)m; (void)first; (void)n; (void)end_tick; (void)out; (void)k;
#endif
  return o;
}

uint32_t aoa_steps_crc(const aoa_t *m, uint32_t end_tick)
{
  uint8_t buf[AOA_STEP_BYTES];
  uint32_t k, crc = 0xFFFFFFFFu;
  for (k = 0u; k < m->n_steps; k++) {
    const uint32_t got = aoa_steps_pack(m, k, 1u, end_tick, buf);
    crc = aoa_crc32_update(crc, (const char *)buf, got);
  }
  return crc ^ 0xFFFFFFFFu;
}
