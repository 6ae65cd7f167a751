/*
 * The core's RAM, read from this object's symbols (arm-none-eabi-nm -S, codegen/mcu_size.py):
 * the state a caller allocates (aoa_t, built with AOA_LOG_RING 1, minus its one log record),
 * one log record (each of the ring's AOA_LOG_RING costs this), the signature verifier the
 * glue allocates when the module has a signing key, and one RL_STEPS record with AOA_STEPS_MAX + 1
 * of them (the state holds AOA_STEPS_MAX: MCU_STEPS_MAX).
 */
#include "aoa_core.h"

aoa_t mcu_probe_state;
aoa_record_t mcu_probe_record;
aoa_sign_verifier_t mcu_probe_verifier;
aoa_step_rec_t mcu_probe_step;
aoa_step_rec_t mcu_probe_steps[AOA_STEPS_MAX + 1];
