/* USART0 at BAUD, 8N1, with interrupt-driven rings: the receive ring fills from the line and
 * loses (and counts) what arrives while it is full; frames go out whole or not at all, so the
 * loop never waits on the line (firmware_emulator/uart.py is the same port in Python). */
#ifndef BALLBOT_UART_H
#define BALLBOT_UART_H

#include <stdint.h>

void uart_init(void);

/* The next received byte into *byte; 0 when the ring is empty. */
uint8_t uart_take(uint8_t *byte);

/* Queue a whole frame if it fits leaving keep_free bytes of the ring free; 0: dropped. */
uint8_t uart_send(const uint8_t *frame, uint8_t length, uint8_t keep_free);

/* Bytes lost because they arrived while the receive ring was full, since boot. */
uint32_t uart_rx_overflow_bytes(void);

/* Frames not sent because the transmit ring had no room for them, since boot. */
uint16_t uart_tx_dropped_frames(void);

#endif
