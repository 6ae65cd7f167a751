# The core on microcontrollers (included by the top-level Makefile): issue 19, `make mcu`.
#   make mcu   build the portable core (the aoa_* files, no Paparazzi glue) for each of MCU_TARGETS
#              with Debian's arm-none-eabi-gcc at -Os, report its flash and RAM against the budget
#              (codegen/mcu_size.py: <= 12 KiB flash, <= 2 KiB RAM without the log ring, the core
#              built without it: AOA_LOG_RING 0, as a board without a file system), and replay
#              a closed-loop simulator trace (tests/c/trace: make_trace.py, trace_driver.c) on the
#              bare-metal core under qemu-system-arm (mcu/: vector table, startup, semihosting),
#              byte for byte equal to the same replay built for the host.
#   NUMERIC=fixed|float   the core's numeric variant (codegen --numeric; default fixed, the integer
#              core; float: the Bebop's core, soft float here); with fixed the budget fails the
#              target and the Cortex-M0 core may call no __aeabi_f* / __aeabi_d* helper.
#              MCU_ENFORCE=1 enforces the budget for float too.
#   MCU_TARGETS="cortex-m4 cortex-m0" (cortex-m4f: with the FPU, hard float, also known)
#   MCU_TICKS=N  record and replay the first N ticks of each mode only (default all: every policy flown)
#   MCU_STEPS_MAX=N  decisions the core keeps for RL_STEPS (AOA_STEPS_MAX; default 40: what the 2 KiB
#              RAM budget leaves; an episode with more sends none, docs/mcu.md)
# Output in build/mcu/ (MCU_DIR=...): TARGET/core (the core's objects without the ring, sized),
# TARGET/replay-core (with it, replayed), TARGET/replay.elf,
# TARGET/out-inject<M>.txt beside host-inject<M>.txt, size.json; the report also goes to
# MCU_RESULT (bench/results/mcu_size.json, the committed record docs/mcu.md's table is made from).
MCU_DIR      ?= build/mcu
MCU_PARAMS   ?= params/bebop1.toml
MCU_RESULT   ?= bench/results/mcu_size.json
NUMERIC      ?= fixed
MCU_TARGETS  ?= cortex-m4 cortex-m0
MCU_TICKS    ?= all
MCU_STEPS_MAX ?= 40
MCU_ENFORCE  ?= $(if $(filter fixed,$(NUMERIC)),1,0)
MCU_CC       ?= arm-none-eabi-gcc
QEMU_SYSTEM  ?= qemu-system-arm
MCU_ARCH_cortex-m4   := -mcpu=cortex-m4 -mthumb -mfloat-abi=soft
MCU_ARCH_cortex-m4f  := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
MCU_ARCH_cortex-m0   := -mcpu=cortex-m0 -mthumb -mfloat-abi=soft
# qemu's mps2 boards: an386 is a Cortex-M4 (with FPU); an385 a Cortex-M3, which runs the
# Cortex-M0's ARMv6-M code (a subset; codegen/mcu_size.py checks the linked image is v6S-M)
MCU_BOARD_cortex-m4  := mps2-an386
MCU_BOARD_cortex-m4f := mps2-an386
MCU_BOARD_cortex-m0  := mps2-an385
MCU_CFLAGS   = $(HOST_STRICT) $(MCU_DEFINES) -Os -ffunction-sections -fdata-sections
MCU_LDFLAGS  := --specs=nano.specs -nostartfiles -Wl,--gc-sections
MCU_WRAP     := -Wl,--wrap=aoa_init,--wrap=aoa_step,--wrap=aoa_uplink,--wrap=aoa_log_format
MCU_CORE     := $(MCU_DIR)/overlay/sw/airborne/modules/airflow_oa
MCU_TRACE    := $(MCU_DIR)/trace-$(MCU_TICKS)
MCU_NUMERIC  := $(if $(filter-out float,$(NUMERIC)),--numeric $(NUMERIC))
# the variant's defines, as sim.extension.NUMERIC_DEFINES builds it for the host
MCU_DEFINES  := $(if $(filter fixed,$(NUMERIC)),-DAOA_FIXED=1) -DAOA_STEPS_MAX=$(MCU_STEPS_MAX)

.PHONY: mcu mcu-render mcu-build mcu-replay
mcu: mcu-replay  ## the core for Cortex-M4 and Cortex-M0: sizes against the budget, a bare-metal trace replay under qemu-system-arm equal to the host (NUMERIC=fixed|float)
	@$(PY) -m codegen.mcu_size --dir $(MCU_DIR) --targets "$(MCU_TARGETS)" --numeric $(NUMERIC) \
	  --cc $(MCU_CC) $(if $(filter 1,$(MCU_ENFORCE)),--enforce) --out $(MCU_DIR)/size.json --copy-to $(MCU_RESULT)

mcu-render: setup
	@command -v $(MCU_CC) >/dev/null || { echo "error: $(MCU_CC) not found; run 'make setup' (Debian packages gcc-arm-none-eabi, libnewlib-arm-none-eabi)"; exit 1; }
	@command -v $(QEMU_SYSTEM) >/dev/null || { echo "error: $(QEMU_SYSTEM) not found; run 'make setup' (Debian package qemu-system-arm)"; exit 1; }
	@case "$(NUMERIC)" in float|fixed) ;; *) echo "error: NUMERIC=$(NUMERIC): give NUMERIC=float or NUMERIC=fixed"; exit 1;; esac
	@for t in $(MCU_TARGETS); do case " cortex-m4 cortex-m4f cortex-m0 " in *" $$t "*) ;; \
	  *) echo "error: MCU_TARGETS: unknown target $$t; known: cortex-m4 cortex-m4f cortex-m0"; exit 1;; esac; done
	@case "$(abspath $(MCU_DIR))" in *[,\ ]*) echo "error: MCU_DIR=$(MCU_DIR): a comma or space cannot pass qemu's -semihosting-config arg=; choose another directory"; exit 1;; esac
	@rm -rf $(MCU_DIR)/overlay && mkdir -p $(MCU_DIR)
	@$(PY) -m codegen generate --params $(MCU_PARAMS) $(MCU_NUMERIC) --out $(MCU_DIR)/overlay >/dev/null

