"""The Bebop cross-build (mk/bebop.mk `module`) and the Paparazzi glue on the host.

1. `make module` renders the overlay and cross-compiles core + glue with
   arm-linux-gnueabi-gcc -Werror: every object is an ARM EABI5 relocatable and
   the static library holds one object per generated source; with
   PAPARAZZI_HOME it installs the overlay into that tree.
2. The glue compiles for the host against paparazzi_api/ with gcc -Werror.
3. The glue linked with the real core and a fake Paparazzi
   (FAKE_PAPARAZZI_C below: a 1-D vertical plant driven by the guidance calls)
   flies one episode: sign conventions of guidance_v (NED), BUSY before the
   flight plan starts the episodes, RL_POLICY_ACK, the crash, RL_EPISODE sent
   only once its log rows are in ep<N>.csv.
"""
from __future__ import annotations

import math
import re
import shutil
import struct
import subprocess
import zlib
from pathlib import Path

import pytest

from codegen.columns import NAMES
from codegen.messages import HEADER_BYTES, message
from codegen.paparazzi_context import pprzlink_headers
from codegen.protocol import Action, Outcome, Phase
from codegen.render import render
from codegen.config_hash import config_hash
from codegen.schema import load_params

ROOT = Path(__file__).resolve().parent.parent
API = ROOT / "paparazzi_api"
MODDIR = Path("sw/airborne/modules/airflow_oa")
#: the warnings Paparazzi builds with (conf/Makefile.linux), -Werror; the board as its Bebop makefile
#: passes it (BOARD_CONFIG, no -DBOARD_BEBOP); sends on, as in an airframe with telemetry
PPRZ_WARN = ["-Wall", "-Wextra", "-Wcast-qual", "-Wimplicit", "-Wcast-align", "-Wpointer-arith", "-Wswitch",
             "-Wredundant-decls", "-Wreturn-type", "-Wshadow", "-Wunused", "-Wstrict-prototypes",
             "-Wmissing-declarations", "-Wmissing-prototypes", "-Wnested-externs"]
BOARD = '-DBOARD_CONFIG="boards/bebop.h"'
CFLAGS = ["-std=gnu99", *PPRZ_WARN, "-Werror", "-D_GNU_SOURCE", BOARD, "-DDOWNLINK=1", "-DPERIODIC_TELEMETRY=1"]
#: the fake Paparazzi below is test code: Paparazzi's warnings, but it may define without prototypes
FAKE_FLAGS = ["-std=gnu99", "-Wall", "-Wextra", "-Werror", "-D_GNU_SOURCE", BOARD, "-DDOWNLINK=1",
              "-DPERIODIC_TELEMETRY=1"]
CROSS = "arm-linux-gnueabi-gcc"

