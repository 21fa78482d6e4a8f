#include "uart.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "ballbot_config.h"
/* 115200 from 16 MHz: UBRR 16 with U2X gives 117647 baud, 2.1% fast (as the Arduino core
 * runs it); within what 8N1 tolerates, past setbaud's default 2%. */
#define BAUD_TOL 3
#include <util/setbaud.h>

#if RX_BUFFER_BYTES != 256 || TX_BUFFER_BYTES != 256
#error "the rings index with a wrapping uint8_t: they hold 256 bytes"
#endif

static volatile uint8_t rx_ring[RX_BUFFER_BYTES], tx_ring[TX_BUFFER_BYTES];
static volatile uint8_t rx_head, rx_tail, tx_head, tx_tail;
static volatile uint16_t rx_count, tx_count; /* 0..256: a full ring is not an empty one */
static volatile uint32_t rx_overflow;
static uint16_t tx_dropped;

void uart_init(void) {
    UBRR0H = UBRRH_VALUE;
    UBRR0L = UBRRL_VALUE;
#if USE_2X
    UCSR0A = _BV(U2X0);
#else
    UCSR0A = 0;
#endif
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8N1 */
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

ISR(USART0_RX_vect) {
    uint8_t byte = UDR0;
    if (rx_count == RX_BUFFER_BYTES) {
        rx_overflow++;
        return;
    }
    rx_ring[rx_head++] = byte;
    rx_count++;
}

ISR(USART0_UDRE_vect) {
    UDR0 = tx_ring[tx_tail++];
    if (--tx_count == 0) UCSR0B &= ~_BV(UDRIE0);
}

uint8_t uart_take(uint8_t *byte) {
    uint8_t taken = 0;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        if (rx_count) {
            *byte = rx_ring[rx_tail++];
            rx_count--;
            taken = 1;
        }
    }
    return taken;
}

uint8_t uart_send(const uint8_t *frame, uint8_t length, uint8_t keep_free) {
    uint16_t queued;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { queued = tx_count; }
    if (queued + length > (uint16_t)(TX_BUFFER_BYTES - keep_free)) {
        tx_dropped++;
        return 0;
    }
    for (uint8_t i = 0; i < length; i++) tx_ring[(uint8_t)(tx_head + i)] = frame[i];
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        tx_head += length;
        tx_count += length;
        UCSR0B |= _BV(UDRIE0);
    }
    return 1;
}

uint32_t uart_rx_overflow_bytes(void) {
    uint32_t lost;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { lost = rx_overflow; }
    return lost;
}

uint16_t uart_tx_dropped_frames(void) { return tx_dropped; }
