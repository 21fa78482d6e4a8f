#include "board.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <math.h>
#include <util/atomic.h>

#include "ballbot_config.h"

#define TICK_TIMER_PRESCALER 8
#define TICK_COUNTS_PER_US (F_CPU / TICK_TIMER_PRESCALER / 1000000UL)
#define TICK_TOP (TICK_PERIOD_US * TICK_COUNTS_PER_US - 1)

static volatile uint32_t ticks;
static volatile int32_t encoder;
static volatile uint8_t encoder_state;
static const uint8_t FORWARD[4] = ENCODER_FORWARD;
static uint8_t position_of[4]; /* state -> its place in the forward sequence */

ISR(TIMER5_COMPA_vect) { ticks++; }

static uint8_t encoder_read(void) {
    uint8_t a = (ENCODER_A_PIN >> ENCODER_A_BIT) & 1, b = (ENCODER_B_PIN >> ENCODER_B_BIT) & 1;
    return (uint8_t)(a << 1 | b);
}

/* x4 quadrature: one count per edge of either channel; the sign from the step's direction. */
static void encoder_edge(void) {
    uint8_t state = encoder_read();
    uint8_t step = (position_of[state] - position_of[encoder_state]) & 3;
    if (step == 1) encoder++;
    else if (step == 3) encoder--;
    encoder_state = state; /* step 2: an edge missed; nothing to count it by */
}

ISR(INT2_vect) { encoder_edge(); }
ISR(INT3_vect) { encoder_edge(); }

static void timers_init(void) {
    /* No compare register left at 0, used or not: harmless on the chip, but simavr 1.6 then
     * re-fires that compare match every cycle and crawls (the pins are off meanwhile). */
    OCR5B = OCR5C = TICK_TOP;
    OCR3A = OCR3B = OCR3C = SERVO_PERIOD_COUNTS / 2;
    OCR4A = OCR4B = OCR4C = MOTOR_PWM_TOP;
    /* Timer5, CTC on OCR5A: the control tick. */
    OCR5A = TICK_TOP;
    TCCR5A = 0;
    TCCR5B = _BV(WGM52) | _BV(CS51);
    TIMSK5 = _BV(OCIE5A);
    /* Timer3, fast PWM to ICR3 (mode 14), 0.5 us counts: the servo frames. */
    ICR3 = SERVO_PERIOD_COUNTS - 1;
    TCCR3A = _BV(WGM31);
    TCCR3B = _BV(WGM33) | _BV(WGM32) | _BV(CS31);
    /* Timer4, fast PWM to ICR4 (mode 14), no prescaler: the motor's PWM. */
    ICR4 = MOTOR_PWM_TOP;
    TCCR4A = _BV(WGM41);
    TCCR4B = _BV(WGM43) | _BV(WGM42) | _BV(CS40);
}

static void pins_init(void) {
    STEERING_SERVO_DDR |= _BV(STEERING_SERVO_BIT);
    PAN_SERVO_DDR |= _BV(PAN_SERVO_BIT);
    TILT_SERVO_DDR |= _BV(TILT_SERVO_BIT);
    MOTOR_PWM_DDR |= _BV(MOTOR_PWM_BIT);
    MOTOR_INA_DDR |= _BV(MOTOR_INA_BIT);
    MOTOR_INB_DDR |= _BV(MOTOR_INB_BIT);
    TOP_ROLLER_DDR |= _BV(TOP_ROLLER_BIT);
    TOP_ROLLER_REVERSE_DDR |= _BV(TOP_ROLLER_REVERSE_BIT);
    BOTTOM_ROLLER_DDR |= _BV(BOTTOM_ROLLER_BIT);
    TICK_BUSY_DDR |= _BV(TICK_BUSY_BIT);
    DECODE_BUSY_DDR |= _BV(DECODE_BUSY_BIT);
    ENCODER_A_PORT |= _BV(ENCODER_A_BIT); /* pull-ups: open-collector encoder outputs */
    ENCODER_B_PORT |= _BV(ENCODER_B_BIT);
}

