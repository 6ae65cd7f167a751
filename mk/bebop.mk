# Bebop cross-build of the generated Paparazzi module, and its installation into a Paparazzi tree
# (included by the top-level Makefile).
#   make module                          render the overlay, cross-compile core + glue for the Bebop
#   make module PAPARAZZI_HOME=/path     ... and install it there: files + conf/messages.xml merge
#                                        (codegen/paparazzi_install.py; refuses on an id collision)
#   make module-remove PAPARAZZI_HOME=/path   remove what the install added
#   PAPARAZZI=v5                         render for the paper's Paparazzi 5.x instead of master
#   MSG_IDS="RL_STATUS=200 ..."          message ids other than codegen/messages.py's
# Output in build/bebop/: overlay/ (the drop-in Paparazzi files), gen/ (pprzlink-style message
# headers for building outside Paparazzi), obj/*.o and libairflow_oa.a (ARM EABI5).

BEBOP_PARAMS   ?= params/bebop1.toml
PAPARAZZI      ?= master
MSG_IDS        ?=
BEBOP_CC       ?= arm-linux-gnueabi-gcc
BEBOP_AR       ?= arm-linux-gnueabi-ar
# Paparazzi's own flags for the Bebop (conf/Makefile.linux, boards/bebop.makefile): the board
# comes in as BOARD_CONFIG (boards/bebop.h defines BOARD_BEBOP), as in a real tree
BEBOP_ARCH     ?= -mfloat-abi=softfp -mfpu=vfp -march=armv7-a
PPRZ_WARN      := -Wall -Wextra -Wcast-qual -Wimplicit -Wcast-align -Wpointer-arith -Wswitch \
                  -Wredundant-decls -Wreturn-type -Wshadow -Wunused -Wstrict-prototypes \
                  -Wmissing-declarations -Wmissing-prototypes -Wnested-externs
BEBOP_CFLAGS   ?= -std=gnu99 $(PPRZ_WARN) -Werror -O2 -D_GNU_SOURCE '-DBOARD_CONFIG="boards/bebop.h"' \
                  -DDOWNLINK=1 -DPERIODIC_TELEMETRY=1
BEBOP_DIR      ?= build/bebop
BEBOP_OVERLAY  := $(BEBOP_DIR)/overlay
BEBOP_GEN      := $(BEBOP_DIR)/gen
BEBOP_MODDIR   := $(BEBOP_OVERLAY)/sw/airborne/modules/airflow_oa
BEBOP_API      := $(if $(filter v5,$(PAPARAZZI)),-Ipaparazzi_api/v5) -Ipaparazzi_api
BEBOP_INCLUDES := -I$(BEBOP_GEN) $(BEBOP_API) -I$(BEBOP_OVERLAY)/sw/airborne
MSG_ID_FLAGS   := $(foreach m,$(MSG_IDS),--msg-id $(m))

.PHONY: module module-render module-check module-install module-remove
module: setup module-render  ## render the Paparazzi module, cross-compile it for the Bebop (PAPARAZZI_HOME=... installs it)
	@if [ -n "$(PAPARAZZI_HOME)" ]; then $(MAKE) --no-print-directory module-check; fi
	@command -v $(BEBOP_CC) >/dev/null || { echo "error: $(BEBOP_CC) not found; run 'make setup' (Debian package gcc-arm-linux-gnueabi)"; exit 1; }
	@mkdir -p $(BEBOP_DIR)/obj
	@set -e; rm -f $(BEBOP_DIR)/obj/*.o; for src in $(BEBOP_MODDIR)/*.c; do \
	  obj=$(BEBOP_DIR)/obj/$$(basename $${src%.c}).o; \
	  echo "  CC $$src"; \
	  $(BEBOP_CC) $(BEBOP_ARCH) $(BEBOP_CFLAGS) $(BEBOP_INCLUDES) -c $$src -o $$obj; \
	done
	@rm -f $(BEBOP_DIR)/libairflow_oa.a
	$(BEBOP_AR) rcs $(BEBOP_DIR)/libairflow_oa.a $(BEBOP_DIR)/obj/*.o
	@file $(BEBOP_DIR)/libairflow_oa.a $(BEBOP_DIR)/obj/*.o | sed 's|^|  |'
	@if [ -n "$(PAPARAZZI_HOME)" ]; then $(MAKE) --no-print-directory module-install; fi

module-render: setup
	@rm -rf $(BEBOP_OVERLAY)
	$(PY) -m codegen generate --params $(BEBOP_PARAMS) --paparazzi $(PAPARAZZI) $(MSG_ID_FLAGS) --out $(BEBOP_OVERLAY) >/dev/null
	$(PY) -m codegen.paparazzi_context $(MSG_ID_FLAGS) --pprzlink-out $(BEBOP_GEN) >/dev/null

module-check: setup  ## check that the rendered overlay installs into PAPARAZZI_HOME (ids free there)
	@$(PY) -m codegen.paparazzi_install check --overlay $(BEBOP_OVERLAY) --home "$(PAPARAZZI_HOME)"

module-install: setup
	@$(PY) -m codegen.paparazzi_install install --overlay $(BEBOP_OVERLAY) --home "$(PAPARAZZI_HOME)"

module-remove: setup  ## remove what `make module PAPARAZZI_HOME=...` added to that tree
	@$(PY) -m codegen.paparazzi_install remove --home "$(PAPARAZZI_HOME)"
