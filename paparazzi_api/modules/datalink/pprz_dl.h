/* Paparazzi API declarations (sw/airborne/modules/datalink/pprz_dl.h); only what the glue uses. */
#ifndef PPRZ_DL_H
#define PPRZ_DL_H

#include "pprzlink/pprz_transport.h"

/** PPRZ transport of the datalink and telemetry */
extern struct pprz_transport pprz_tp;

#endif /* PPRZ_DL_H */
