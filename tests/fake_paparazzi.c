/*
 * A fake Paparazzi for tests/test_bebop_build.py: implements the declarations of
 * paparazzi_api/ that the airflow_oa glue uses, with a 1-D vertical plant driven
 * by what the glue asks vertical guidance for, and records every guidance call
 * and message the glue sends. main() flies one scenario and prints one line per
 * event; the Python test checks them.
 *
 * usage: fake_paparazzi <RL_POLICY payload in hex>
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "state.h"
#include "modules/core/abi.h"
#include "firmwares/rotorcraft/guidance/guidance_v.h"
#include "modules/datalink/datalink.h"
#include "modules/datalink/downlink.h"
#include "modules/datalink/telemetry.h"
#include "boards/bebop/actuators.h"
#include "modules/airflow_oa/airflow_oa.h"

#define DT (1.0f / 512.0f)

/* ---- Paparazzi globals ---- */
struct VerticalGuidance guidance_v;
struct ActuatorsBebop actuators_bebop;
struct pprz_transport pprz_tp;
struct udp_periph udp0;
struct periodic_telemetry pprz_telemetry;
uint8_t dl_buffer[MSG_SIZE];

/* ---- plant ---- */
static struct EnuCoor_f pos, speed_enu;
static struct NedCoor_f speed_ned;
static struct FloatRMat rmat = {{1, 0, 0, 0, 1, 0, 0, 0, 1}};
static struct FloatEulers eulers;
static struct FloatRates rates;
static int set_kind = 0;  /* 1 z, 2 vz, 3 th */
static float set_val = 0.0f;
static unsigned long tick = 0;
static abi_callbackIMU_ACCEL accel_cb = NULL;
static telemetry_cb status_cb = NULL;

bool stateIsLocalCoordinateValid(void) { return true; }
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

int16_t register_periodic_telemetry(struct periodic_telemetry *pt, uint16_t id, telemetry_cb cb)
{
  printf("TELEMETRY %u %d\n", (unsigned)id, pt == &pprz_telemetry);
  status_cb = cb;
  return 0;
}

void guidance_v_mode_changed(uint8_t new_mode)
{
  if (new_mode != guidance_v.mode) {
    printf("MODE %lu %u\n", tick, (unsigned)new_mode);
  }
  guidance_v.mode = new_mode;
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

/* ---- messages sent by the glue ---- */
static int episode_sent = 0;
void pprz_msg_send_RL_EPISODE(struct transport_tx *t, struct link_device *d, uint8_t ac_id, uint16_t *episode,
                              uint8_t *outcome, uint16_t *ticks, float *z_end, uint16_t *policy_seq, uint16_t *log_index)
{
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
                             uint16_t *log_errors, uint32_t *log_dropped, uint16_t *uplink_rejected)
{
  (void)t; (void)d;
  printf("RL_STATUS %lu %u %u %u %.4f %d %.4g %u %u %u\n", tick, (unsigned)ac_id, (unsigned)*phase,
         (unsigned)*episode, (double)*f_ext_z, (int)*state, (double)*k_over_m, (unsigned)*log_errors,
         (unsigned)*log_dropped, (unsigned)*uplink_rejected);
}
void pprz_msg_send_RL_POLICY_ACK(struct transport_tx *t, struct link_device *d, uint8_t ac_id, uint16_t *seq,
                                 uint8_t *reason)
{
  printf("RL_POLICY_ACK %lu %d %u %u %u\n", tick, t == &pprz_tp.trans_tx && d == &udp0.device, (unsigned)ac_id,
         (unsigned)*seq, (unsigned)*reason);
}
void pprz_msg_send_RL_POLICY(struct transport_tx *t, struct link_device *d, uint8_t ac_id, uint8_t *a,
                             uint16_t *b, uint16_t *c, uint8_t *e, float *f, uint32_t *g, uint8_t n, uint8_t *h)
{
  (void)t; (void)d; (void)ac_id; (void)a; (void)b; (void)c; (void)e; (void)f; (void)g; (void)n; (void)h;
}

/* one tick of the plant from what guidance was asked, then the module */
static void step(void)
{
  float vz = 0.0f;
  struct Int32Vect3 acc = {0, 0, (int32_t)(-9.81f * (1 << INT32_ACCEL_FRAC))};
  if (guidance_v.mode == GUIDANCE_V_MODE_GUIDED) {
    if (set_kind == 1) {
      vz = (-set_val - pos.z) * 5.0f;  /* set-point is NED */
    } else if (set_kind == 2) {
      vz = -set_val;
    } else if (set_kind == 3) {
      vz = 1.0f;
    }
  }
  pos.z += vz * DT;
  speed_enu.z = vz;
  speed_ned.z = -vz;
  /* positioning noise: a real height is never bit-identical from tick to tick */
  pos.z += ((float)(tick % 7) - 3.0f) * 1e-6f;
  if (accel_cb) {
    accel_cb(1, (uint32_t)tick, &acc);
  }
  airflow_oa_periodic();
  if (tick % 128 == 0) {
    airflow_oa_log_periodic();
  }
  if (tick % 256 == 0 && status_cb) {
    status_cb(&pprz_tp.trans_tx, &udp0.device);
  }
  tick++;
}

static void uplink(const char *hex)
{
  size_t i, n = strlen(hex) / 2;
  memset(dl_buffer, 0, sizeof(dl_buffer));
  for (i = 0; i < n && i < MSG_SIZE; i++) {
    unsigned v;
    sscanf(hex + 2 * i, "%2x", &v);
    dl_buffer[i] = (uint8_t)v;
  }
  airflow_oa_parse_RL_POLICY(dl_buffer);
}

int main(int argc, char **argv)
{
  int i;
  if (argc != 2) {
    fprintf(stderr, "usage: %s <RL_POLICY hex>\n", argv[0]);
    return 2;
  }
  setvbuf(stdout, NULL, _IOLBF, 0);
  for (i = 0; i < 4; i++) {
    actuators_bebop.rpm_obs[i] = 7740;
  }
  guidance_v.mode = GUIDANCE_V_MODE_NAV;
  pos.z = 1.0f;
  airflow_oa_init();
  airflow_oa_start();

  for (i = 0; i < 100; i++) {   /* module not started by the flight plan: hands off */
    step();
  }
  uplink(argv[1]);              /* too early: BUSY */
  printf("PHASE gain_init_start %lu\n", tick);
  airflow_oa_gain_init_start();
  while (!airflow_oa_gain_init_done() && tick < 20000) {
    step();
  }
  printf("PHASE gain_init_done %lu\n", tick);
  for (i = 0; i < 1024; i++) {  /* to the start point, WAIT_POLICY */
    step();
  }
  airflow_oa_episodes_start();
  printf("PHASE episodes_start %lu\n", tick);
  uplink(argv[1]);
  while (!episode_sent && tick < 40000) {
    step();
  }
  for (i = 0; i < 400 && !episode_sent; i++) {  /* the writer thread finishes the file */
    usleep(5000);
    airflow_oa_log_periodic();
  }
  airflow_oa_episodes_stop();
  printf("PHASE stopped %lu %d\n", tick, airflow_oa_episodes_finished());
  printf("Z %.4f\n", (double)pos.z);
  return 0;
}
