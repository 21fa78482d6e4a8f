/* The base controller (paper §III-A): speed estimate from the encoder, the 250 ms drive
 * watchdog, the PID speed loop with feed-forward, the steering and mount servos' slew limits
 * and the roller relays. Time is the tick number. firmware_emulator/base_controller.py is the
 * same state machine in Python; its parameters are ballbot_config.h's. */
#ifndef BALLBOT_CONTROLLER_H
#define BALLBOT_CONTROLLER_H

#include <stdint.h>

#include "board.h"

void controller_init(float pan_rad, float tilt_rad, uint8_t mount_driven);
void controller_on_drive(uint32_t tick, float speed_mps, float steering_rad, uint8_t pickup);
void controller_on_mount(float pan_rad, float tilt_rad);
const outputs_t *controller_tick(uint32_t tick, int32_t encoder_count);

float controller_speed_mps(void);
uint16_t controller_watchdog_trips(void);
uint8_t controller_watchdog_tripped(void);

#endif