FAKE_PAPARAZZI_C = r'''/*
 * A fake Paparazzi for this test: implements the declarations of
 * paparazzi_api/ that the airflow_oa glue uses, with a 1-D vertical plant driven
 * by what the glue asks vertical guidance for, and records every guidance call
 * and message the glue sends. main() flies one scenario and prints one line per
 * event; the Python test checks them.
 *
 * usage: fake_paparazzi <RL_POLICY payload in hex> [<next RL_POLICY> ...] (one episode each;
 *        with AOA_SCENARIO: a failsafe path, the second policy flown after it)
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "state.h"
#include "modules/gps/gps.h"
#include "modules/core/abi.h"
#include "firmwares/rotorcraft/guidance/guidance_v.h"
#include "modules/datalink/datalink.h"
#include "modules/datalink/downlink.h"
#include "modules/datalink/telemetry.h"
#include "boards/bebop/actuators.h"
#include "autopilot.h"
#include "modules/nav/common_flight_plan.h"
#include "firmwares/rotorcraft/navigation.h"
#include "firmwares/rotorcraft/guidance/guidance_h.h"
#include "modules/nav/waypoints.h"
#include "modules/airflow_oa/airflow_oa.h"

#define DT (1.0f / 512.0f)
/* the task the module was rendered for: 0 ground, 1 ceiling (START 1 m below it: the flight plan
   holds 2.5 m), 2 wall (the flight plan holds 1.5 m high and START 2.5 m east, 1 m before the wall
   at x = 3.5 m on heading 0: horizontal set-points drive x) */
#ifndef FAKE_TASK
#define FAKE_TASK 0
#endif
#if FAKE_TASK == 1
#define FAKE_START_Z 2.5f
#elif FAKE_TASK == 2
#define FAKE_START_Z 1.5f
#else
#define FAKE_START_Z 1.0f
#endif
#define FAKE_START_X 2.5f
#ifndef FAKE_HDR
#define FAKE_HDR 4  /* pprzlink 2.0 payload header bytes */
#endif

/* ---- autopilot and flight plan (conf/flight_plans/airflow_oa_training.xml, the blocks that
 * matter here): the autopilot mode sets guidance_v's mode as Paparazzi's does, navigation runs
 * at 16 Hz (every 32 ticks) the current block's primitive and its post_call ---- */
enum { BLK_GAIN, BLK_GO, BLK_EPISODES, BLK_LAND };
uint8_t nav_block = BLK_GO, nav_stage = 0;
struct RotorcraftNavigation nav;
static uint8_t ap_mode = AP_MODE_NAV;
static unsigned datalink_time = 0;  /* s since the last uplink (the scenario sets it) */
uint8_t autopilot_get_mode(void) { return ap_mode; }
bool autopilot_in_flight(void) { return true; }

/* ---- Paparazzi globals ---- */
struct VerticalGuidance guidance_v;
struct ActuatorsBebop actuators_bebop;
struct pprz_transport pprz_tp;
struct udp_periph udp0;
struct periodic_telemetry pprz_telemetry;
static uint8_t dl_buffer[DATALINK_MSG_SIZE];

/* ---- plant ---- */
static struct EnuCoor_f pos, speed_enu;
static struct NedCoor_f speed_ned;
static struct FloatRMat rmat = {{1, 0, 0, 0, 1, 0, 0, 0, 1}};
static struct FloatEulers eulers;
static struct FloatRates rates;
static int set_kind = 0;  /* 1 z, 2 vz, 3 th */
static float set_val = 0.0f;
static unsigned long tick = 0;
static unsigned long fix_stop = (unsigned long)-1;  /* AOA_FIX_STOP: the fix is not renewed from then on */
static abi_callbackIMU_ACCEL accel_cb = NULL;
static telemetry_cb status_cb = NULL;

/* ---- waypoints (modules/nav/waypoints.h): START and the task's second one (CLIMB, WALL) at the
 * flight plan's rendered positions; the plan's call_once airflow_oa_place_waypoints moves them
 * ("WP tick id x y z" per move), and the plan's stays hold START ---- */
enum { WP_DUMMY, WP_START, WP_AUX, FAKE_NB_WP };
#if FAKE_TASK == 2
static struct EnuCoor_f fake_wp[FAKE_NB_WP] = {{0, 0, 0}, {FAKE_START_X, 0, FAKE_START_Z}, {3.5f, 0, FAKE_START_Z}};
#else
static struct EnuCoor_f fake_wp[FAKE_NB_WP] = {{0, 0, 0}, {0, 0, FAKE_START_Z}, {0, 0, FAKE_START_Z}};
#endif
float waypoint_get_alt(uint8_t wp_id) { return fake_wp[wp_id].z; }
void waypoint_set_enu(uint8_t wp_id, struct EnuCoor_f *enu)
{
  fake_wp[wp_id] = *enu;
  printf("WP %lu %u %.4f %.4f %.4f\n", tick, (unsigned)wp_id, (double)enu->x, (double)enu->y, (double)enu->z);
}
void waypoint_set_alt(uint8_t wp_id, float alt)
{
  struct EnuCoor_f enu = fake_wp[wp_id];
  enu.z = alt;
  waypoint_set_enu(wp_id, &enu);
}

bool stateIsLocalCoordinateValid(void) { return true; }
struct GpsState gps = {GPS_FIX_3D, 0, 0};
struct EnuCoor_f *stateGetPositionEnu_f(void) { return &pos; }
struct EnuCoor_f *stateGetSpeedEnu_f(void) { return &speed_enu; }
struct NedCoor_f *stateGetSpeedNed_f(void) { return &speed_ned; }
struct FloatRMat *stateGetNedToBodyRMat_f(void) { return &rmat; }
struct FloatEulers *stateGetNedToBodyEulers_f(void) { return &eulers; }
struct FloatRates *stateGetBodyRates_f(void) { return &rates; }

void float_rmat_vmult(struct FloatVect3 *vb, struct FloatRMat *m, struct FloatVect3 *va)
{
  vb->x = m->m[0] * va->x + m->m[1] * va->y + m->m[2] * va->z;
  vb->y = m->m[3] * va->x + m->m[4] * va->y + m->m[5] * va->z;
  vb->z = m->m[6] * va->x + m->m[7] * va->y + m->m[8] * va->z;
}

void AbiBindMsgIMU_ACCEL(uint8_t sender_id, abi_event *ev, abi_callbackIMU_ACCEL cb)
{
  (void)ev;
  printf("ABI_BIND %u\n", (unsigned)sender_id);
  accel_cb = cb;
}

int8_t register_periodic_telemetry(struct periodic_telemetry *pt, uint8_t id, telemetry_cb cb)
{
  printf("TELEMETRY %u %d\n", (unsigned)id, pt == &pprz_telemetry);
  status_cb = cb;
  return 0;
}

/* only the glue calls this (the fake autopilot sets guidance_v.mode itself): master's glue never should */
void guidance_v_mode_changed(uint8_t new_mode)
{
  if (new_mode != guidance_v.mode) {
    printf("MODE %lu %u\n", tick, (unsigned)new_mode);
  }
  guidance_v.mode = new_mode;
}

static void set_ap_mode(uint8_t m)
{
  ap_mode = m;
  guidance_v.mode = m == AP_MODE_KILL ? GUIDANCE_V_MODE_KILL
                    : m == AP_MODE_ATTITUDE_DIRECT ? GUIDANCE_V_MODE_RC_DIRECT : GUIDANCE_V_MODE_NAV;
  printf("AP %lu %u\n", tick, (unsigned)m);
}

/* a block entered: its call_once, as in the flight plan */
static void goto_block(uint8_t b)
{
  nav_block = b;
  printf("BLOCK %lu %u %.4f %.4f\n", tick, (unsigned)b, (double)pos.x, (double)pos.z);  /* where it is entered */
  if (b == BLK_GAIN) {
    airflow_oa_gain_init_start();
  } else if (b == BLK_GO) {
#if FAKE_TASK != 0
    airflow_oa_place_waypoints(WP_START, WP_AUX);  /* "Go to start": the targets from the settings */
#endif
  } else if (b == BLK_EPISODES) {
    airflow_oa_episodes_start();
  } else if (b == BLK_LAND) {
    airflow_oa_episodes_stop();  /* "land here" */
  }
}

static void nav_run(void)
{
  if (ap_mode == AP_MODE_HOME || ap_mode == AP_MODE_FAILSAFE) {
    nav.vertical_mode = NAV_VERTICAL_MODE_ALT;  /* nav_home: the flight plan does not run */
    return;
  }
  if (ap_mode != AP_MODE_NAV) {
    return;
  }
  if (datalink_time > 5 && nav_block < BLK_LAND) {  /* the flight plan's datalink exception */
    goto_block(BLK_LAND);
    return;
  }
  nav.vertical_mode = nav_block == BLK_LAND ? NAV_VERTICAL_MODE_CLIMB : NAV_VERTICAL_MODE_ALT;  /* stay / flare */
  nav.horizontal_mode = NAV_HORIZONTAL_MODE_WAYPOINT;
  if (nav_block == BLK_GAIN || nav_block == BLK_EPISODES) {
#if FAKE_TASK == 2
    airflow_oa_nav_horizontal();  /* the stay's post_call */
#else
    airflow_oa_nav_vertical();  /* the stay's post_call */
#endif
  }
}

static void record(int kind, float v)
{
  if (kind != set_kind || (v - set_val) * (v - set_val) > 1e-8f) {
    printf("SET %lu %d %.6f\n", tick, kind, (double)v);
  }
  set_kind = kind;
  set_val = v;
}
void guidance_v_set_z(float z) { record(1, z); }
void guidance_v_set_vz(float vz) { record(2, vz); }
void guidance_v_set_th(float th) { record(3, th); }
/* horizontal guided set-points (NED north, east): 4 position, 5 velocity; the heading asked */
static int hset_kind = 0;
static float hset_n = 0.0f, hset_e = 0.0f, heading_sp = -1.0f;
static void record_h(int kind, float n, float e)
{
  if (kind != hset_kind || (n - hset_n) * (n - hset_n) + (e - hset_e) * (e - hset_e) > 1e-8f) {
    printf("HSET %lu %d %.6f %.6f\n", tick, kind, (double)n, (double)e);
  }
  hset_kind = kind;
  hset_n = n;
  hset_e = e;
}
void guidance_h_set_pos(float x, float y) { record_h(4, x, y); }
void guidance_h_set_vel(float vx, float vy) { record_h(5, vx, vy); }
void guidance_h_set_heading(float heading)
{
  if (heading != heading_sp) {
    printf("HEADING %lu %.6f\n", tick, (double)heading);
  }
  heading_sp = heading;
}

/* ---- messages sent by the glue ---- */
static int episode_sent = 0;
/* a signed message (docs/signing.md): "SIGNED <name> <payload hex> <13-byte trailer hex>", the
 * payload packed here field by field (little-endian) for the test to check against harness.signing */
static unsigned char sig_buf[256];  /* a pprzlink frame at most */
static unsigned sig_n = 0;
static void sig_put(const void *p, unsigned n) { memcpy(sig_buf + sig_n, p, n); sig_n += n; }
static void sig_print(const char *name, uint8_t *l, uint32_t *a, uint16_t *b, uint32_t *c, uint16_t *e)
{
  unsigned k;
  if (*l != 0) {
    printf("SIGNED %s ", name);
    for (k = 0; k < sig_n; k++) printf("%02x", sig_buf[k]);
    sig_n = 0;
    sig_put(l, 1); sig_put(a, 4); sig_put(b, 2); sig_put(c, 4); sig_put(e, 2);
    printf(" ");
    for (k = 0; k < sig_n; k++) printf("%02x", sig_buf[k]);
    printf("\n");
  }
  sig_n = 0;
}
void pprz_msg_send_RL_EPISODE(struct transport_tx *t, struct link_device *d, uint8_t ac_id, uint16_t *episode,
                              uint8_t *outcome, uint16_t *ticks, float *z_end, uint16_t *policy_seq, uint16_t *log_index,
                              uint8_t *s1, uint32_t *s2, uint16_t *s3, uint32_t *s4, uint16_t *s5)
{
  sig_put(episode, 2); sig_put(outcome, 1); sig_put(ticks, 2); sig_put(z_end, 4); sig_put(policy_seq, 2);
  sig_put(log_index, 2);
  sig_print("RL_EPISODE", s1, s2, s3, s4, s5);
  printf("RL_EPISODE %lu %d %u %u %u %u %.4f %u %u\n", tick, t == &pprz_tp.trans_tx && d == &udp0.device,
         (unsigned)ac_id, (unsigned)*episode, (unsigned)*outcome, (unsigned)*ticks, (double)*z_end,
         (unsigned)*policy_seq, (unsigned)*log_index);
  episode_sent = 1;
  {
    /* what the critic would fetch right now: the lines of ep<log_index>.csv */
    char path[512];
    const char *dir = getenv("AOA_LOG_DIR");
    FILE *f;
    long lines = -1;
    snprintf(path, sizeof(path), "%s/ep%u.csv", dir ? dir : ".", (unsigned)*log_index);
    f = fopen(path, "r");
    if (f) {
      int ch;
      lines = 0;
      while ((ch = fgetc(f)) != EOF) {
        lines += ch == '\n';
      }
      fclose(f);
    }
    printf("LOG_LINES_AT_EPISODE %ld\n", lines);
  }
}
void pprz_msg_send_RL_STATUS(struct transport_tx *t, struct link_device *d, uint8_t ac_id, uint8_t *phase,
                             uint16_t *episode, float *f_ext_z, int8_t *state, float *k_over_m,
                             uint16_t *log_errors, uint32_t *log_dropped, uint16_t *uplink_rejected,
                             uint8_t *flags, uint32_t *config_hash, uint16_t *log_port,
                             uint8_t *s1, uint32_t *s2, uint16_t *s3, uint32_t *s4, uint16_t *s5)
{
  (void)t; (void)d;
  sig_put(phase, 1); sig_put(episode, 2); sig_put(f_ext_z, 4); sig_put(state, 1); sig_put(k_over_m, 4);
  sig_put(log_errors, 2); sig_put(log_dropped, 4); sig_put(uplink_rejected, 2); sig_put(flags, 1);
  sig_put(config_hash, 4); sig_put(log_port, 2);
  sig_print("RL_STATUS", s1, s2, s3, s4, s5);
  printf("RL_STATUS %lu %u %u %u %.4f %d %.4g %u %u %u %u %lu\n", tick, (unsigned)ac_id, (unsigned)*phase,
         (unsigned)*episode, (double)*f_ext_z, (int)*state, (double)*k_over_m, (unsigned)*log_errors,
         (unsigned)*log_dropped, (unsigned)*uplink_rejected, (unsigned)*flags, (unsigned long)*config_hash);
}
void pprz_msg_send_RL_POLICY_ACK(struct transport_tx *t, struct link_device *d, uint8_t ac_id, uint16_t *seq,
                                 uint8_t *reason, uint8_t *s1, uint32_t *s2, uint16_t *s3, uint32_t *s4, uint16_t *s5)
{
  sig_put(seq, 2); sig_put(reason, 1);
  sig_print("RL_POLICY_ACK", s1, s2, s3, s4, s5);
  printf("RL_POLICY_ACK %lu %d %u %u %u\n", tick, t == &pprz_tp.trans_tx && d == &udp0.device, (unsigned)ac_id,
         (unsigned)*seq, (unsigned)*reason);
}
void pprz_msg_send_RL_STEPS(struct transport_tx *t, struct link_device *d, uint8_t ac_id, uint16_t *episode,
                            uint16_t *policy_seq, uint8_t *part, uint8_t *parts, uint16_t *count, uint8_t *outcome,
                            float *reward, uint32_t *crc, uint8_t n, uint8_t *steps,
                            uint8_t *s1, uint32_t *s2, uint16_t *s3, uint32_t *s4, uint16_t *s5)
{
  unsigned k;
  (void)t; (void)d;
  sig_put(episode, 2); sig_put(policy_seq, 2); sig_put(part, 1); sig_put(parts, 1); sig_put(count, 2);
  sig_put(outcome, 1); sig_put(reward, 4); sig_put(crc, 4); sig_put(&n, 1); sig_put(steps, n);
  sig_print("RL_STEPS", s1, s2, s3, s4, s5);
  printf("RL_STEPS %lu %u %u %u %u %u %u %u %.9g %lu ", tick, (unsigned)ac_id, (unsigned)*episode,
         (unsigned)*policy_seq, (unsigned)*part, (unsigned)*parts, (unsigned)*count, (unsigned)*outcome,
         (double)*reward, (unsigned long)*crc);
  for (k = 0; k < n; k++) printf("%02x", steps[k]);
  printf("\n");
}
void pprz_msg_send_RL_POLICY(struct transport_tx *t, struct link_device *d, uint8_t ac_id, uint8_t *a,
                             uint16_t *b, uint16_t *c, uint8_t *e, float *f, uint32_t *g, uint8_t n, uint8_t *h,
                             uint8_t *s1, uint32_t *s2, uint16_t *s3, uint32_t *s4, uint16_t *s5)
{
  (void)t; (void)d; (void)ac_id; (void)a; (void)b; (void)c; (void)e; (void)f; (void)g; (void)n; (void)h;
  (void)s1; (void)s2; (void)s3; (void)s4; (void)s5;  /* the signature fields (docs/signing.md) */
}

/* who flies vertically this tick: 1 the module's set-points (guided), 2 the flight plan, 3 the RC,
   4 killed */
static int controller(void)
{
  if (guidance_v.mode == GUIDANCE_V_MODE_KILL) {
    return 4;
  }
  if (guidance_v.mode == GUIDANCE_V_MODE_RC_DIRECT) {
    return 3;
  }
  if (guidance_v.mode == GUIDANCE_V_MODE_GUIDED ||
      (guidance_v.mode == GUIDANCE_V_MODE_NAV && nav.vertical_mode == NAV_VERTICAL_MODE_GUIDED)) {
    return 1;
  }
  if (guidance_v.mode == GUIDANCE_V_MODE_NAV && nav.horizontal_mode == NAV_HORIZONTAL_MODE_GUIDED) {
    return 5;  /* the module's horizontal set-points, the flight plan's height */
  }
  return 2;
}

/* the module's set-point is an approach to the obstacle (the scenarios' trigger) */
static int approaching(void)
{
#if FAKE_TASK == 2
  return hset_kind == 5 && hset_e > 0.0f;   /* east, to the wall */
#elif FAKE_TASK == 1
  return set_kind == 2 && set_val < 0.0f;   /* up (NED), to the ceiling */
#else
  return set_kind == 2 && set_val > 0.0f;   /* down (NED), to the ground */
#endif
}

static void fake_pose(void)
{
  static uint8_t buf[64];
  memset(buf, 0, sizeof(buf));
  buf[FAKE_HDR] = getenv("AOA_POSE_OTHER_AC") && tick >= fix_stop ? 7 : 1;  /* ac_id */
  airflow_oa_parse_EXTERNAL_POSE(buf);
}

/* one tick of the plant from what guidance was asked, then the module */
/* the scenario's event (AOA_SCENARIO), fired once when `trig` is reached */
static long trig = -1;
static const char *scenario = NULL;
static int ctrl_last = -1;

static unsigned long rpm_stop = (unsigned long)-1;  /* AOA_RPM_STOP: no rotor speeds from then on */
static void step(void)
{
  float vz = 0.0f;
  int who;
  struct Int32Vect3 acc = {0, 0, (int32_t)(-9.81f * (1 << INT32_ACCEL_FRAC))};
  if (tick % 32 == 0) {
    nav_run();
  }
  who = controller();
  if (who != ctrl_last) {
    printf("CTRL %lu %d\n", tick, who);
    ctrl_last = who;
  }
  if (who == 1) {
    if (set_kind == 1) {
      vz = (-set_val - pos.z) * 5.0f;  /* set-point is NED */
    } else if (set_kind == 2) {
      vz = -set_val;
    } else if (set_kind == 3) {
      vz = 1.0f;
    }
  } else if (who == 2 || who == 5) {
    vz = (fake_wp[WP_START].z - pos.z) * 2.0f;  /* the flight plan holds the START height */
  } else if (who == 4) {
    vz = pos.z > 0.0f ? -1.0f : 0.0f;
  }
  /* the vehicle reaches the asked speed with a 0.1 s lag, and its accelerometer measures that
     acceleration (the core checks the height against it: docs/contracts.md "Sensor checks") */
  {
    static float vz_now = 0.0f;
    float a = (vz - vz_now) * (DT / 0.1f) / DT;
    vz_now += a * DT;
    acc.z = (int32_t)(-(9.81f + a) * (1 << INT32_ACCEL_FRAC));
    vz = vz_now;
  }
#if FAKE_TASK == 2
  {  /* east: the module's horizontal set-points, else the flight plan holds START (no lag) */
    float vx = who == 5 ? (hset_kind == 4 ? (hset_e - pos.x) * 5.0f : hset_kind == 5 ? hset_e : 0.0f)
               : who == 2 ? (fake_wp[WP_START].x - pos.x) * 2.0f : 0.0f;
    pos.x += vx * DT;
    speed_enu.x = vx;
    speed_ned.y = vx;
  }
#endif
  pos.z += vz * DT;
  speed_enu.z = vz;
  speed_ned.z = -vz;
  /* positioning noise: a real height is never bit-identical from tick to tick */
  pos.z += ((float)(tick % 7) - 3.0f) * 1e-6f;
  if (tick == rpm_stop) {  /* the ESCs stop reporting rotor speeds (AOA_RPM_STOP) */
    int r;
    for (r = 0; r < 4; r++) {
      actuators_bebop.rpm_obs[r] = 0;
    }
  }
  if (tick % 4 == 0 && tick < fix_stop) {  /* a 128 Hz positioning fix (a fix not renewed is stale) */
    gps.last_3dfix_ticks = (uint32_t)tick;
  }
  if (tick % 4 == 0 && (tick < fix_stop || getenv("AOA_POSE_OTHER_AC"))) {
    fake_pose();  /* the same fix as EXTERNAL_POSE (ins_ext_pose builds) */
  }
  if (accel_cb) {
    accel_cb(1, (uint32_t)tick, &acc);
  }
  airflow_oa_periodic();
  if (tick % 128 == 0) {
    airflow_oa_log_periodic();  /* 4 Hz in flight */
    usleep(3000);               /* the plant runs faster than real time: let the writer keep up */
  }
  if (tick % 256 == 0 && status_cb) {
    status_cb(&pprz_tp.trans_tx, &udp0.device);
  }
  tick++;
}

static void run(unsigned long n)
{
  unsigned long i;
  for (i = 0; i < n; i++) {
    step();
  }
}

static void uplink(const char *hex)
{
  size_t i, n = strlen(hex) / 2;
  memset(dl_buffer, 0, sizeof(dl_buffer));
  for (i = 0; i < n && i < DATALINK_MSG_SIZE; i++) {
    unsigned v;
    sscanf(hex + 2 * i, "%2x", &v);
    dl_buffer[i] = (uint8_t)v;
  }
  airflow_oa_parse_RL_POLICY(dl_buffer);
}

int main(int argc, char **argv)
{
  int i;
  if (argc < 2) {
    fprintf(stderr, "usage: %s <RL_POLICY hex> [<second RL_POLICY hex>]\n", argv[0]);
    return 2;
  }
  setvbuf(stdout, NULL, _IOLBF, 0);
  scenario = getenv("AOA_SCENARIO");
  for (i = 0; i < 4; i++) {
    actuators_bebop.rpm_obs[i] = 7740;
  }
  guidance_v.mode = GUIDANCE_V_MODE_NAV;
  nav.vertical_mode = NAV_VERTICAL_MODE_ALT;
  pos.z = FAKE_START_Z;
#if FAKE_TASK == 2
  pos.x = FAKE_START_X;
#endif
  airflow_oa_init();
  airflow_oa_start();
  if (getenv("AOA_BUDGET")) {   /* the GCS settings (dl_settings of the module XML) */
    airflow_oa_episode_budget = (uint16_t)atoi(getenv("AOA_BUDGET"));
  }
  if (getenv("AOA_NO_POLICY_S")) {
    airflow_oa_no_policy_timeout = (float)atof(getenv("AOA_NO_POLICY_S"));
  }
#if FAKE_TASK == 1
  if (getenv("AOA_CEILING_Z")) {  /* the GCS setting ceiling_z, changed before the flight */
    airflow_oa_ceiling_height = (float)atof(getenv("AOA_CEILING_Z"));
  }
#elif FAKE_TASK == 2
  if (getenv("AOA_WALL_DIST")) {  /* the GCS setting wall_dist */
    airflow_oa_wall_distance = (float)atof(getenv("AOA_WALL_DIST"));
  }
#endif

  run(100);                     /* module not started by the flight plan: hands off */
  uplink(argv[1]);              /* too early: BUSY */
  printf("PHASE gain_init_start %lu\n", tick);
  goto_block(BLK_GAIN);
  while (!airflow_oa_gain_init_done() && tick < 20000) {
    step();
  }
  printf("PHASE gain_init_done %lu\n", tick);
  goto_block(BLK_GO);
  run(1024);                    /* to the start point */
  goto_block(BLK_EPISODES);
  printf("PHASE episodes_start %lu\n", tick);
  uplink(argv[1]);
  if (getenv("AOA_FIX_STOP")) {  /* the positioning source freezes 300 ticks into the episode */
    fix_stop = tick + 300u;
  }
  if (getenv("AOA_RPM_STOP")) {  /* the rotor speeds stop 300 ticks into the episode */
    rpm_stop = tick + 300u;
  }
  if (scenario) {
    /* the event 300 ticks after the descent began (mid-save: 100 ticks into the save) */
    while (trig < 0 && tick < 40000) {
      step();
      int save = strcmp(scenario, "gcs_block") == 0;
      if ((save && set_kind == 3) || (!save && approaching())) {
        trig = (long)tick + (save ? 100 : 300);
      }
    }
    while ((long)tick < trig) {
      step();
    }
    printf("EVENT %lu %s\n", tick, scenario);
    if (strcmp(scenario, "home") == 0) {
      set_ap_mode(AP_MODE_HOME);
    } else if (strcmp(scenario, "gcs_block") == 0) {
      goto_block(BLK_GO);       /* a block clicked in the GCS */
    } else if (strcmp(scenario, "rc") == 0) {
      set_ap_mode(AP_MODE_ATTITUDE_DIRECT);  /* the pilot takes over (RC manual) */
    } else if (strcmp(scenario, "kill") == 0) {
      set_ap_mode(AP_MODE_KILL);
    } else if (strcmp(scenario, "datalink") == 0) {
      datalink_time = 6;        /* no uplink for 6 s: the flight plan's exception lands */
    }
    run(1000);
    if (strcmp(scenario, "datalink") != 0) {
      if (ap_mode != AP_MODE_NAV) {
        set_ap_mode(AP_MODE_NAV);  /* back to AUTO2, in the same block as before */
      }
      run(1000);
      printf("PHASE reenter %lu\n", tick);
      if (nav_block != BLK_EPISODES) {
        goto_block(BLK_GO);
        run(200);
      }
      goto_block(BLK_EPISODES);  /* the Episodes block entered anew */
      uplink(argc > 2 ? argv[2] : argv[1]);
    }
    episode_sent = 0;
    while (!episode_sent && (long)tick < trig + 20000) {
      step();
    }
    run(600);
    printf("PHASE end %lu %d\n", tick, airflow_oa_episodes_finished());
    return 0;
  }
  for (i = 1; i < argc; i++) {  /* one episode per RL_POLICY given (the next one sent on RL_EPISODE) */
    unsigned long t0 = tick;
    int k;
    if (i > 1) {
      uplink(argv[i]);
    }
    episode_sent = 0;
    while (!episode_sent && tick < t0 + 40000) {
      step();
    }
    for (k = 0; k < 400 && !episode_sent; k++) {  /* the writer thread finishes the file */
      usleep(5000);
      airflow_oa_log_periodic();
    }
    printf("DONE %lu %d %d\n", tick, airflow_oa_episodes_finished(), airflow_oa_gave_up);
  }
  run(1536);                    /* back to the start point */
  printf("WAITED %lu %d %d\n", tick, airflow_oa_episodes_finished(), airflow_oa_gave_up);
  airflow_oa_episodes_stop();
  run(2);
  printf("PHASE stopped %lu %d\n", tick, airflow_oa_episodes_finished());
  printf("Z %.4f\n", (double)pos.z);
  printf("X %.4f\n", (double)pos.x);
  return 0;
}
'''