void board_init(void) {
    for (uint8_t i = 0; i < 4; i++) position_of[FORWARD[i]] = i;
    pins_init();
    encoder_state = encoder_read();
    EICRA = _BV(ISC20) | _BV(ISC30); /* INT2, INT3: any edge */
    EIMSK = _BV(INT2) | _BV(INT3);
    ADMUX = _BV(REFS0);                                  /* AVcc reference, ADC0 */
    ADCSRA = _BV(ADEN) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0); /* 125 kHz */
    timers_init();
}

uint32_t board_ticks(void) {
    uint32_t now;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { now = ticks; }
    return now;
}

void board_wait_tick(uint32_t after) {
    set_sleep_mode(SLEEP_MODE_IDLE); /* the timers, the UART and INT2/3 wake it */
    for (;;) {
        cli();
        if (ticks != after) break;
        sleep_enable();
        sei();
        sleep_cpu(); /* sei's one-instruction delay: no interrupt is lost before the sleep */
        sleep_disable();
    }
    sei();
}

int32_t board_encoder(void) {
    int32_t count;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { count = encoder; }
    return count;
}

uint16_t board_battery_mv(void) {
    ADCSRA |= _BV(ADSC);
    while (ADCSRA & _BV(ADSC)) {
    }
    return (uint16_t)lroundf(ADC * BATTERY_MV_PER_COUNT);
}

static uint16_t servo_counts(float pulse_us) {
    return (uint16_t)lroundf(pulse_us * SERVO_COUNTS_PER_US);
}

static void motor_apply(float duty) {
    uint16_t counts = (uint16_t)lroundf(fabsf(duty) * (MOTOR_PWM_TOP + 1));
    if (counts == 0) { /* brake: both inputs low, the PWM pin low (no 1-count spike) */
        TCCR4A &= ~_BV(COM4A1);
        MOTOR_PWM_PORT &= ~_BV(MOTOR_PWM_BIT);
        MOTOR_INA_PORT &= ~_BV(MOTOR_INA_BIT);
        MOTOR_INB_PORT &= ~_BV(MOTOR_INB_BIT);
        return;
    }
    if (duty > 0) {
        MOTOR_INB_PORT &= ~_BV(MOTOR_INB_BIT);
        MOTOR_INA_PORT |= _BV(MOTOR_INA_BIT);
    } else {
        MOTOR_INA_PORT &= ~_BV(MOTOR_INA_BIT);
        MOTOR_INB_PORT |= _BV(MOTOR_INB_BIT);
    }
    MOTOR_PWM_OCR = counts - 1; /* fast PWM: high for OCR + 1 counts of TOP + 1 */
    TCCR4A |= _BV(COM4A1);
}

static void relay(volatile uint8_t *port, uint8_t bit, uint8_t on) {
    if (on) *port |= _BV(bit);
    else *port &= ~_BV(bit);
}

void board_apply(const outputs_t *o) {
    motor_apply(o->duty);
    STEERING_SERVO_OCR = servo_counts(STEERING_CENTRE_US + STEERING_US_PER_RAD * o->steering_rad) - 1;
    TCCR3A |= _BV(COM3A1);
    if (o->mount_driven) {
        PAN_SERVO_OCR = servo_counts(MOUNT_CENTRE_US + MOUNT_US_PER_RAD * o->pan_rad) - 1;
        TILT_SERVO_OCR = servo_counts(MOUNT_CENTRE_US + MOUNT_US_PER_RAD * o->tilt_rad) - 1;
        TCCR3A |= _BV(COM3B1) | _BV(COM3C1);
    }
    relay(&TOP_ROLLER_PORT, TOP_ROLLER_BIT, o->top_roller != 0);
    relay(&TOP_ROLLER_REVERSE_PORT, TOP_ROLLER_REVERSE_BIT, o->top_roller < 0);
    relay(&BOTTOM_ROLLER_PORT, BOTTOM_ROLLER_BIT, o->bottom_roller != 0);
}

void board_tick_busy(uint8_t on) { relay(&TICK_BUSY_PORT, TICK_BUSY_BIT, on); }
void board_decode_busy(uint8_t on) { relay(&DECODE_BUSY_PORT, DECODE_BUSY_BIT, on); }
