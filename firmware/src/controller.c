#include "controller.h"

#include <math.h>

#include "ballbot_config.h"

typedef struct {
    uint8_t has_drive;
    uint32_t last_drive_tick;
    float target_speed, setpoint, target_steering, target_pan, target_tilt;
    uint8_t rollers;
    uint32_t eject_until_tick;
    float integral;
    int32_t counts[SPEED_WINDOW_TICKS + 1]; /* the encoder at the last ticks, a ring */
    uint32_t first_tick;
    float speed;
    uint16_t trips;
    uint8_t tripped;
    outputs_t out;
} controller_t;

static controller_t c;

static float clamp(float value, float limit) { return fmaxf(-limit, fminf(limit, value)); }

static float slew(float current, float target, float max_step) {
    return current + clamp(target - current, max_step);
}

void controller_init(float pan_rad, float tilt_rad, uint8_t mount_driven) {
    c = (controller_t){0};
    c.first_tick = UINT32_MAX;
    c.rollers = PICKUP_OFF;
    c.target_pan = c.out.pan_rad = pan_rad;
    c.target_tilt = c.out.tilt_rad = tilt_rad;
    c.out.mount_driven = mount_driven;
}

void controller_on_drive(uint32_t tick, float speed_mps, float steering_rad, uint8_t pickup) {
    c.has_drive = 1;
    c.last_drive_tick = tick;
    c.target_speed = clamp(speed_mps, MAX_SPEED_MPS);
    c.target_steering = clamp(steering_rad, MAX_STEERING_RAD);
    if (pickup == PICKUP_EJECT && c.rollers != PICKUP_EJECT)
        c.eject_until_tick = tick + EJECT_PULSE_TICKS;
    c.rollers = pickup;
}

void controller_on_mount(float pan_rad, float tilt_rad) {
    c.target_pan = clamp(pan_rad, MAX_MOUNT_RAD);
    c.target_tilt = clamp(tilt_rad, MAX_MOUNT_RAD);
    c.out.mount_driven = 1;
}

/* Count change over the window (or since boot, while the window is not yet full). */
static void update_speed(uint32_t tick, int32_t count) {
    if (c.first_tick == UINT32_MAX) c.first_tick = tick;
    c.counts[tick % (SPEED_WINDOW_TICKS + 1)] = count;
    uint32_t span = tick - c.first_tick;
    if (span > SPEED_WINDOW_TICKS) span = SPEED_WINDOW_TICKS;
    if (span == 0) return;
    int32_t then = c.counts[(tick - span) % (SPEED_WINDOW_TICKS + 1)];
    c.speed = (float)(count - then) / COUNTS_PER_M / (span * CONTROL_PERIOD_S);
}

static float pid(uint8_t alive) {
    float target = alive ? c.target_speed : 0.0f;
    float previous = c.setpoint;
    c.setpoint = slew(previous, target, MAX_ACCEL_MPS2 * CONTROL_PERIOD_S);
    float accel = (c.setpoint - previous) / CONTROL_PERIOD_S;
    if (c.setpoint == 0.0f && fabsf(c.speed) < STOPPED_SPEED_MPS) {
        c.integral = 0.0f; /* stopped: the motor held shorted (braked), no integral */
        return 0.0f;
    }
    if (!alive) { /* the watchdog: no more trust in the last command; brake */
        c.integral = 0.0f;
        c.setpoint = 0.0f;
        return 0.0f;
    }
    float error = c.setpoint - c.speed;
    c.integral = clamp(c.integral + KI_DUTY_PER_M * error * CONTROL_PERIOD_S, INTEGRAL_LIMIT_DUTY);
    float duty = FF_DUTY_PER_MPS * c.setpoint + FF_DUTY_PER_MPS2 * accel + KP_DUTY_PER_MPS * error;
    return clamp(duty + c.integral, 1.0f);
}

static void relays(uint32_t tick, uint8_t alive) {
    c.out.top_roller = c.out.bottom_roller = 0;
    if (!alive) return;
    if (c.rollers == PICKUP_INTAKE) c.out.top_roller = c.out.bottom_roller = 1;
    else if (c.rollers == PICKUP_EJECT && (int32_t)(tick - c.eject_until_tick) < 0)
        c.out.top_roller = -1;
}

const outputs_t *controller_tick(uint32_t tick, int32_t encoder_count) {
    update_speed(tick, encoder_count);
    uint8_t alive = c.has_drive && tick - c.last_drive_tick < WATCHDOG_TICKS;
    if (!alive && c.has_drive && !c.tripped) c.trips++;
    c.tripped = !alive && c.has_drive;
    c.out.duty = pid(alive);
    c.out.steering_rad =
        slew(c.out.steering_rad, c.target_steering, STEERING_RATE_RADPS * CONTROL_PERIOD_S);
    c.out.pan_rad = slew(c.out.pan_rad, c.target_pan, MOUNT_RATE_RADPS * CONTROL_PERIOD_S);
    c.out.tilt_rad = slew(c.out.tilt_rad, c.target_tilt, MOUNT_RATE_RADPS * CONTROL_PERIOD_S);
    relays(tick, alive);
    return &c.out;
}

float controller_speed_mps(void) { return c.speed; }
uint16_t controller_watchdog_trips(void) { return c.trips; }
uint8_t controller_watchdog_tripped(void) { return c.tripped; }
