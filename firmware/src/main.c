/* The base controller's firmware for the Arduino Mega 2560: the message loop of
 * docs/protocol.md around the base controller, one pass per control tick.
 *
 * Each pass (Timer5 wakes the loop at CONTROL_RATE): parse at most RX_BYTES_PER_PASS bytes and
 * RX_FRAMES_PER_PASS messages from the receive ring and act on them; run the base controller
 * and drive the pins; send ODOMETRY every ODOMETRY_EVERY_TICKS passes, STATUS at boot and then
 * every STATUS_PERIOD_TICKS, FAULT when something happens. Replies never take the transmit
 * room kept for the loop's own messages. DRIVE and MOUNT are obeyed only after a HELLO with
 * the right version; a reset forgets that, so the motors stay off until the host handshakes
 * again. firmware_emulator/firmware.py is the same loop in Python. */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <string.h>

#include "ballbot_config.h"
#include "board.h"
#include "controller.h"
#include "frame.h"
#include "gyro.h"
#include "uart.h"

#define MOUNT_MAGIC 0xB0A7B0A7UL

typedef struct {
    uint8_t reset_cause, linked;
    uint16_t boot_count, tx_seq, reported_trips;
    uint32_t passes, next_status, next_overflow_fault, next_not_linked, reported_overflow;
    uint16_t battery_mv;
    decoder_t decoder;
} firmware_t;

static firmware_t fw;
static uint8_t mcusr_at_reset __attribute__((section(".noinit")));
/* The mount servos' last setpoint survives a reset (not a power loss): they hold there. */
static uint32_t mount_magic __attribute__((section(".noinit")));
static float mount_pan __attribute__((section(".noinit"))), mount_tilt
    __attribute__((section(".noinit")));
static uint16_t EEMEM boot_counter;

