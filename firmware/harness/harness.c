/* ballbot-sim: the firmware's ELF on simavr's ATmega2560, in lock-step with a driver.
 *
 *     ballbot-sim firmware/build/ballbot.elf      (commands on stdin, answers on stdout)
 *
 * The driver (firmware_emulator/avr.py) owns time: the simulated MCU only runs when told to,
 * for a given number of cycles, so a run is deterministic and as fast as simavr goes. One line
 * per command, one line per answer:
 *
 *   step CYCLES EDGES_WITHIN COUNT GYRO_RAW BATTERY_PIN_MV RX_HEX
 *       Run CYCLES cycles. The encoder's quadrature steps from where it is to COUNT (counts
 *       since power-on), evenly within the first EDGES_WITHIN cycles; the gyro's z register
 *       reads GYRO_RAW; the ADC pin sees BATTERY_PIN_MV; the bytes RX_HEX ("-": none) join the
 *       line into USART0, which carries them at BAUD, 8N1.
 *       -> ok CYCLE QUEUED STEER PAN TILT MOTOR INA INB TOP TOP_REV BOTTOM TICK DECODE TX_HEX
 *       CYCLE: cycles since the harness started (resets included); QUEUED: line bytes not yet
 *       delivered; STEER, PAN, TILT, MOTOR: "HIGH/PERIOD" of the pin's waveform in CPU cycles,
 *       from the timer that drives it (mode, prescaler, TOP, compare value; "0/0": no pulses,
 *       the pin is not driven by its timer); INA ... BOTTOM: the output pins' levels (a pin
 *       that is an input reads 0: the driver's pull-downs); TICK, DECODE: the longest high
 *       pulse of the timing pins that ended in this step, cycles (0: none); TX_HEX: what USART0
 *       sent ("-": nothing).
 *   reset CAUSE HOLD_CYCLES
 *       Reset the MCU (CAUSE: por, bor, wdr or ext, which sets PORF, BORF, WDRF or EXTRF) and
 *       hold it for HOLD_CYCLES before its first instruction (the start-up delay). The line's
 *       queued bytes are lost; EEPROM is kept.  -> ok CYCLE
 *   quit
 *
 * An error (a bad command, the MCU crashed) is one line "error ..." and exit status 1. */
#include <ctype.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avr_adc.h"
#include "avr_extint.h"
#include "avr_ioport.h"
#include "avr_twi.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"
#include "sim_regbit.h"

#include "ballbot_config.h"

#define LINE_BYTES 8192
#define QUEUE_BYTES 4096
#define BITS_PER_BYTE 10 /* 8N1 */

typedef struct {
    avr_t *avr;
    uint64_t base;    /* cycles before the last reset */
    uint64_t planned; /* where the steps so far end: an instruction's overshoot never adds up */
    /* the line into USART0 */
    uint8_t queue[QUEUE_BYTES];
    unsigned queue_head, queue_len, rx_pumping;
    uint64_t bytes_delivered, line_start; /* since the line last went busy */
    /* what USART0 sent this step */
    char tx_hex[2 * QUEUE_BYTES + 1];
    unsigned tx_len;
    /* the encoder */
    int64_t position, target;
    avr_cycle_count_t edge_interval;
    avr_irq_t *encoder_a, *encoder_b;
    /* the gyro on TWI */
    avr_irq_t *gyro_irq;
    uint8_t gyro_selected, gyro_reg, gyro_regs[128];
    /* the timing pins */
    uint64_t tick_rise, decode_rise, tick_max, decode_max;
} harness_t;

static harness_t h;

static void fail(const char *what) {
    printf("error %s\n", what);
    fflush(stdout);
    exit(1);
}

static uint64_t now(void) { return h.base + h.avr->cycle; }

/* One of simavr's peripherals by its kind ("twi", "uart") and name (0: the first). */
static avr_io_t *io_module(const char *kind, char name) {
    for (avr_io_t *io = h.avr->io_port; io; io = io->next) {
        if (!io->kind || strcmp(io->kind, kind)) continue;
        if (!name || ((avr_uart_t *)io)->name == name) return io; /* both start with io, name */
    }
    fail("simavr's atmega2560 lacks a peripheral the harness needs");
    return NULL;
}

/* ---- the line into USART0: one byte every 10 bit times ---------------------------------- */

