/* The Mega's pins and timers (pin map: firmware_emulator/mega.py, docs/firmware.md):
 * Timer5 ticks the control loop at CONTROL_RATE and is the clock; Timer3 makes the three servo
 * pulses (50 Hz); Timer4 the drive motor's PWM (20 kHz) with INA/INB for direction; INT2/INT3
 * decode the wheel encoder's quadrature on every edge; the ADC reads the battery. */
#ifndef BALLBOT_BOARD_H
#define BALLBOT_BOARD_H

#include <stdint.h>

typedef struct {
    float duty;         /* [-1, 1], forward positive; 0: braked */
    float steering_rad; /* left positive */
    int8_t top_roller;  /* -1 reversed, 0 off, +1 intake */
    int8_t bottom_roller;
    float pan_rad;
    float tilt_rad;
    uint8_t mount_driven; /* 0: no pulses to the mount servos (they hold where they are) */
} outputs_t;

void board_init(void);

/* Control ticks since boot (Timer5 compare matches). */
uint32_t board_ticks(void);

/* Sleep until the next tick has come (returns at once if it already has). */
void board_wait_tick(uint32_t after);

/* The encoder counter since boot, signed. */
int32_t board_encoder(void);

uint16_t board_battery_mv(void);

void board_apply(const outputs_t *outputs);

void board_tick_busy(uint8_t on);
void board_decode_busy(uint8_t on);

#endif