def _render(out: Path, paparazzi: str = "master", task: str = "ground") -> Path:
    overlays = [] if task == "ground" else [f"tasks/{task}"]
    render(load_params(ROOT / "params" / "bebop1.toml", overlays=overlays), out, paparazzi=paparazzi)
    for protocol in ("2.0", "1.0"):
        gen = out / f"_gen{protocol}"
        for rel, text in pprzlink_headers(protocol=protocol).items():
            (gen / rel).parent.mkdir(parents=True, exist_ok=True)
            (gen / rel).write_text(text)
    return out


@pytest.fixture(scope="module")
def overlay(tmp_path_factory) -> Path:
    return _render(tmp_path_factory.mktemp("overlay"))


def _includes(overlay: Path, protocol: str = "2.0", paparazzi: str = "master") -> list[str]:
    api = [f"-I{API / 'v5'}"] if paparazzi == "v5" else []
    return [f"-I{overlay / f'_gen{protocol}'}", *api, f"-I{API}", f"-I{overlay / 'sw' / 'airborne'}"]


@pytest.mark.skipif(shutil.which(CROSS) is None,
                    reason=f"{CROSS} not installed (Debian package gcc-arm-linux-gnueabi; `make setup` installs it)")
def test_make_module_cross_builds_arm_eabi5_and_installs(tmp_path):
    tree = tmp_path / "paparazzi"
    (tree / "sw" / "airborne").mkdir(parents=True)
    (tree / "conf").mkdir()
    (tree / "conf" / "messages.xml").write_text(
        '<?xml version="1.0"?>\n<protocol>\n  <msg_class name="telemetry" id="1">\n  </msg_class>\n'
        '  <msg_class name="datalink" id="2">\n  </msg_class>\n</protocol>\n')
    bdir = tmp_path / "bebop"
    r = subprocess.run(["make", "--no-print-directory", "module", f"BEBOP_DIR={bdir}", f"PAPARAZZI_HOME={tree}"],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    sources = sorted(p.stem for p in (bdir / "overlay" / MODDIR).glob("*.c"))
    assert "airflow_oa" in sources and any(s.startswith("aoa_") for s in sources)
    objs = sorted((bdir / "obj").glob("*.o"))
    assert [o.stem for o in objs] == sources
    for o in objs:
        desc = subprocess.run(["file", "-b", str(o)], capture_output=True, text=True).stdout
        assert desc.startswith("ELF 32-bit LSB relocatable, ARM, EABI5"), (o.name, desc)
    lib = bdir / "libairflow_oa.a"
    members = subprocess.run(["arm-linux-gnueabi-ar", "t", str(lib)], capture_output=True, text=True).stdout.split()
    assert sorted(members) == [o.name for o in objs]
    # the overlay is in the Paparazzi tree, byte for byte
    for f in (bdir / "overlay").rglob("*"):
        if f.is_file():
            dest = tree / f.relative_to(bdir / "overlay")
            assert dest.is_file() and dest.read_bytes() == f.read_bytes(), dest


def test_make_module_refuses_a_non_paparazzi_tree(tmp_path):
    r = subprocess.run(["make", "--no-print-directory", "module-install", f"BEBOP_DIR={tmp_path}/b",
                        f"PAPARAZZI_HOME={tmp_path}"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "not a Paparazzi tree" in r.stdout + r.stderr


def _cc(cc, flags, includes, src, out):
    return subprocess.run([cc, *flags, *includes, "-c", str(src), "-o", str(out)], capture_output=True, text=True)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
@pytest.mark.parametrize("paparazzi", ["master", "v5"])
def test_glue_and_core_build_warning_free_with_paparazzis_flags(paparazzi, tmp_path):
    """-Werror under Paparazzi's warnings, for each target tree, pprzlink 2.0 and 1.0 headers,
    with and without DOWNLINK / PERIODIC_TELEMETRY (the sends are guarded as in stock modules)."""
    out = _render(tmp_path / "o", paparazzi)
    sends = ("-DDOWNLINK=1", "-DPERIODIC_TELEMETRY=1")
    for protocol in ("2.0", "1.0"):
        for flags in (CFLAGS, [f for f in CFLAGS if f not in sends], [f for f in CFLAGS if f != "-DPERIODIC_TELEMETRY=1"],
                      [f for f in CFLAGS if f != "-DDOWNLINK=1"]):
            for src in sorted((out / MODDIR).glob("*.c")):
                r = _cc("gcc", flags, _includes(out, protocol, paparazzi), src, tmp_path / "x.o")
                assert r.returncode == 0, (paparazzi, protocol, flags, src.name, r.stderr)
    glue = out / MODDIR / "airflow_oa.c"
    nps = [f for f in CFLAGS if f != BOARD] + ["-DUSE_NPS"]
    r = _cc("gcc", nps, _includes(out, paparazzi=paparazzi), glue, tmp_path / "y.o")
    assert r.returncode == 0, r.stderr  # NPS: no RPM feedback, still builds
    if shutil.which(CROSS):
        arm = [*CFLAGS, "-mfloat-abi=softfp", "-mfpu=vfp", "-march=armv7-a"]
        for src in sorted((out / MODDIR).glob("*.c")):
            r = _cc(CROSS, arm, _includes(out, paparazzi=paparazzi), src, tmp_path / "a.o")
            assert r.returncode == 0, (src.name, r.stderr)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_glue_with_a_signing_key_builds_warning_free(tmp_path):
    """A module rendered with a key (docs/signing.md) compiles under Paparazzi's warnings, the key
    from aoa_config.h or from an airframe -D (which overrides it)."""
    out = _render(tmp_path / "o")
    render(load_params(ROOT / "params" / "bebop1.toml"), out, sign_key=bytes(range(32)))
    cfg = (out / MODDIR / "aoa_config.h").read_text()
    assert f'#define AIRFLOW_OA_SIGN_KEY "{bytes(range(32)).hex()}"' in cfg
    glue = out / MODDIR / "airflow_oa.c"
    for extra in ([], ['-DAIRFLOW_OA_SIGN_KEY="' + "ab" * 32 + '"'],
                  ['-DAIRFLOW_OA_SIGN_KEY="' + "ab" * 32 + '"', "-DAIRFLOW_OA_STEPS_DOWNLINK=1"]):
        r = _cc("gcc", [*CFLAGS, *extra], _includes(out), glue, tmp_path / "s.o")
        assert r.returncode == 0, r.stderr
        syms = subprocess.run(["nm", str(tmp_path / "s.o")], capture_output=True, text=True).stdout
        assert "aoa_sign_verifier_init" in syms and "aoa_uplink_verifier" in syms


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_rotor_speeds_come_from_the_board_config_or_the_build_fails(overlay, tmp_path):
    glue = overlay / MODDIR / "airflow_oa.c"
    inc = _includes(overlay)
    # BOARD_CONFIG alone (as Paparazzi's Bebop makefile passes it) selects the RPM feedback
    macros = subprocess.run(["gcc", *CFLAGS, *inc, "-E", "-dM", str(glue)], capture_output=True, text=True)
    assert macros.returncode == 0 and "#define AIRFLOW_OA_BEBOP_RPM 1" in macros.stdout.splitlines()
    assert not any(f == "-DBOARD_BEBOP" for f in CFLAGS)
    # a real board without a rotor-speed source: a compile error, not a silent 0 rpm
    r = _cc("gcc", [f for f in CFLAGS if f != BOARD], inc, glue, tmp_path / "z.o")
    assert r.returncode != 0 and "no rotor-speed source" in r.stderr
    r = _cc("gcc", [*CFLAGS, "-DAIRFLOW_OA_BEBOP_RPM=0"], inc, glue, tmp_path / "z.o")
    assert r.returncode != 0 and "no rotor-speed source" in r.stderr
    # ... unless the state signal is injected (simulation)
    r = _cc("gcc", [*[f for f in CFLAGS if f != BOARD], "-DAIRFLOW_OA_INJECT=1"], inc, glue, tmp_path / "z.o")
    assert r.returncode == 0, r.stderr


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_telemetry_send_without_a_downlink_guard_does_not_compile(overlay, tmp_path):
    """The generated pprzlink headers behave as the real ones: no pprz_msg_send_* without DOWNLINK,
    so the guards in the glue are needed (and this check can fail)."""
    c = tmp_path / "t.c"
    c.write_text('#include "pprzlink/messages.h"\nvoid f(void);\nvoid f(void) { uint8_t a = 0; uint16_t b = 0;\n'
                 "  uint32_t w = 0; pprz_msg_send_RL_POLICY_ACK(0, 0, 1, &b, &a, &a, &w, &b, &w, &b); }\n")
    ok = _cc("gcc", ["-std=gnu99", "-Werror", "-DDOWNLINK=1"], _includes(overlay), c, tmp_path / "t.o")
    bad = _cc("gcc", ["-std=gnu99", "-Werror"], _includes(overlay), c, tmp_path / "t.o")
    assert ok.returncode == 0, ok.stderr
    assert bad.returncode != 0


def _policy_payload(ac_id=1, seq=1, episode=1, flags=1, eps=0.0, explore=0, actions=None, protocol="2.0") -> bytes:
    """An RL_POLICY payload built from codegen.messages (little endian), after a pprzlink 2.0 header
    (sender, receiver, class, id) or a 1.0 one (sender, id)."""
    msg = message("RL_POLICY")
    actions = [int(Action.NO_ACTION)] * 27 if actions is None else actions
    values = {"ac_id": ac_id, "seq": seq, "episode": episode, "flags": flags, "eps_step": eps, "explore": explore}
    fmt = {"uint8": "B", "uint16": "H", "uint32": "I", "float": "f"}
    body = b""
    for f in msg.fields:
        if f.is_array:
            body += bytes([len(actions)]) + bytes(actions)
        else:
            body += struct.pack("<" + fmt[f.type], values.get(f.name, 0))  # signature fields: 0, unsigned
    header = bytes([0, ac_id, 2, msg.id]) if protocol == "2.0" else bytes([0, msg.id])
    return header + body


@pytest.fixture(scope="module", params=["2.0", "1.0"])
def flight(overlay, tmp_path_factory, request):
    """One flight of the glue + core + fake Paparazzi, against pprzlink 2.0 or 1.0 headers."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    protocol = request.param
    work = tmp_path_factory.mktemp("flight")
    logs = work / "logs"
    logs.mkdir()
    exe = _build_fake(overlay, protocol, work, logs)
    run = subprocess.run([str(exe), _policy_payload(protocol=protocol).hex()], capture_output=True, text=True,
                         timeout=60, env={"AOA_LOG_DIR": str(logs)})
    assert run.returncode == 0, run.stderr
    events = [line.split() for line in run.stdout.splitlines()]
    return events, logs


def _build_fake(overlay, protocol, work, logs, position="gps", log_path=None, nps=False, defines=()):
    """The glue + core + fake Paparazzi as one program (logs written under `logs`). position: the
    height's source, "gps" (a GPS module is loaded: USE_GPS, gps_datalink) or "ext_pose"
    (ins_ext_pose, no GPS module). log_path: AIRFLOW_OA_LOG_PATH's -D text (default: `logs` quoted).
    nps: an NPS build (-DUSE_NPS, no Bebop board, as Paparazzi's nps target on board "pc"), with
    the airframe's `defines` (-D flags) on top."""
    tag = f"{position}{'_nps' if nps else ''}"
    exe = work / f"fake_{tag}"
    fake = work / "fake_paparazzi.c"
    fake.write_text(FAKE_PAPARAZZI_C)
    inc = _includes(overlay, protocol)
    extra = [f"-DAIRFLOW_OA_LOG_PATH={log_path}" if log_path else f'-DAIRFLOW_OA_LOG_PATH="{logs}"',
             f"-DFAKE_HDR={HEADER_BYTES if protocol == '2.0' else 2}", *defines]
    if position == "gps":
        extra.append("-DUSE_GPS=1")
    board = [BOARD] if not nps else ["-DUSE_NPS"]
    objs = []
    for src, flags in [*[(p, CFLAGS) for p in sorted((overlay / MODDIR).glob("*.c"))], (fake, FAKE_FLAGS)]:
        obj = work / f"{src.stem}_{tag}.o"
        r = _cc("gcc", [*[f for f in flags if f != BOARD], *board, *extra], inc, src, obj)
        assert r.returncode == 0, (src.name, r.stderr)
        objs.append(str(obj))
    r = subprocess.run(["gcc", *objs, "-o", str(exe), "-lpthread", "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return exe


def test_glue_stale_fix_aborts_the_episode(overlay, tmp_path):
    """The glue's own frozen-source check: a position fix no longer renewed (gps.last_3dfix_*
    unchanged for AIRFLOW_OA_FIX_STALE_TICKS) while GpsFixValid() still holds makes the height
    invalid, and the core aborts the episode and holds the last height (never a descent)."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    logs = tmp_path / "logs"
    logs.mkdir()
    exe = _build_fake(overlay, "2.0", tmp_path, logs)
    run = subprocess.run([str(exe), _policy_payload().hex()], capture_output=True, text=True, timeout=60,
                         env={"AOA_LOG_DIR": str(logs), "AOA_FIX_STOP": "1"})
    assert run.returncode == 0, run.stderr
    events = [line.split() for line in run.stdout.splitlines()]
    eps = _ev(events, "RL_EPISODE")
    assert len(eps) == 1
    outcome, ticks = int(eps[0][4]), int(eps[0][5])
    assert outcome == Outcome.ABORTED
    assert 300 <= ticks <= 300 + 128 + 8  # the fix stopped 300 ticks in, stale 128 ticks later


def _ev(events, kind):
    return [e[1:] for e in events if e[0] == kind]


def test_glue_is_passive_until_the_flight_plan_starts_it(flight):
    events, _ = flight
    start = int(_ev(events, "PHASE")[0][1])
    assert _ev(events, "PHASE")[0][0] == "gain_init_start"
    assert all(int(e[0]) >= start for e in _ev(events, "SET") + _ev(events, "MODE"))
    assert _ev(events, "ABI_BIND") == [["255"]]                      # ABI_BROADCAST by default
    assert _ev(events, "TELEMETRY") == [[str(message("RL_STATUS").id), "1"]]  # on DefaultPeriodic


def test_glue_commands_guidance_in_ned(flight):
    events, _ = flight
    params = load_params(ROOT / "params" / "bebop1.toml")
    sets = [(int(t), int(k), float(v)) for t, k, v in _ev(events, "SET")]
    ctrl = [(int(t), int(c)) for t, c in _ev(events, "CTRL")]
    # master: the glue never changes guidance_v's mode; the flight plan's navigation flies its
    # set-points in NAV_VERTICAL_MODE_GUIDED (CTRL 1) after the granted block's post_call
    assert _ev(events, "MODE") == []
    gain_start = int(_ev(events, "PHASE")[0][1])
    assert [c for t, c in ctrl if t < gain_start] == [2]
    assert any(c == 1 for t, c in ctrl if t >= gain_start)
    # INIT hover at the current height: 1 m up is z = -1 in NED
    assert sets[0][1] == 1 and sets[0][2] == pytest.approx(-params.episode.start_height, abs=1e-3)
    # the descent: 0.3 m/s down is +0.3 in NED
    ep_start = int(_ev(events, "PHASE")[2][1])
    descent = [s for s in sets if s[0] >= ep_start][0]
    assert descent[1] == 2 and descent[2] == pytest.approx(params.guidance.descent_speed)
    # after the crash the module climbs back (negative NED speed) and hovers at the start height
    after = [s for s in sets if s[0] > descent[0]]
    assert any(k == 2 and v < 0 for _, k, v in after)
    assert after[-1][1] == 1 and after[-1][2] == pytest.approx(-params.episode.start_height, abs=1e-3)
    # stopping gives vertical guidance back to the flight plan, in the same tick
    stop = int(_ev(events, "PHASE")[-1][1]) - 2
    assert ctrl[-1][1] == 2 and stop <= ctrl[-1][0] <= stop + 1
    assert _ev(events, "PHASE")[-1][2] == "1"                        # episodes_finished()


def test_policy_ack_busy_then_accepted(flight):
    events, _ = flight
    acks = _ev(events, "RL_POLICY_ACK")
    busy = message("RL_POLICY_ACK").fields[1].values.split("|").index("BUSY")
    # tick, default channel/device, ac_id, seq, reason
    assert [a[1:] for a in acks] == [["1", "1", "1", str(busy)], ["1", "1", "1", "0"]]


def test_episode_reported_after_its_log_is_written(flight):
    events, logs = flight
    eps = _ev(events, "RL_EPISODE")
    assert len(eps) == 1
    _, on_default, ac_id, episode, outcome, ticks, z_end, seq, log_index = eps[0]
    assert (on_default, ac_id, episode, seq) == ("1", "1", "1", "1")
    assert int(outcome) == Outcome.CRASH and float(z_end) <= 0.05
    # 0.95 m at 0.3 m/s, reached after the fake vehicle's 0.1 s speed lag
    assert int(ticks) == pytest.approx((0.95 / 0.3 + 0.1) * 512, rel=0.02)
    path = logs / f"ep{int(log_index)}.csv"
    lines = path.read_text().splitlines()
    assert lines[0] == ",".join(NAMES)
    # one trailer line after the episode's rows (docs/episode_log.md), checked
    # here independently: row count, zlib.crc32 of the rows as written, the RL_EPISODE fields
    trailers = [i for i, ln in enumerate(lines) if ln.startswith("#")]
    assert len(trailers) == 1
    k = trailers[0]
    tag, t_ep, t_seq, t_rows, t_outcome, _reward, t_crc = lines[k].split(",")
    assert (tag, t_ep, t_seq, t_outcome) == ("#END", episode, seq, outcome)
    assert int(t_rows) == k - 1 == int(ticks) + 1
    assert int(t_crc, 16) == zlib.crc32(("\n".join(lines[1:k]) + "\n").encode())
    rows = [dict(zip(NAMES, ln.split(","))) for ln in lines[1:k] + lines[k + 1:]]
    assert rows and all(r["episode"] == str(int(log_index)) for r in rows)
    # what the critic would have fetched on RL_EPISODE already holds the whole episode and its trailer
    n_at_send = int(_ev(events, "LOG_LINES_AT_EPISODE")[0][0])
    assert n_at_send >= k + 1
    seen = [int(r["phase"]) for r in rows[: k - 1]]
    assert int(Phase.ACTIVE) in seen and seen[-1] == int(Phase.RETURN)
    # rows are consecutive ticks: nothing lost, nothing doubled
    ticks_col = [int(r["tick"]) for r in rows]
    assert ticks_col == list(range(ticks_col[0], ticks_col[0] + len(ticks_col)))
    # nothing was lost to a full ring (the writer kept up) and no write failed
    last_status = _ev(events, "RL_STATUS")[-1]
    assert (last_status[7], last_status[8]) == ("0", "0"), "log_errors / log_dropped (machine too slow?)"
    # the glue sends the configuration hash the core computed, the profile's (codegen.config_hash)
    assert {int(e[11]) for e in _ev(events, "RL_STATUS")} == {config_hash(load_params(ROOT / "params" / "bebop1.toml"))}
    # the rotor-gain initialisation went to ep0.csv
    ep0 = (logs / "ep0.csv").read_text().splitlines()
    assert ep0[0] == ",".join(NAMES) and any(ln.split(",")[2] == str(int(Phase.INIT)) for ln in ep0[1:])


def test_pprzlink_getters_match_message_layout(tmp_path):
    """The generated DL_RL_POLICY_<field> getters read codegen.messages' offsets."""
    gen = tmp_path / "gen"
    for rel, text in pprzlink_headers().items():
        (gen / rel).parent.mkdir(parents=True, exist_ok=True)
        (gen / rel).write_text(text)
    payload = _policy_payload(ac_id=7, seq=513, episode=42, flags=1, eps=0.25, explore=0x12345, actions=[3] * 27)
    c = tmp_path / "t.c"
    c.write_text('#include <stdio.h>\n#include "pprzlink/dl_protocol.h"\n'
                 "int main(void){ uint8_t b[] = {" + ",".join(str(x) for x in payload) + "};\n"
                 ' printf("%u %u %u %u %.3f %lx %u %u\\n", DL_RL_POLICY_ac_id(b), DL_RL_POLICY_seq(b),'
                 " DL_RL_POLICY_episode(b), DL_RL_POLICY_flags(b), (double)DL_RL_POLICY_eps_step(b),"
                 " (unsigned long)DL_RL_POLICY_explore(b), DL_RL_POLICY_policy_length(b), DL_RL_POLICY_policy(b)[26]);"
                 " return 0; }\n")
    exe = tmp_path / "t"
    r = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{gen}", f"-I{API}", str(c), "-o",
                        str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True).stdout.split()
    assert out == ["7", "513", "42", "1", "0.250", "12345", "27", "3"]
    assert HEADER_BYTES == 4


#: failsafe path -> what takes vertical control away in the fake Paparazzi (main(), AOA_SCENARIO)
FAILSAFES = {
    "home": "autopilot_set_mode(AP_MODE_HOME) mid-episode (datalink lost, too far, max altitude)",
    "gcs_block": "a block clicked in the GCS 100 ticks into a save",
    "rc": "RC manual mid-episode, then back to AUTO2 in the Episodes block",
    "datalink": "no uplink for 6 s: the flight plan's exception derouting to 'land here'",
    "kill": "AP_MODE_KILL mid-episode",
}


@pytest.fixture(scope="module")
def fake_gps(overlay, tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    work = tmp_path_factory.mktemp("failsafe")
    (work / "logs").mkdir()
    return _build_fake(overlay, "2.0", work, work / "logs"), work / "logs"


@pytest.mark.parametrize("scenario", sorted(FAILSAFES))
def test_failsafe_takes_vertical_control_away_for_good(fake_gps, scenario):
    """Each failsafe path: the module lets go within one tick (CTRL leaves 1, the module's guided
    set-points, and no SET follows), the running episode ends ABORTED, and the module does not fly
    again until the Episodes block is entered anew (for 'land here' it never does: landing stops
    the episodes)."""
    exe, logs = fake_gps
    save_all = [int(Action.SAVE)] * 27
    first = _policy_payload(seq=1, episode=1, flags=1 if scenario == "gcs_block" else 0,
                            actions=save_all if scenario == "gcs_block" else None)
    second = _policy_payload(seq=2, episode=2)
    run = subprocess.run([str(exe), first.hex(), second.hex()], capture_output=True, text=True, timeout=120,
                         env={"AOA_LOG_DIR": str(logs), "AOA_SCENARIO": scenario})
    assert run.returncode == 0, run.stderr
    events = [line.split() for line in run.stdout.splitlines()]
    event = int(_ev(events, "EVENT")[0][0])
    if scenario == "datalink":  # the exception fires at the next navigation cycle: the block change
        event = int([b for b in _ev(events, "BLOCK") if b[1] == "3"][0][0])
    ctrl = [(int(t), int(c)) for t, c in _ev(events, "CTRL")]
    sets = [int(t) for t, _k, _v in _ev(events, "SET")]
    # flying the module's set-points when it happened (a save under way for gcs_block)
    assert [c for t, c in ctrl if t < event][-1] == 1
    if scenario == "gcs_block":
        assert [int(k) for t, k, _v in _ev(events, "SET") if int(t) <= event][-1] == 3  # throttle: the save
    released = [t for t, c in ctrl if t >= event and c != 1][0]
    assert released <= event + 1, (scenario, event, ctrl)
    # the episode under way ends ABORTED, reported once
    eps = _ev(events, "RL_EPISODE")
    assert int(eps[0][4]) == Outcome.ABORTED and int(eps[0][3]) == 1
    assert _ev(events, "MODE") == []  # master: the glue never touches guidance_v's mode
    phases = {p[0]: int(p[1]) for p in _ev(events, "PHASE")}
    if scenario == "datalink":
        assert not [t for t in sets if t > event] and not [c for t, c in ctrl if t > event and c == 1]
        assert _ev(events, "PHASE")[-1][2] == "1"  # episodes_finished(): landing ended them
        return
    reenter = phases["reenter"]
    # no set-point and no guided tick from the event until the Episodes block is entered anew,
    # although the autopilot is back in NAV (AUTO2) in the Episodes block for 1000 ticks first
    assert not [t for t in sets if event < t < reenter]
    assert not [c for t, c in ctrl if event < t < reenter and c == 1]
    back_in_nav = [int(a[0]) for a in _ev(events, "AP") if a[1] == "13"]
    assert scenario == "gcs_block" or (back_in_nav and back_in_nav[-1] < reenter - 900)
    # entered anew: control again, the next policy's episode flown to its end
    assert [t for t, c in ctrl if t >= reenter and c == 1]
    assert len(eps) == 2 and int(eps[1][3]) == 2 and int(eps[1][4]) != Outcome.ABORTED


@pytest.mark.parametrize("case", ["budget", "no_budget", "policy", "rotors", "position"])
def test_episodes_finished_by_budget_or_giving_up(fake_gps, case):
    """airflow_oa_episodes_finished(), the flight plan's way out of the Episodes block: true once
    the episode budget (a GCS setting) is spent, or when the module gave up for lack of a policy
    at the start point, of rotor speeds or of a valid position, each after its timeout (flight.*,
    GCS settings; airflow_oa_gave_up says which); false while none of them holds."""
    exe, logs = fake_gps
    env = {"AOA_LOG_DIR": str(logs)}
    pols = [_policy_payload(seq=1, episode=1).hex()]
    if case in ("budget", "no_budget"):
        env["AOA_BUDGET"] = "1" if case == "budget" else "0"
        pols.append(_policy_payload(seq=2, episode=2).hex())
    elif case == "policy":       # no second policy: 3 s at the start point, 1 s allowed
        env["AOA_NO_POLICY_S"] = "1"
    else:                        # 300 ticks into the episode; the profile allows 1 s
        env["AOA_RPM_STOP" if case == "rotors" else "AOA_FIX_STOP"] = "1"
    run = subprocess.run([str(exe), *pols], capture_output=True, text=True, timeout=120, env=env)
    assert run.returncode == 0, run.stderr
    events = [line.split() for line in run.stdout.splitlines()]
    done = [(int(f), int(g)) for _t, f, g in _ev(events, "DONE")]
    waited = [(int(f), int(g)) for _t, f, g in _ev(events, "WAITED")][0]
    if case == "budget":         # the first episode spends it: finished, though no one gave up
        assert done[0] == (1, 0)
    elif case == "no_budget":    # 0: no limit; two episodes and the default 60 s wait: going on
        assert done == [(0, 0), (0, 0)] and waited == (0, 0)
    else:
        why = {"policy": 3, "rotors": 2, "position": 1}[case]   # AIRFLOW_OA_GAVE_UP_*
        assert waited == (1, why)
        if case == "policy":
            assert done == [(0, 0)]  # not while the episode flew


def test_ins_ext_pose_height_is_fresh_only_with_this_aircrafts_poses(overlay, tmp_path):
    """Without a GPS module (ins_ext_pose) the height is valid while EXTERNAL_POSE messages for this
    aircraft arrive (airflow_oa_parse_EXTERNAL_POSE, the module XML's datalink binding): the flight
    flies its episode to a crash as with gps_datalink; when only other aircraft's poses arrive,
    the height goes stale and the episode ends ABORTED, as with a stale GPS fix."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    logs = tmp_path / "logs"
    logs.mkdir()
    exe = _build_fake(overlay, "2.0", tmp_path, logs, position="ext_pose")
    syms = subprocess.run(["nm", str(tmp_path / "airflow_oa_ext_pose.o")], capture_output=True, text=True).stdout
    assert " gps" not in syms  # no reference to the GPS module's state
    ok = subprocess.run([str(exe), _policy_payload().hex()], capture_output=True, text=True, timeout=60,
                        env={"AOA_LOG_DIR": str(logs)})
    assert ok.returncode == 0, ok.stderr
    eps = _ev([ln.split() for ln in ok.stdout.splitlines()], "RL_EPISODE")
    assert len(eps) == 1 and int(eps[0][4]) == Outcome.CRASH
    stale = subprocess.run([str(exe), _policy_payload().hex()], capture_output=True, text=True, timeout=60,
                           env={"AOA_LOG_DIR": str(logs), "AOA_FIX_STOP": "1", "AOA_POSE_OTHER_AC": "1"})
    assert stale.returncode == 0, stale.stderr
    eps = _ev([ln.split() for ln in stale.stdout.splitlines()], "RL_EPISODE")
    assert len(eps) == 1 and int(eps[0][4]) == Outcome.ABORTED
    assert 300 <= int(eps[0][5]) <= 300 + 128 + 8


def test_log_path_default_compiles_as_an_airframe_passes_it(overlay, tmp_path):
    """The module XML's documented AIRFLOW_OA_LOG_PATH, copied into an airframe <define>, reaches the
    sources as -DAIRFLOW_OA_LOG_PATH=<value>: that compiles, and the logs land in that directory
    (bare path, Paparazzi's convention; a C string works too)."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    import xml.etree.ElementTree as ET
    doc = ET.parse(overlay / "conf/modules/airflow_oa.xml").getroot()
    value = [d.get("value") for d in doc.findall("doc/define") if d.get("name") == "AIRFLOW_OA_LOG_PATH"][0]
    assert value == "/data/ftp/internal_000/airflow_oa"
    writer = overlay / MODDIR / "airflow_oa_log_writer.c"
    r = _cc("gcc", [*CFLAGS, f"-DAIRFLOW_OA_LOG_PATH={value}"], _includes(overlay), writer, tmp_path / "w.o")
    assert r.returncode == 0, r.stderr
    for form in ("bare", "quoted"):
        logs = tmp_path / f"logs_{form}" / "airflow_oa"
        logs.parent.mkdir()
        exe = _build_fake(overlay, "2.0", tmp_path, logs, log_path=str(logs) if form == "bare" else f'"{logs}"')
        run = subprocess.run([str(exe), _policy_payload().hex()], capture_output=True, text=True, timeout=60,
                             env={"AOA_LOG_DIR": str(logs)})
        assert run.returncode == 0, run.stderr
        assert (logs / "ep1.csv").is_file() and (logs / "ep0.csv").is_file(), form


def test_glue_with_a_key_signs_its_downlink(overlay, tmp_path):
    """With AIRFLOW_OA_SIGN_KEY the glue signs RL_POLICY_ACK, RL_EPISODE, RL_STATUS and RL_STEPS
    (docs/signing.md): the fake packs each message's fields itself, and harness.signing (hashlib)
    accepts every signature with the vehicle's key, on link DOWNLINK_SIGN_LINK, timestamps strictly
    increasing and near the wall clock; another key refuses them all. The log writer signs the
    episode log's trailer: the ground's reader accepts it, and refuses it once a row is altered
    (its CRC-32 recomputed)."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    from codegen.messages import DOWNLINK_SIGN_LINK, GROUND_SIGN_LINK
    from harness import signing
    from harness.module import policy_payload
    key = bytes(range(40, 72))
    logs = tmp_path / "logs"
    logs.mkdir()
    exe = _build_fake(overlay, "2.0", tmp_path, logs, defines=[f'-DAIRFLOW_OA_SIGN_KEY="{key.hex()}"',
                                                               "-DAIRFLOW_OA_STEPS_DOWNLINK=1"])
    pol = policy_payload(1, 1, 1, [int(Action.NO_ACTION)] * 27, flags=1, receiver=1,
                         signer=signing.Signer(key, GROUND_SIGN_LINK))
    t0 = signing.now_timestamp()
    run = subprocess.run([str(exe), pol.hex()], capture_output=True, text=True, timeout=60,
                         env={"AOA_LOG_DIR": str(logs)})
    assert run.returncode == 0, run.stderr
    events = [line.split() for line in run.stdout.splitlines()]
    signed = _ev(events, "SIGNED")
    kinds = {e[0] for e in signed}
    assert {"RL_POLICY_ACK", "RL_EPISODE", "RL_STATUS", "RL_STEPS"} <= kinds, kinds
    assert len(_ev(events, "RL_STATUS")) == len([e for e in signed if e[0] == "RL_STATUS"])  # every one signed
    good, other = signing.Verifier(key), signing.Verifier(bytes(32))
    stamps = []
    for _name, payload, trailer in signed:
        frame = bytes.fromhex(payload) + bytes.fromhex(trailer)
        assert other.check(frame) == "bad_mac"
        assert good.check(frame) == "ok", (_name, payload, trailer)
        _, link, ts, _ = signing.split(frame)
        assert link == DOWNLINK_SIGN_LINK
        stamps.append(ts)
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert t0 - 2 * 100_000 <= stamps[0] <= signing.now_timestamp() + 100_000   # time(): 1 s resolution
    from codegen.messages import LOG_SIGN_LINK
    from harness.episode_log import EpisodeLogError, check_signature, load_episode
    log = logs / "ep1.csv"
    ep = load_episode(log, load_params(ROOT / "params" / "bebop1.toml"))
    assert ep.trailer.signature is not None and ep.trailer.signature[0] == LOG_SIGN_LINK
    check_signature(ep.trailer, signing.Verifier(key), str(log))
    with pytest.raises(EpisodeLogError, match="wrong signature"):
        check_signature(ep.trailer, signing.Verifier(bytes(32)), str(log))
    header, first, *rest = log.read_text().splitlines(keepends=True)
    end = next(k for k, r in enumerate(rest) if r.startswith("#END,"))
    cells = first.rstrip("\n").split(",")
    cells[-1] = "7" if cells[-1] != "7" else "8"      # an altered cell the critic does not read
    body = "".join([",".join(cells) + "\n", *rest[:end]])
    t = rest[end].split(",")
    t[6] = f"{zlib.crc32(body.encode()):08x}"
    log.write_text(header + body + ",".join(t))
    forged = load_episode(log, load_params(ROOT / "params" / "bebop1.toml"))   # CRC, rows, reward agree
    with pytest.raises(EpisodeLogError, match="wrong signature"):
        check_signature(forged.trailer, signing.Verifier(key), str(log))


def test_the_log_writer_keeps_the_newest_acknowledged_logs(overlay, tmp_path):
    """Retention on board (AIRFLOW_OA_LOG_KEEP=1): four episodes flown; opening ep<e>.csv (its
    policy acknowledged every log before e) removes ep<e-2>.csv: ep3.csv (the newest acknowledged)
    and ep4.csv stay, with ep0.csv (the initialisation) untouched."""
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    logs = tmp_path / "logs"
    logs.mkdir()
    exe = _build_fake(overlay, "2.0", tmp_path, logs, defines=["-DAIRFLOW_OA_LOG_KEEP=1"])
    pols = [_policy_payload(seq=k, episode=k).hex() for k in range(1, 5)]
    run = subprocess.run([str(exe), *pols], capture_output=True, text=True, timeout=120,
                         env={"AOA_LOG_DIR": str(logs), "AOA_BUDGET": "0"})
    assert run.returncode == 0, run.stderr
    assert len(_ev([ln.split() for ln in run.stdout.splitlines()], "RL_EPISODE")) == 4
    assert sorted(p.name for p in logs.glob("ep*.csv")) == ["ep0.csv", "ep3.csv", "ep4.csv"]


#: the integer core as the module XML builds it for the STM32 boards (AIRFLOW_OA_NUMERIC fixed)
def _fixed_section(overlay) -> tuple[list[str], list[str]]:
    """(the sources, the -D flags) of the module XML's makefile sections for AIRFLOW_OA_NUMERIC
    fixed: the unconditional section's files and the fixed section's defines and files."""
    import xml.etree.ElementTree as ET
    root = ET.parse(overlay / "conf/modules/airflow_oa.xml").getroot()
    files, defines = [], []
    for mk in root.findall("makefile"):
        cond = mk.get("cond")
        if cond is None or cond == "ifeq ($(AIRFLOW_OA_NUMERIC),fixed)":
            files += [f.get("name") for f in mk.findall("file")]
            defines += [f"-D{d.get('name')}={d.get('value')}" for d in mk.findall("define") if d.get("cond") is None]
    return files, defines


def test_module_xml_selects_the_fixed_core_without_the_log_for_stm32(overlay):
    import xml.etree.ElementTree as ET
    root = ET.parse(overlay / "conf/modules/airflow_oa.xml").getroot()
    conf = [c for mk in root.findall("makefile") for c in mk.findall("configure")]
    assert [c.get("name") for c in conf] == ["AIRFLOW_OA_NUMERIC"]
    assert conf[0].get("default") == "$(if $(filter stm32 chibios,$(ARCH)),fixed,float)"
    files, defines = _fixed_section(overlay)
    assert defines == ["-DAOA_FIXED=1", "-DAOA_LOG_RING=0"]
    assert "airflow_oa_log_writer.c" not in files and "airflow_oa.c" in files
    every = sorted(p.name for p in (overlay / MODDIR).glob("*.c"))
    assert sorted(files + ["airflow_oa_log_writer.c"]) == every
    # the float sections (Bebop, NPS) keep the writer thread and the airframe's ring size
    floats = [mk for mk in root.findall("makefile") if mk.get("cond") == "ifeq ($(AIRFLOW_OA_NUMERIC),float)"]
    assert [f.get("name") for f in floats[0].findall("file")] == ["airflow_oa_log_writer.c"]
    assert floats[0].find("flag").get("value") == "pthread"
    assert floats[0].find("define").get("value") == "$(AIRFLOW_OA_LOG_RING)"
    # every variant: the airframe's AIRFLOW_OA_STEPS_MAX sizes the RL_STEPS buffer (AOA_STEPS_MAX,
    # aoa_core.h's default the longest episode's decisions otherwise), documented as a configure
    common = [mk for mk in root.findall("makefile") if mk.get("cond") is None][0]
    steps = [d for d in common.findall("define") if d.get("name") == "AOA_STEPS_MAX"]
    assert [(d.get("value"), d.get("cond")) for d in steps] == [("$(AIRFLOW_OA_STEPS_MAX)", "ifdef AIRFLOW_OA_STEPS_MAX")]
    doc = {c.get("name"): c.get("description") for c in root.find("doc").findall("configure")}
    core_h = (overlay / MODDIR / "aoa_core.h").read_text()
    default = re.search(r"#define AOA_STEPS_MAX (\d+)", core_h).group(1)
    assert f"default the longest episode's, {default}," in doc["AIRFLOW_OA_STEPS_MAX"]


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None,
                    reason="arm-none-eabi-gcc not installed (`make setup` installs gcc-arm-none-eabi)")
def test_the_fixed_module_builds_for_a_cortex_m4_with_paparazzis_flags(overlay, tmp_path):
    """The STM32 variant (the XML's fixed section) with arm-none-eabi-gcc for a Cortex-M4F under
    Paparazzi's warnings, -Werror: the core's objects hold no FPU instruction (the integer core;
    only the glue converts Paparazzi's floats), and nothing calls the log writer, the CSV logger or
    pthread. No rotor-speed source on such a board here: paper mode (AIRFLOW_OA_INJECT)."""
    files, defines = _fixed_section(overlay)
    m4 = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-Os"]
    flags = [*m4, *[f for f in CFLAGS if f != BOARD], *defines, "-DAIRFLOW_OA_INJECT=1", "-DUSE_GPS=1"]
    objs = {}
    for name in files:
        obj = tmp_path / name.replace(".c", ".o")
        r = _cc("arm-none-eabi-gcc", flags, _includes(overlay), overlay / MODDIR / name, obj)
        assert r.returncode == 0, (name, r.stderr)
        objs[name] = obj
    vfp = re.compile(r"^\s+[0-9a-f]+:\s+[0-9a-f ]+\s+v[a-z]+(\.[a-z0-9]+)*\s", re.M)
    for name, obj in objs.items():
        text = subprocess.run(["arm-none-eabi-objdump", "-d", str(obj)], capture_output=True, text=True,
                              check=True).stdout
        if name.startswith("aoa_"):
            assert not vfp.search(text), f"{name}: an FPU instruction in the integer core"
        elif name == "airflow_oa.c":
            assert vfp.search(text)   # the glue's float conversions: the check sees VFP code
    undef = subprocess.run(["arm-none-eabi-nm", "-u", *map(str, objs.values())], capture_output=True, text=True,
                           check=True).stdout.split()
    assert not [s for s in undef if s.startswith(("aoa_log_", "airflow_oa_log_writer", "pthread_", "aoa_fmt_"))]


def _fixed_flight(overlay, work, defines):
    logs = work / "logs"
    logs.mkdir()
    exe = _build_fake(overlay, "2.0", work, logs, defines=defines)
    run = subprocess.run([str(exe), _policy_payload().hex()], capture_output=True, text=True, timeout=60,
                         env={"AOA_LOG_DIR": str(logs)})
    assert run.returncode == 0, run.stderr
    return [line.split() for line in run.stdout.splitlines()], logs


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_the_fixed_glue_flies_the_episode_the_float_glue_flies(overlay, tmp_path):
    """The glue + the integer core without a log ring (the XML's fixed defines) in the fake
    Paparazzi's closed loop (the accelerometer's BFP straight into Q AOA_QR, the rest converted):
    the same guidance set-points as the float glue (within 2 ticks, 1e-3), the same ACKs, the same episode
    (outcome, length within 2 ticks, z_end), sent at once with log_index 0 and no log file; the
    telemetry's floats (F_ext,z/m, k/m) as the float core's."""
    _, defines = _fixed_section(overlay)
    (tmp_path / "f").mkdir()
    (tmp_path / "x").mkdir()
    fl, fl_logs = _fixed_flight(overlay, tmp_path / "f", ())
    fx, fx_logs = _fixed_flight(overlay, tmp_path / "x", tuple(defines))
    assert _ev(fx, "RL_POLICY_ACK") == _ev(fl, "RL_POLICY_ACK")
    sets = lambda ev: [(int(t), int(k), float(v)) for t, k, v in _ev(ev, "SET")]   # noqa: E731
    a, b = sets(fl), sets(fx)      # each a change of set-point: hover, descent, climb, hover
    assert len(a) == len(b) >= 4 and [k for _, k, _ in a] == [k for _, k, _ in b]
    assert all(abs(s[0] - t[0]) <= 2 and abs(s[2] - t[2]) <= 1e-3 for s, t in zip(a, b)), (a, b)
    (e_fl,), (e_fx,) = _ev(fl, "RL_EPISODE"), _ev(fx, "RL_EPISODE")
    assert e_fx[1:5] == e_fl[1:5] and e_fx[7] == e_fl[7]         # channel, ac, episode, outcome, policy
    assert abs(int(e_fx[5]) - int(e_fl[5])) <= 2 and abs(float(e_fx[6]) - float(e_fl[6])) <= 0.01
    assert e_fl[8] == "1" and e_fx[8] == "0"                     # no ring: codegen.protocol.LOG_INDEX_NONE
    assert list(fl_logs.glob("*.csv")) and not list(fx_logs.glob("*.csv"))
    st_fl, st_fx = _ev(fl, "RL_STATUS"), _ev(fx, "RL_STATUS")
    assert min(len(st_fx), len(st_fl)) > 3 and abs(len(st_fx) - len(st_fl)) <= 1  # the float glue waits for its log
    for s, t in zip(st_fl, st_fx):
        assert s[2] == t[2] and abs(float(s[4]) - float(t[4])) <= 0.05          # phase, F_ext,z/m
        assert float(t[6]) == pytest.approx(float(s[6]), rel=1e-3)              # k/m
        params = load_params(ROOT / "params" / "bebop1.toml")                   # the configuration hash
        assert (int(s[11]), int(t[11])) == (config_hash(params), config_hash(params, numeric="fixed"))


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_the_variants_without_a_ring_build_warning_free(overlay, tmp_path):
    """Every source under Paparazzi's warnings, -Werror, for the integer core (the XML's fixed
    defines) and for the float core with the airframe's AIRFLOW_OA_LOG_RING 0: on the Bebop board,
    in NPS, and in NPS with its paper-mode signal."""
    _, fixed = _fixed_section(overlay)
    boards = [[], ["-DUSE_NPS"], ["-DUSE_NPS", "-DAIRFLOW_OA_NPS_SIGNAL=1"]]
    for variant in (fixed, ["-DAOA_LOG_RING=0"]):
        for board in boards:
            flags = [*[f for f in CFLAGS if f != BOARD or not board], *board, *variant]
            for src in sorted((overlay / MODDIR).glob("*.c")):
                r = _cc("gcc", flags, _includes(overlay), src, tmp_path / "v.o")
                assert r.returncode == 0, (variant, board, src.name, r.stderr)


def test_glue_downlinks_the_steps_its_log_holds(overlay, tmp_path):
    """AIRFLOW_OA_STEPS_DOWNLINK=1: before RL_EPISODE the glue sends the episode's steps in RL_STEPS
    parts (docs/wire.md); put together and checked by the ground's reader (harness.telemetry_steps)
    they are the steps harness.episode_log reads from the ep<N>.csv the glue wrote: learning
    without FTP learns the same."""
    from harness.episode_log import load_episode
    from harness.telemetry_steps import episode_of_parts
    logs = tmp_path / "logs"
    logs.mkdir()
    exe = _build_fake(overlay, "2.0", tmp_path, logs, defines=["-DAIRFLOW_OA_STEPS_DOWNLINK=1"])
    run = subprocess.run([str(exe), _policy_payload().hex()], capture_output=True, text=True, timeout=60,
                         env={"AOA_LOG_DIR": str(logs)})
    assert run.returncode == 0, run.stderr
    events = [ln.split() for ln in run.stdout.splitlines()]
    kinds = [e[0] for e in events]
    sent = _ev(events, "RL_STEPS")
    assert sent and kinds.index("RL_EPISODE") > max(i for i, k in enumerate(kinds) if k == "RL_STEPS")
    names = ("ac_id", "episode", "policy_seq", "part", "parts", "count", "outcome")
    parts = [{**dict(zip(names, map(int, e[1:8]))), "reward": float(e[8]), "crc32": int(e[9]),
              "steps": list(bytes.fromhex(e[10] if len(e) > 10 else ""))} for e in sent]
    assert {p["ac_id"] for p in parts} == {1} and len(parts) == parts[0]["parts"] > 1
    params = load_params(ROOT / "params" / "bebop1.toml")
    got, want = episode_of_parts(parts, params), load_episode(logs / "ep1.csv", params)
    for k in ("states", "actions", "rewards", "explore"):
        assert getattr(got, k).tolist() == getattr(want, k).tolist()
    assert (got.outcome, got.total_reward, got.episode) == (want.outcome, want.total_reward, want.episode)
    assert got.outcome == Outcome.CRASH


# ---- the ceiling and wall tasks (docs/flight_plans.md): the glue flies the task's axis ----
#: the fake's build for each task: FAKE_TASK, and paper mode (AIRFLOW_OA_INJECT: the core's inertial
#: height check is the ground's vertical one, docs/flight_plans.md "Before flying")
TASK_DEFINES = {"ceiling": ("-DFAKE_TASK=1", "-DAIRFLOW_OA_INJECT=1"), "wall": ("-DFAKE_TASK=2", "-DAIRFLOW_OA_INJECT=1")}


@pytest.fixture(scope="module", params=sorted(TASK_DEFINES))
def task_fake(tmp_path_factory, request):
    if shutil.which("gcc") is None:
        pytest.skip("gcc not installed")
    task = request.param
    overlay = _render(tmp_path_factory.mktemp(f"overlay_{task}"), task=task)
    work = tmp_path_factory.mktemp(f"fake_{task}")
    (work / "logs").mkdir()
    exe = _build_fake(overlay, "2.0", work, work / "logs", defines=TASK_DEFINES[task])
    params = load_params(ROOT / "params" / "bebop1.toml", overlays=[f"tasks/{task}"])
    return task, exe, work / "logs", params


def _fly(exe, logs, policies, scenario=None):
    env = {"AOA_LOG_DIR": str(logs)}
    if scenario:
        env["AOA_SCENARIO"] = scenario
    run = subprocess.run([str(exe), *[p.hex() for p in policies]], capture_output=True, text=True, timeout=120,
                         env=env)
    assert run.returncode == 0, run.stderr
    return [line.split() for line in run.stdout.splitlines()]


def test_task_episode_flies_the_tasks_axis_and_saves_away(task_fake, tmp_path):
    """One episode into the obstacle (the safety controller's crash at z_term), one saved at once:
    the ceiling's on vertical guidance with the distance's sign (an approach climbs, NED up; the
    return and the save descend), the wall's on guidance_h's guided velocity and position along the
    heading (east for heading 0, facing it: psi 90 deg), with no vertical set-point at all."""
    task, exe, _logs, params = task_fake
    ep, gd = params.episode, params.guidance
    crash = _policy_payload(seq=1, episode=1, flags=0)
    save = _policy_payload(seq=2, episode=2, flags=0, actions=[int(Action.SAVE)] * 27)
    events = _fly(exe, tmp_path, [crash, save])
    phases = _ev(events, "PHASE")
    ep_start = int(phases[2][1])
    eps = _ev(events, "RL_EPISODE")
    assert len(eps) == 2
    assert int(eps[0][4]) == Outcome.CRASH and float(eps[0][6]) <= ep.z_term + 0.01
    # from the start distance to the crash distance at the approach speed, after the fake's 0.1 s
    # vertical lag (its horizontal axis has none)
    lag = 0.1 if task == "ceiling" else 0.0
    assert int(eps[0][5]) == pytest.approx(((ep.start_height - ep.z_term) / gd.descent_speed + lag) * 512, rel=0.01)
    assert int(eps[1][4]) != Outcome.CRASH and float(eps[1][6]) > ep.z_ge
    crashed = int(eps[0][0])
    assert _ev(events, "MODE") == []
    final = {e[0]: float(e[1]) for e in events if e[0] in ("Z", "X")}
    if task == "ceiling":
        ceiling = load_params(ROOT / "params" / "bebop1_truth.toml").ceiling.height  # the one key of where it is
        assert _ev(events, "HSET") == []
        # (tick, kind, NED value): 1 z, 2 vz
        sets = [(int(t), int(k), float(v)) for t, k, v in _ev(events, "SET")]
        along = [(t, k, v) for t, k, v in sets if t >= ep_start]
        start_z = -(ceiling - ep.start_height)   # NED z of START, start_height below the ceiling
    else:
        wall = params.flight.arena_x_max  # heading 0: the wall at the arena's east edge
        assert _ev(events, "SET") == []                                          # the height is the flight plan's
        assert [int(c) for _, c in _ev(events, "CTRL")].count(1) == 0
        assert float(_ev(events, "HEADING")[0][1]) == pytest.approx(math.pi / 2)  # facing east (NED psi)
        hsets = [(int(t), int(k), float(n), float(e)) for t, k, n, e in _ev(events, "HSET")]
        assert all(n == pytest.approx(0.0, abs=1e-6) for _t, _k, n, _e in hsets)  # along the heading only
        # (tick, kind, value along the heading as the ceiling's NED sign: toward the obstacle negative)
        along = [(t, k - 3, -e) for t, k, _n, e in hsets if t >= ep_start]
        start_z = -(wall - ep.start_height)      # east of START, negated like the rest
    approach = along[0]
    assert approach[1:] == (2, pytest.approx(-gd.descent_speed))                 # toward the obstacle
    assert any(k == 2 and v > 0 for t, k, v in along if approach[0] < t <= crashed)  # the return: away
    hover = [a for a in along if a[0] > crashed and a[1] == 1][0]
    assert hover[2] == pytest.approx(start_z, abs=1e-3)                          # back at START
    second = [a for a in along if a[0] > hover[0]]
    assert second[0][1:] == (2, pytest.approx(-gd.descent_speed))
    assert second[1][1:] == (2, pytest.approx(ep.save_climb_speed))              # the save: away
    if task == "ceiling":
        assert final["Z"] == pytest.approx(ceiling - ep.start_height, abs=0.01)
        assert any(c == "1" for _, c in _ev(events, "CTRL"))
    else:
        assert final["X"] == pytest.approx(wall - ep.start_height, abs=0.01)
        assert final["Z"] == pytest.approx(1.5, abs=0.01)
    # "Go to start" placed the targets from the settings' defaults: where the flight plan has them
    wps = {int(e[1]): tuple(map(float, e[2:5])) for e in _ev(events, "WP")}
    if task == "ceiling":
        assert wps[1][2] == pytest.approx(ceiling - ep.start_height) and wps[2][2] == wps[1][2]  # START, CLIMB
    else:
        assert wps[1] == pytest.approx((wall - ep.start_height, 0.0, 1.5)) and wps[2] == pytest.approx((wall, 0.0, 1.5))


#: a GCS setting of where the obstacle is, changed before the flight: (the fake's variable, value)
SETTING = {"ceiling": ("AOA_CEILING_Z", 3.2), "wall": ("AOA_WALL_DIST", 3.0)}


def test_task_setting_moves_what_the_flight_plan_flies_to(task_fake, tmp_path):
    """The ceiling 0.3 m lower (ceiling_z) or the wall 0.5 m nearer (wall_dist) than the defaults:
    "Go to start" moves START start_height from it (CLIMB with it; WALL onto it), the plan flies
    the vehicle there, the episode crashes at z_term from the obstacle where the setting puts it,
    and the return comes back to the moved START."""
    task, exe, _logs, params = task_fake
    ep = params.episode
    var, value = SETTING[task]
    run = subprocess.run([str(exe), _policy_payload(seq=1, episode=1, flags=0).hex()], capture_output=True, text=True,
                         timeout=120, env={"AOA_LOG_DIR": str(tmp_path), var: str(value)})
    assert run.returncode == 0, run.stderr
    events = [line.split() for line in run.stdout.splitlines()]
    wps = {int(e[1]): tuple(map(float, e[2:5])) for e in _ev(events, "WP")}
    start = value - ep.start_height
    final = {e[0]: float(e[1]) for e in events if e[0] in ("Z", "X")}
    (rec,) = _ev(events, "RL_EPISODE")
    assert int(rec[4]) == Outcome.CRASH and float(rec[6]) <= ep.z_term + 0.01
    if task == "ceiling":
        assert wps[1][2] == pytest.approx(start) and wps[2][2] == pytest.approx(start)
        assert final["Z"] == pytest.approx(start, abs=0.01)
    else:
        assert wps[1] == pytest.approx((start, 0.0, 1.5)) and wps[2] == pytest.approx((value, 0.0, 1.5))
        assert final["X"] == pytest.approx(start, abs=0.01)
    # the Episodes block began at the moved START (the plan flew there), and the approach from it
    # took the ticks from start_height to the crash distance
    entered = [b for b in _ev(events, "BLOCK") if b[1] == "2"][0]       # BLK_EPISODES
    assert float(entered[3 if task == "ceiling" else 2]) == pytest.approx(start, abs=0.01)
    lag = 0.1 if task == "ceiling" else 0.0
    assert int(rec[5]) == pytest.approx(((ep.start_height - ep.z_term) / params.guidance.descent_speed + lag) * 512,
                                        rel=0.01)


@pytest.mark.parametrize("scenario", ["home", "rc"])
def test_task_failsafe_releases_the_tasks_axis_for_good(task_fake, scenario, tmp_path):
    """HOME or the RC mid-approach: the module lets go of its axis within a tick (the wall's
    horizontal guided mode too: CTRL leaves 5), no set-point follows until the Episodes block is
    entered anew, the episode ends ABORTED, and the next one flies."""
    task, exe, _logs, _params = task_fake
    events = _fly(exe, tmp_path, [_policy_payload(seq=1, episode=1, flags=0), _policy_payload(seq=2, episode=2)],
                  scenario=scenario)
    ours = 5 if task == "wall" else 1
    kind = "HSET" if task == "wall" else "SET"
    event = int(_ev(events, "EVENT")[0][0])
    ctrl = [(int(t), int(c)) for t, c in _ev(events, "CTRL")]
    sets = [int(e[0]) for e in _ev(events, kind)]
    assert [c for t, c in ctrl if t < event][-1] == ours
    released = [t for t, c in ctrl if t >= event and c != ours][0]
    assert released <= event + 1
    reenter = int([p for p in _ev(events, "PHASE") if p[0] == "reenter"][0][1])
    assert not [t for t in sets if event < t < reenter]
    assert not [c for t, c in ctrl if event < t < reenter and c == ours]
    eps = _ev(events, "RL_EPISODE")
    assert int(eps[0][4]) == Outcome.ABORTED and len(eps) == 2 and int(eps[1][4]) != Outcome.ABORTED
    assert [t for t, c in ctrl if t >= reenter and c == ours]


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
@pytest.mark.parametrize("task,paparazzi", [("ceiling", "master"), ("ceiling", "v5"), ("wall", "master")])
def test_task_glue_builds_warning_free_with_paparazzis_flags(task, paparazzi, tmp_path):
    """The ceiling's and the wall's glue under Paparazzi's warnings (-Werror), on the Bebop and in
    NPS; the wall's against master's guidance_h.h (5.x refuses it: tests/test_paparazzi_xml.py)."""
    out = _render(tmp_path / "o", paparazzi, task=task)
    glue = out / MODDIR / "airflow_oa.c"
    for flags in (CFLAGS, [f for f in CFLAGS if f != BOARD] + ["-DUSE_NPS"]):
        r = _cc("gcc", flags, _includes(out, paparazzi=paparazzi), glue, tmp_path / "x.o")
        assert r.returncode == 0, (task, paparazzi, r.stderr)
    if shutil.which(CROSS):
        arm = [*CFLAGS, "-mfloat-abi=softfp", "-mfpu=vfp", "-march=armv7-a"]
        r = _cc(CROSS, arm, _includes(out, paparazzi=paparazzi), glue, tmp_path / "a.o")
        assert r.returncode == 0, (task, paparazzi, r.stderr)