/* Before anything else: keep why we reset, and stop the MCU's watchdog from firing again. */
void early(void) __attribute__((naked, used, section(".init3")));
void early(void) {
    mcusr_at_reset = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

static uint8_t reset_cause(uint8_t mcusr) {
    if (mcusr & _BV(PORF)) return RESET_POWER_ON;
    if (mcusr & _BV(BORF)) return RESET_BROWN_OUT;
    if (mcusr & _BV(WDRF)) return RESET_WATCHDOG;
    if (mcusr & _BV(EXTRF)) return RESET_SOFTWARE; /* the reset line: button or host's DTR */
    return RESET_POWER_ON;
}

static void put16(uint8_t *at, uint16_t v) { memcpy(at, &v, 2); } /* AVR: little-endian */
static void put32(uint8_t *at, uint32_t v) { memcpy(at, &v, 4); }
static void putf(uint8_t *at, float v) { memcpy(at, &v, 4); }

static uint8_t send(uint8_t id, const uint8_t *body, uint8_t length, uint8_t keep_free) {
    uint8_t wire[MAX_WIRE_BYTES];
    uint8_t n = encode_frame(id, fw.tx_seq, body, length, wire);
    uint8_t sent = uart_send(wire, n, keep_free);
    if (sent) fw.tx_seq++; /* a gap the host sees is a frame lost on the wire */
    return sent;
}

static uint8_t report(uint8_t id, const uint8_t *body, uint8_t length) {
    return send(id, body, length, 0);
}

static uint8_t reply(uint8_t id, const uint8_t *body, uint8_t length) {
    return send(id, body, length, TELEMETRY_RESERVE_BYTES);
}

static void fault_body(uint8_t *body, uint32_t tick, uint8_t code, uint16_t detail) {
    put32(body, tick * TICK_PERIOD_US);
    body[4] = code;
    put16(body + 5, detail);
}

static void on_hello(const uint8_t *body, uint32_t tick) {
    uint16_t version = body[0] | (uint16_t)body[1] << 8;
    if (version == PROTOCOL_VERSION) {
        fw.linked = 1;
    } else {
        uint8_t fault[BODY_FAULT];
        fault_body(fault, tick, FAULT_BAD_VERSION, version);
        reply(MSG_FAULT, fault, sizeof fault);
    }
    uint8_t ack[BODY_HELLO_ACK] = {0};
    put16(ack, PROTOCOL_VERSION);
    memcpy(ack + 2, FIRMWARE_ID, sizeof FIRMWARE_ID - 1);
    put16(ack + 18, fw.boot_count);
    ack[20] = fw.reset_cause;
    reply(MSG_HELLO_ACK, ack, sizeof ack);
}

static void on_command(const message_t *m, uint32_t tick) {
    float a, b;
    memcpy(&a, m->body, 4);
    memcpy(&b, m->body + 4, 4);
    if (!fw.linked) {
        if (tick >= fw.next_not_linked) {
            uint8_t fault[BODY_FAULT];
            fw.next_not_linked = tick + FAULT_INTERVAL_TICKS;
            fault_body(fault, tick, FAULT_NOT_LINKED, m->id);
            reply(MSG_FAULT, fault, sizeof fault);
        }
    } else if (m->id == MSG_MOUNT) {
        controller_on_mount(a, b);
    } else if (m->body[8] >= PICKUP_CODE_COUNT) {
        fw.decoder.stats.unknown++; /* a value no host would send: ignore the frame */
    } else {
        controller_on_drive(tick, a, b, m->body[8]);
    }
}

static void handle(const message_t *m, uint32_t tick) {
    if (m->id == MSG_HELLO) {
        on_hello(m->body, tick);
    } else if (m->id == MSG_DRIVE || m->id == MSG_MOUNT) {
        on_command(m, tick);
    } else if (m->id == MSG_PING) {
        uint8_t pong[BODY_PONG];
        memcpy(pong, m->body, 4);
        put32(pong + 4, tick * TICK_PERIOD_US);
        reply(MSG_PONG, pong, sizeof pong);
    } else { /* a firmware-to-host message arriving here: not for us */
        fw.decoder.stats.unknown++;
    }
}

static void read_commands(uint32_t tick) {
    uint8_t budget = RX_BYTES_PER_PASS, frames = 0, byte;
    message_t message;
    while (budget && frames < RX_FRAMES_PER_PASS && uart_take(&byte)) {
        budget--;
        if (decoder_feed(&fw.decoder, byte, &message)) {
            frames++;
            handle(&message, tick);
        }
    }
}

static uint8_t flags(void) {
    uint8_t f = 0;
    if (controller_watchdog_tripped()) f |= FLAG_WATCHDOG_TRIPPED;
    if (fw.linked) f |= FLAG_LINKED;
    if (fw.battery_mv < LOW_BATTERY_MV) f |= FLAG_LOW_BATTERY;
    return f;
}

static void send_odometry(uint32_t tick, int32_t count) {
    uint8_t body[BODY_ODOMETRY];
    put32(body, tick * TICK_PERIOD_US);
    put16(body + 4, (uint16_t)count);
    putf(body + 6, controller_speed_mps());
    putf(body + 10, gyro_yaw_rate_radps());
    body[14] = flags();
    report(MSG_ODOMETRY, body, sizeof body);
}

static void send_status(uint32_t tick) {
    const rx_stats_t *s = &fw.decoder.stats;
    uint8_t body[BODY_STATUS];
    put32(body, tick * TICK_PERIOD_US);
    body[4] = flags();
    body[5] = fw.reset_cause;
    put16(body + 6, fw.battery_mv);
    put16(body + 8, controller_watchdog_trips());
    put16(body + 10, s->frames);
    put16(body + 12, s->dropped_crc);
    put16(body + 14, s->dropped_framing);
    put16(body + 16, s->unknown);
    report(MSG_STATUS, body, sizeof body);
}

static void report_overflow(uint32_t tick) {
    uint32_t lost = uart_rx_overflow_bytes();
    if (lost == fw.reported_overflow || tick < fw.next_overflow_fault) return;
    uint8_t body[BODY_FAULT]; /* detail: bytes lost since boot, saturating */
    fault_body(body, tick, FAULT_RX_OVERFLOW, lost > 0xFFFF ? 0xFFFF : (uint16_t)lost);
    if (report(MSG_FAULT, body, sizeof body)) {
        fw.reported_overflow = lost;
        fw.next_overflow_fault = tick + FAULT_INTERVAL_TICKS;
    }
}

static void send_telemetry(uint32_t tick, int32_t count) {
    uint8_t odometry = fw.passes % ODOMETRY_EVERY_TICKS == 0, status = tick >= fw.next_status;
    if (odometry || status) fw.battery_mv = board_battery_mv();
    if (odometry) send_odometry(tick, count);
    if (status) {
        send_status(tick);
        fw.next_status += STATUS_PERIOD_TICKS;
    }
    while (fw.reported_trips != controller_watchdog_trips()) {
        uint8_t body[BODY_FAULT];
        fault_body(body, tick, FAULT_DRIVE_WATCHDOG, ++fw.reported_trips);
        report(MSG_FAULT, body, sizeof body);
    }
    report_overflow(tick);
}

static void pass(uint32_t tick) {
    board_tick_busy(1);
    read_commands(tick);
    int32_t count = board_encoder();
    const outputs_t *outputs = controller_tick(tick, count);
    board_apply(outputs);
    if (outputs->mount_driven) {
        mount_pan = outputs->pan_rad;
        mount_tilt = outputs->tilt_rad;
        mount_magic = MOUNT_MAGIC;
    }
    send_telemetry(tick, count);
    fw.passes++;
    board_tick_busy(0);
}

static void boot(void) {
    memset(&fw, 0, sizeof fw);
    fw.reset_cause = reset_cause(mcusr_at_reset);
    if (fw.reset_cause == RESET_POWER_ON) mount_magic = 0;
    uint16_t count = eeprom_read_word(&boot_counter);
    fw.boot_count = (count == 0xFFFF ? 0 : count) + 1; /* erased EEPROM reads 0xFFFF */
    eeprom_update_word(&boot_counter, fw.boot_count);
    decoder_init(&fw.decoder);
    uint8_t held = mount_magic == MOUNT_MAGIC;
    controller_init(held ? mount_pan : 0.0f, held ? mount_tilt : 0.0f, held);
    board_init();
    uart_init();
    gyro_init();
    wdt_enable(WDTO_120MS); /* the MCU's own: a loop that hangs resets the board */
}

int main(void) {
    boot();
    sei();
    for (;;) {
        uint32_t tick = board_ticks();
        pass(tick);
        wdt_reset();
        board_wait_tick(tick);
    }
}