static avr_cycle_count_t byte_due(uint64_t n) {
    return h.line_start + (n * BITS_PER_BYTE * F_CPU) / BAUD;
}

static avr_cycle_count_t rx_pump(avr_t *avr, avr_cycle_count_t when, void *param) {
    (void)param;
    if (!h.queue_len) {
        h.rx_pumping = 0;
        return 0;
    }
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT),
                  h.queue[h.queue_head]);
    h.queue_head = (h.queue_head + 1) % QUEUE_BYTES;
    h.queue_len--;
    h.bytes_delivered++;
    if (!h.queue_len) {
        h.rx_pumping = 0;
        return 0;
    }
    avr_cycle_count_t next = byte_due(h.bytes_delivered + 1);
    return next > when ? next : when + 1;
}

static void line_send(const uint8_t *bytes, unsigned n) {
    if (h.queue_len + n > QUEUE_BYTES) fail("the line's queue is full");
    for (unsigned i = 0; i < n; i++) h.queue[(h.queue_head + h.queue_len + i) % QUEUE_BYTES] = bytes[i];
    h.queue_len += n;
    if (!h.rx_pumping && h.queue_len) { /* the line was idle: the first byte arrives in 10 bits */
        h.rx_pumping = 1;
        h.line_start = h.avr->cycle;
        h.bytes_delivered = 0;
        avr_cycle_timer_register(h.avr, byte_due(1) - h.avr->cycle, rx_pump, NULL);
    }
}

/* simavr 1.6 times USART0's bytes (cycles_per_byte, both ways) from UBRR, U2X and the frame
 * format as they were when UBRRL was last written, and counts a parity bit whether or not
 * there is one: the firmware sets U2X after UBRR (the datasheet allows any order), so simavr
 * took 11 bit times at half speed, 2992 cycles a byte, where the MCU sends one in 1360. Its
 * time is set again here after any write to these registers, from the datasheet: start, data,
 * parity (UPMn1:0 of UCSRnC), stop bits, at (UBRR + 1) * 16 cycles a bit (8 with U2X). */
static const uint8_t UART_DATA_BITS[8] = {5, 6, 7, 8, 8, 8, 8, 9};
#define UCSRC_UPM_SHIFT 4 /* UPMn1:0 */

static void uart_retime(avr_t *avr, avr_uart_t *u) {
    unsigned ubrr = avr_regbit_get(avr, u->ubrrl) | avr_regbit_get(avr, u->ubrrh) << 8;
    unsigned bit = (ubrr + 1) * (avr_regbit_get(avr, u->u2x) ? 8 : 16);
    unsigned data = UART_DATA_BITS[avr_regbit_get(avr, u->ucsz) | avr_regbit_get(avr, u->ucsz2) << 2];
    unsigned parity = (avr->data[u->r_ucsrc] >> UCSRC_UPM_SHIFT) & 3 ? 1 : 0;
    u->cycles_per_byte = bit * (1 + data + parity + 1 + avr_regbit_get(avr, u->usbs));
}

static void uart_timing_write(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param) {
    (void)addr;
    (void)v; /* simavr's own handler, called before this one, has stored it */
    uart_retime(avr, param);
}

static void uart_timing_store(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param) {
    avr_core_watch_write(avr, addr, v); /* no handler of simavr's on this register */
    uart_retime(avr, param);
}

static void uart_timing_attach(void) {
    avr_uart_t *u = (avr_uart_t *)io_module("uart", '0');
    const avr_io_addr_t regs[] = {u->ubrrl.reg, u->ubrrh.reg, u->r_ucsra, u->r_ucsrb, u->r_ucsrc};
    for (unsigned i = 0; i < sizeof regs / sizeof regs[0]; i++) {
        int handled = h.avr->io[AVR_DATA_TO_IO(regs[i])].w.c != NULL;
        avr_register_io_write(h.avr, regs[i], handled ? uart_timing_write : uart_timing_store, u);
    }
}

static void tx_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    if (h.tx_len + 2 < sizeof h.tx_hex) {
        sprintf(h.tx_hex + h.tx_len, "%02x", value & 0xFF);
        h.tx_len += 2;
    }
}

/* ---- the encoder: quadrature steps towards the target ---------------------------------- */

static const uint8_t FORWARD[4] = ENCODER_FORWARD;

