/*
 * chain_task.h -- a ceiling or wall task's glue in the full chain (sim/chain_task.py ChainTask):
 * the core's distance from the INS and its commands on the task's axis, as airflow_oa.c's task glue.
 *
 *   ceiling: distance = ceil_h - INS height, its rate = -INS vertical speed (float32 as the glue);
 *     a CLIMB at vz (away) is a vertical speed of -vz, any other loop mode a HOVER at the height
 *     ceil_h - z_sp.
 *   wall: the motion capture's horizontal position (the true position of hist_len - 1 ticks ago,
 *     a fix every `period` ticks plus pos_sigma times two normals of the vehicle's own generator
 *     gen[i]) gives distance = wall_d - pos . n, its rate = -INS NED speed . n; a CLIMB at vz is the
 *     speed -vz n, a HOVER at distance d the speed kp (distance - d) n, anything else 0, clipped at
 *     +-vmax and handed to the chain's horizontal loop as vn_sp = sp + (sp - v) boost (its speed
 *     gain becomes 1/ref_tau); the vertical loop holds z_fly.
 * The sensor struct is the core's (aoa_core.h): include after it, plant.h and fullchain.h.
 */
#ifndef AOA_CHAIN_TASK_H
#define AOA_CHAIN_TASK_H

#include <stdint.h>

typedef struct aoa_task {
  long n;
  int64_t kind;                 /* CWORLD_CEILING or CWORLD_WALL (chainworld.h) */
  double ceil_h;                /* m, the ceiling above the floor */
  double wall_d, nx, ny;        /* m, the wall from the take-off point; its NED direction */
  double pos_sigma, boost, kp, vmax, z_fly;
  int64_t period, hist_len;     /* the motion capture's fix period and delay + 1 [ticks] */
  double *hist;                 /* n x hist_len x 2: true NED x y of the last ticks */
  double *ins_pos;              /* n x 2: the last fix */
  double *meas;                 /* n: the measured distance */
  void **gen;                   /* n: bitgen_t * of each vehicle's glue generator */
} aoa_task_t;

/* after cfull_sense_one and the glue of vehicle i: its distance and rate into s */
void aoa_task_sense(const aoa_task_t *t, const cfull_t *fc, long i, aoa_sensors_t *s);
/* the core's command (cmd_mode an AOA_CMD_*, *mode its loop mode, *vz_sp and *z_sp in distances) as
   the loop's mode, vertical speed (up) and height set-point; the wall: also fc->vn_sp of vehicle i */
void aoa_task_command(const aoa_task_t *t, cfull_t *fc, long i, int32_t cmd_mode, int64_t *mode, double *vz_sp,
                      double *z_sp);
/* vehicle i's true distance to the obstacle now [m] */
double aoa_task_distance(const aoa_task_t *t, const cfull_t *fc, const cplant_t *pl, long i);

#endif /* AOA_CHAIN_TASK_H */
