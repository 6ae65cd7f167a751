/* pprzlink API declarations (pprzlink C library, pprzlink/pprz_transport.h); only what the glue uses. */
#ifndef PPRZ_TRANSPORT_H
#define PPRZ_TRANSPORT_H

#include "pprzlink/pprzlink_transport.h"

struct pprz_transport {
  struct transport_tx trans_tx;  ///< generic transmission interface
};

#endif /* PPRZ_TRANSPORT_H */
