# Bebop cross-build of the generated Paparazzi module (included by the top-level Makefile).
#   make module                         render the overlay, cross-compile core + glue for the Bebop
#   make module PAPARAZZI_HOME=/path    ... and copy the overlay into that Paparazzi tree
# Output in build/bebop/: overlay/ (the drop-in Paparazzi files), gen/ (pprzlink-style message
# headers for building outside Paparazzi), obj/*.o and libairflow_oa.a (ARM EABI5).

BEBOP_PARAMS   ?= params/bebop1.toml
BEBOP_CC       ?= arm-linux-gnueabi-gcc
BEBOP_AR       ?= arm-linux-gnueabi-ar
BEBOP_ARCH     ?= -mcpu=cortex-a9 -mfpu=neon -mfloat-abi=softfp
BEBOP_CFLAGS   ?= -std=c99 -Wall -Wextra -Werror -O2 -D_GNU_SOURCE -DBOARD_BEBOP
BEBOP_DIR      ?= build/bebop
BEBOP_OVERLAY  := $(BEBOP_DIR)/overlay
BEBOP_GEN      := $(BEBOP_DIR)/gen
BEBOP_MODDIR   := $(BEBOP_OVERLAY)/sw/airborne/modules/airflow_oa
BEBOP_INCLUDES := -I$(BEBOP_GEN) -Ipaparazzi_api -I$(BEBOP_OVERLAY)/sw/airborne

.PHONY: module module-render module-install
module: setup module-render  ## render the Paparazzi module and cross-compile it for the Bebop (PAPARAZZI_HOME=... installs it)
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
	$(PY) -m codegen generate --params $(BEBOP_PARAMS) --out $(BEBOP_OVERLAY) >/dev/null
	$(PY) -m codegen.paparazzi_context --pprzlink-out $(BEBOP_GEN) >/dev/null

module-install:
	@test -d "$(PAPARAZZI_HOME)/sw/airborne" && test -d "$(PAPARAZZI_HOME)/conf" || \
	  { echo "error: PAPARAZZI_HOME=$(PAPARAZZI_HOME) is not a Paparazzi tree (no sw/airborne, conf)"; exit 1; }
	cp -R $(BEBOP_OVERLAY)/. "$(PAPARAZZI_HOME)/"
	@echo "installed into $(PAPARAZZI_HOME); merge conf/messages_airflow_oa.xml into conf/messages.xml (docs/paparazzi.md)"