# per target: the core's objects as a board without a file system builds them (core/: AOA_LOG_RING 0,
# no ring and no CSV logger; sized by codegen/mcu_size.py), the RAM probe (AOA_LOG_RING 1: the state
# without the ring), the replay's core (replay-core/: the default ring, its log drained and compared)
# and the replay image; the host's replay beside them
mcu-build: mcu-render
	@pids=""; for t in $(MCU_TARGETS); do ( set -e; \
	  case $$t in cortex-m4) arch="$(MCU_ARCH_cortex-m4)";; cortex-m4f) arch="$(MCU_ARCH_cortex-m4f)";; \
	    cortex-m0) arch="$(MCU_ARCH_cortex-m0)";; esac; \
	  d=$(MCU_DIR)/$$t; rm -rf $$d; mkdir -p $$d/core $$d/replay-core; echo "$$arch" > $$d/arch.txt; \
	  for src in $(MCU_CORE)/aoa_*.c; do o=$$(basename $$src .c).o; \
	    $(MCU_CC) $$arch $(MCU_CFLAGS) -DAOA_LOG_RING=0 -I$(MCU_CORE) -c $$src -o $$d/core/$$o; \
	    $(MCU_CC) $$arch $(MCU_CFLAGS) -I$(MCU_CORE) -c $$src -o $$d/replay-core/$$o; done; \
	  $(MCU_CC) $$arch $(MCU_CFLAGS) -DAOA_LOG_RING=1 -I$(MCU_CORE) -c mcu/size_probe.c -o $$d/size_probe.o; \
	  $(MCU_CC) $$arch $(MCU_CFLAGS) -Imcu -I$(MCU_CORE) $(MCU_LDFLAGS) -T mcu/link.ld $(MCU_WRAP) \
	    -Wl,-Map=$$d/replay.map mcu/startup.c mcu/syscalls.c mcu/stack_probe.c tests/c/trace/trace_driver.c \
	    $$d/replay-core/*.o -o $$d/replay.elf; \
	  echo "  $$t: core and replay built ($$arch)" ) & pids="$$pids $$!"; done; \
	gcc $(HOST_STRICT) $(MCU_DEFINES) -O2 -I$(MCU_CORE) tests/c/trace/trace_driver.c $(MCU_CORE)/aoa_*.c -lm \
	  -o $(MCU_DIR)/host-replay & pids="$$pids $$!"; \
	for p in $$pids; do wait $$p || exit 1; done

$(MCU_TRACE)/policies.bin: | setup
	@$(PY) tests/c/trace/make_trace.py $(MCU_TRACE) --params $(MCU_PARAMS) $(if $(filter-out all,$(MCU_TICKS)),--ticks $(MCU_TICKS))

# the replay under qemu, each mode (inject 1 paper, 0 estimate), compared with the host build
mcu-replay: mcu-build $(MCU_TRACE)/policies.bin
	@set -e; for mode in 1 0; do \
	  $(MCU_DIR)/host-replay $(MCU_TRACE)/sensors-inject$$mode.bin $(MCU_TRACE)/policies.bin $$mode > $(MCU_DIR)/host-inject$$mode.txt; done
	@set -e; for t in $(MCU_TARGETS); do d=$(MCU_DIR)/$$t; \
	  case $$t in cortex-m4) board=$(MCU_BOARD_cortex-m4);; cortex-m4f) board=$(MCU_BOARD_cortex-m4f);; \
	    cortex-m0) board=$(MCU_BOARD_cortex-m0);; esac; \
	  for mode in 1 0; do \
	    start=$$(date +%s%N); \
	    timeout 300 $(QEMU_SYSTEM) -M $$board -nographic -monitor none -serial none \
	      -semihosting-config enable=on,target=native,arg=replay,arg=--stack-report=$$d/stack-inject$$mode.txt,arg=$(MCU_TRACE)/sensors-inject$$mode.bin,arg=$(MCU_TRACE)/policies.bin,arg=$$mode \
	      -kernel $$d/replay.elf > $$d/out-inject$$mode.txt || { echo "  $$t inject=$$mode: qemu-system-arm -M $$board failed (exit $$?)"; exit 1; }; \
	    ms=$$(( ($$(date +%s%N) - start) / 1000000 )); \
	    if cmp -s $(MCU_DIR)/host-inject$$mode.txt $$d/out-inject$$mode.txt; then \
	      echo "  $$t inject=$$mode ($$board): == host, $$(wc -l < $$d/out-inject$$mode.txt) lines, sha256 $$(sha256sum < $$d/out-inject$$mode.txt | cut -c1-16), $$ms ms; $$(tail -1 $$d/out-inject$$mode.txt)"; \
	    else echo "  $$t inject=$$mode ($$board): output DIFFERS from the host build:"; \
	      cmp $(MCU_DIR)/host-inject$$mode.txt $$d/out-inject$$mode.txt || true; exit 1; fi; \
	  done; \
	done