static avr_cycle_count_t encoder_pump(avr_t *avr, avr_cycle_count_t when, void *param) {
    (void)avr;
    (void)param;
    if (h.position == h.target) return 0;
    uint8_t before = FORWARD[h.position & 3];
    h.position += h.target > h.position ? 1 : -1;
    uint8_t after = FORWARD[h.position & 3];
    if ((before ^ after) & 2) avr_raise_irq(h.encoder_a, (after >> 1) & 1);
    if ((before ^ after) & 1) avr_raise_irq(h.encoder_b, after & 1);
    return h.position == h.target ? 0 : when + h.edge_interval;
}

/* Put the channels where the count says, without edges in between (the MCU is in reset). */
static void encoder_set(long long count) {
    h.position = h.target = count;
    uint8_t state = FORWARD[h.position & 3];
    avr_raise_irq(h.encoder_a, (state >> 1) & 1);
    avr_raise_irq(h.encoder_b, state & 1);
}

/* ---- the ITG-3200 on TWI: a register file, ZOUT from the driver ------------------------- */

/* simavr's master sends "START addr" when the firmware has put SLA+R/W on the bus, "WRITE
 * data" and "READ" for each byte, "STOP"; a slave answers within the call: ACK (data 1) for
 * the address and each written byte, READ with the byte for a read.
 *
 * simavr 1.6 (Debian's) has two bugs that stop a polled master (ours: avr-libc's idiom of
 * writing TWCR, waiting for TWINT, checking TWSR) after SLA+W, fixed here and harmless on
 * later simavr, which does both itself:
 * - TWINT is "sticky" and writing a one to it does not clear it, so the firmware sees the
 *   last status again at once; the datasheet's "cleared by writing a logic one" is done by
 *   twcr_write, after simavr's own handler (no new status is posted within that call: each
 *   comes from a cycle timer);
 * - its "data latch full" flag, set by the firmware's write of SLA+W to TWDR, is still set
 *   when it picks the status for the address, so it reports TW_MT_DATA_ACK (0x28), not
 *   TW_MT_SLA_ACK (0x18); on a real TWI the address has left the latch by then, so the
 *   device's ACK of SLA+W marks it empty. */
static avr_twi_t *twi_port(void) { return (avr_twi_t *)io_module("twi", 0); }

static void gyro_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    avr_twi_msg_irq_t v;
    v.u.v = value;
    if (v.u.twi.msg & TWI_COND_STOP) h.gyro_selected = 0;
    if (v.u.twi.msg & TWI_COND_START) {
        h.gyro_selected = (v.u.twi.addr >> 1) == GYRO_I2C_ADDRESS ? 1 : 0;
        if (h.gyro_selected) {
            h.gyro_selected = 1 + (v.u.twi.addr & 1); /* 1: written to, 2: read from */
            if (!(v.u.twi.addr & 1)) twi_port()->state &= (uint8_t)~TWI_COND_WRITE;
            avr_raise_irq(h.gyro_irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
        }
        return;
    }
    if (!h.gyro_selected) return;
    if (v.u.twi.msg & TWI_COND_WRITE) {
        avr_raise_irq(h.gyro_irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
        if (h.gyro_selected == 1) { /* first byte: the register; then data, auto-incrementing */
            h.gyro_selected = 3;
            h.gyro_reg = v.u.twi.data & 0x7F;
        } else {
            h.gyro_regs[h.gyro_reg++ & 0x7F] = v.u.twi.data;
        }
    }
    if (v.u.twi.msg & TWI_COND_READ) {
        avr_raise_irq(h.gyro_irq + TWI_IRQ_INPUT,
                      avr_twi_irq_msg(TWI_COND_READ, v.u.twi.addr, h.gyro_regs[h.gyro_reg++ & 0x7F]));
    }
}

static void twcr_write(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param) {
    (void)addr;
    avr_twi_t *twi = param;
    if (v & (1u << twi->twi.raised.bit)) avr_regbit_clear(avr, twi->twi.raised);
}

static void gyro_attach(void) {
    avr_twi_t *twi = twi_port();
    avr_register_io_write(h.avr, twi->r_twcr, twcr_write, twi);
    static const char *names[] = {"gyro.in", "gyro.out"};
    h.gyro_irq = avr_alloc_irq(&h.avr->irq_pool, 0, 2, names);
    avr_irq_register_notify(h.gyro_irq + TWI_IRQ_OUTPUT, gyro_hook, NULL);
    avr_connect_irq(h.gyro_irq + TWI_IRQ_INPUT, avr_io_getirq(h.avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
    avr_connect_irq(avr_io_getirq(h.avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), h.gyro_irq + TWI_IRQ_OUTPUT);
}

/* ---- the timing pins ------------------------------------------------------------------- */

static void busy_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    uint64_t *rise = param == &h.tick_max ? &h.tick_rise : &h.decode_rise;
    uint64_t *longest = param;
    if (value & 1) {
        *rise = now();
    } else if (*rise) {
        if (now() - *rise > *longest) *longest = now() - *rise;
        *rise = 0;
    }
}

/* ---- outputs: the timers' waveforms and the pins ---------------------------------------- */

static const uint16_t TIMER_BASE[6] = {0, 0x80, 0, 0x90, 0xA0, 0x120}; /* 16-bit timers 1, 3-5 */
static const uint16_t PRESCALER[8] = {0, 1, 8, 64, 256, 1024, 0, 0};

static avr_ioport_state_t port_state(char name) {
    avr_ioport_state_t state = {0};
    if (avr_ioctl(h.avr, AVR_IOCTL_IOPORT_GETSTATE(name), &state)) fail("no such port");
    return state;
}

static int pin_level(char port, int bit) {
    avr_ioport_state_t s = port_state(port);
    return ((s.ddr >> bit) & 1) && ((s.port >> bit) & 1);
}

/* "HIGH/PERIOD" in cycles of a pin driven by a 16-bit timer's output compare in fast PWM to
 * ICR (mode 14, non-inverting); "0/0" when the timer does not drive it. */
static void waveform(char *out, int timer, int channel, char port, int bit) {
    const uint8_t *d = h.avr->data;
    uint16_t base = TIMER_BASE[timer];
    uint8_t tccra = d[base], tccrb = d[base + 1];
    int mode = ((tccrb >> 3) & 3) << 2 | (tccra & 3);
    int com = (tccra >> (6 - 2 * channel)) & 3;
    unsigned prescaler = PRESCALER[tccrb & 7];
    int output = (port_state(port).ddr >> bit) & 1;
    if (mode != 14 || com != 2 || !prescaler || !output) {
        strcpy(out, pin_level(port, bit) ? "1/1" : "0/0");
        return;
    }
    unsigned top = d[base + 6] | d[base + 7] << 8;
    unsigned ocr = d[base + 8 + 2 * channel] | d[base + 9 + 2 * channel] << 8;
    unsigned high = (ocr >= top ? top : ocr) + 1;
    sprintf(out, "%lu/%lu", (unsigned long)high * prescaler, (unsigned long)(top + 1) * prescaler);
}

static void answer_step(void) {
    char steer[32], pan[32], tilt[32], motor[32];
    waveform(steer, STEERING_SERVO_TIMER, STEERING_SERVO_CHANNEL, STEERING_SERVO_PORT_LETTER, STEERING_SERVO_BIT);
    waveform(pan, PAN_SERVO_TIMER, PAN_SERVO_CHANNEL, PAN_SERVO_PORT_LETTER, PAN_SERVO_BIT);
    waveform(tilt, TILT_SERVO_TIMER, TILT_SERVO_CHANNEL, TILT_SERVO_PORT_LETTER, TILT_SERVO_BIT);
    waveform(motor, MOTOR_PWM_TIMER, MOTOR_PWM_CHANNEL, MOTOR_PWM_PORT_LETTER, MOTOR_PWM_BIT);
    printf("ok %llu %u %s %s %s %s %d %d %d %d %d %llu %llu %s\n", (unsigned long long)now(),
           h.queue_len, steer, pan, tilt, motor, pin_level(MOTOR_INA_PORT_LETTER, MOTOR_INA_BIT),
           pin_level(MOTOR_INB_PORT_LETTER, MOTOR_INB_BIT), pin_level(TOP_ROLLER_PORT_LETTER, TOP_ROLLER_BIT),
           pin_level(TOP_ROLLER_REVERSE_PORT_LETTER, TOP_ROLLER_REVERSE_BIT),
           pin_level(BOTTOM_ROLLER_PORT_LETTER, BOTTOM_ROLLER_BIT), (unsigned long long)h.tick_max,
           (unsigned long long)h.decode_max, h.tx_len ? h.tx_hex : "-");
    fflush(stdout);
}

/* ---- running ---------------------------------------------------------------------------- */

static avr_cycle_count_t stop_here(avr_t *avr, avr_cycle_count_t when, void *param) {
    (void)avr;
    (void)when;
    (void)param;
    return 0; /* only there so that a sleeping MCU wakes at the end of the step */
}

static void run_for(uint64_t cycles) {
    h.planned += cycles;
    if (h.planned <= now()) return;
    avr_cycle_timer_register(h.avr, h.planned - now(), stop_here, NULL);
    while (now() < h.planned) {
        /* Sleeping: jump to the next event (simavr 1.6 would creep there a cycle or two per
         * call); the event list's head is the soonest. */
        avr_cycle_timer_slot_p next = h.avr->cycle_timers.timer;
        if (h.avr->state == cpu_Sleeping && next && next->when > h.avr->cycle + 1)
            h.avr->cycle = next->when - 1;
        int state = avr_run(h.avr);
        if (state == cpu_Done || state == cpu_Crashed) fail("the MCU stopped (crashed or halted)");
    }
}

static void no_sleep(avr_t *avr, avr_cycle_count_t how_long) {
    (void)avr; /* simavr's own would wait out the sleep on the wall clock */
    (void)how_long;
}

/* simavr models a low-level external interrupt (ISCn = 00, every INTn's mode from reset
 * until the firmware sets it) by polling its pin every cycle while it is low, whether or not
 * the interrupt is enabled: the pan and tilt servo pins (INT4, 5) are driven low at boot and
 * stay low until the first MOUNT, so simavr would run cycle by cycle even while the MCU
 * sleeps. The firmware uses edges only (INT2, 3), so the polling is turned off (a low level
 * then acts as a falling edge); simavr turns it back on at each reset. */
static void level_interrupts_as_edges(void) {
    for (uint8_t n = 0; n < EXTINT_COUNT; n++) avr_extint_set_strict_lvl_trig(h.avr, n, 0);
}

static void quiet_uart(void) {
    uint32_t flags = 0;
    avr_ioctl(h.avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~AVR_UART_FLAG_STDIO; /* stdout is the driver's pipe */
    avr_ioctl(h.avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
}

static int hex_value(char c) { return isdigit((unsigned char)c) ? c - '0' : tolower((unsigned char)c) - 'a' + 10; }

static void do_step(char *args) {
    unsigned long long cycles, within;
    long long count;
    int gyro, battery_mv;
    char rx[LINE_BYTES];
    if (sscanf(args, "%llu %llu %lld %d %d %8000s", &cycles, &within, &count, &gyro, &battery_mv, rx) != 6)
        fail("step needs CYCLES EDGES_WITHIN COUNT GYRO_RAW BATTERY_PIN_MV RX_HEX");
    h.tx_len = 0;
    h.tx_hex[0] = 0;
    h.tick_max = h.decode_max = 0;
    if (h.planned + cycles <= now()) { /* held in reset all step: bytes and edges go unseen */
        encoder_set(count);
        run_for(cycles);
        answer_step();
        return;
    }
    if (strcmp(rx, "-") != 0) {
        uint8_t bytes[LINE_BYTES / 2];
        unsigned n = (unsigned)strlen(rx) / 2;
        for (unsigned i = 0; i < n; i++) bytes[i] = (uint8_t)(hex_value(rx[2 * i]) << 4 | hex_value(rx[2 * i + 1]));
        line_send(bytes, n);
    }
    /* Until the firmware has set full scale (FS_SEL=3), the ITG-3200's output is not the
     * rate (FS_SEL=0 is reserved); here it reads 0, so a failed gyro_init shows. */
    if (h.gyro_regs[GYRO_DLPF_FS] != GYRO_DLPF_FS_VALUE) gyro = 0;
    h.gyro_regs[GYRO_ZOUT_H] = (uint8_t)((uint16_t)gyro >> 8);
    h.gyro_regs[GYRO_ZOUT_H + 1] = (uint8_t)gyro;
    avr_raise_irq(avr_io_getirq(h.avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0), (uint32_t)battery_mv);
    long long steps = llabs(count - h.position);
    avr_cycle_timer_cancel(h.avr, encoder_pump, NULL);
    h.target = count;
    if (steps) {
        h.edge_interval = within / (unsigned long long)steps;
        if (!h.edge_interval) h.edge_interval = 1;
        avr_cycle_timer_register(h.avr, 1, encoder_pump, NULL);
    }
    run_for(cycles);
    answer_step();
}

static void do_reset(char *args) {
    char cause[8];
    unsigned long long hold;
    if (sscanf(args, "%7s %llu", cause, &hold) != 2) fail("reset needs CAUSE HOLD_CYCLES");
    uint64_t at = now();
    avr_reset(h.avr); /* also clears every cycle timer: the pumps stop */
    level_interrupts_as_edges();
    avr_regbit_clear(h.avr, h.avr->reset_flags.porf);
    if (!strcmp(cause, "por")) {
        avr_regbit_set(h.avr, h.avr->reset_flags.porf);
        memset(h.gyro_regs, 0, sizeof h.gyro_regs); /* the gyro lost power too */
    } else if (!strcmp(cause, "bor")) avr_regbit_set(h.avr, h.avr->reset_flags.borf);
    else if (!strcmp(cause, "wdr")) avr_regbit_set(h.avr, h.avr->reset_flags.wdrf);
    else if (!strcmp(cause, "ext")) avr_regbit_set(h.avr, h.avr->reset_flags.extrf);
    else fail("reset CAUSE is one of por, bor, wdr, ext");
    h.base = at + hold - h.avr->cycle; /* held in reset: no instruction runs meanwhile */
    h.planned = at;                    /* the steps of the hold pass without running */
    h.queue_len = h.rx_pumping = 0;
    h.tick_rise = h.decode_rise = 0;
    quiet_uart();
    printf("ok %llu\n", (unsigned long long)now());
    fflush(stdout);
}

static void attach(void) {
    avr_irq_register_notify(avr_io_getirq(h.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), tx_hook, NULL);
    uart_timing_attach();
    quiet_uart();
    h.encoder_a = avr_io_getirq(h.avr, AVR_IOCTL_IOPORT_GETIRQ(ENCODER_A_PORT_LETTER), ENCODER_A_BIT);
    h.encoder_b = avr_io_getirq(h.avr, AVR_IOCTL_IOPORT_GETIRQ(ENCODER_B_PORT_LETTER), ENCODER_B_BIT);
    avr_raise_irq(h.encoder_a, 0);
    avr_raise_irq(h.encoder_b, 0);
    avr_irq_register_notify(avr_io_getirq(h.avr, AVR_IOCTL_IOPORT_GETIRQ(TICK_BUSY_PORT_LETTER), TICK_BUSY_BIT),
                            busy_hook, &h.tick_max);
    avr_irq_register_notify(avr_io_getirq(h.avr, AVR_IOCTL_IOPORT_GETIRQ(DECODE_BUSY_PORT_LETTER), DECODE_BUSY_BIT),
                            busy_hook, &h.decode_max);
    gyro_attach();
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: ballbot-sim FIRMWARE.elf\n");
        return 2;
    }
    static elf_firmware_t firmware;
    if (elf_read_firmware(argv[1], &firmware)) fail("cannot read the firmware ELF");
    h.avr = avr_make_mcu_by_name("atmega2560");
    if (!h.avr) fail("simavr has no atmega2560");
    avr_init(h.avr);
    firmware.frequency = F_CPU;
    int out = dup(STDOUT_FILENO); /* simavr says what it loaded on stdout: the driver's pipe */
    dup2(STDERR_FILENO, STDOUT_FILENO);
    avr_load_firmware(h.avr, &firmware);
    fflush(stdout);
    dup2(out, STDOUT_FILENO);
    close(out);
    h.avr->frequency = F_CPU;
    h.avr->vcc = h.avr->avcc = h.avr->aref = 5000;
    h.avr->sleep = no_sleep;
    h.avr->log = LOG_ERROR;
    level_interrupts_as_edges();
    attach();
    static char line[LINE_BYTES + 64];
    while (fgets(line, sizeof line, stdin)) {
        if (!strncmp(line, "step ", 5)) do_step(line + 5);
        else if (!strncmp(line, "reset ", 6)) do_reset(line + 6);
        else if (!strncmp(line, "quit", 4)) return 0;
        else fail("unknown command (step, reset, quit)");
    }
    return 0;
}
