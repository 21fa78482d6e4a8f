/* The wire format's framing: COBS between 0x00 delimiters, CRC-16/CCITT-FALSE, and a decoder
 * that drops and counts whatever is broken (docs/protocol.md; the one definition is
 * ballbot/hal/protocol.py, whose constants ballbot_config.h carries). */
#ifndef BALLBOT_FRAME_H
#define BALLBOT_FRAME_H

#include <stdint.h>

#include "ballbot_config.h"

/* A decoded payload (header, body, CRC) is at most the longest frame less its code byte. */
#define MAX_PAYLOAD_BYTES (MAX_FRAME_BYTES - 1)
/* Header + the longest body + CRC, COBS-encoded, with both delimiters. */
#define MAX_WIRE_BYTES (WIRE_HELLO_ACK)

typedef struct {
    uint16_t frames;
    uint16_t dropped_crc;
    uint16_t dropped_framing;
    uint16_t unknown;
} rx_stats_t;

typedef struct {
    uint8_t id;
    uint16_t seq;
    uint8_t body_len;
    const uint8_t *body;
} message_t;

typedef struct {
    uint8_t buffer[MAX_FRAME_BYTES];
    uint8_t payload[MAX_PAYLOAD_BYTES];
    uint8_t length;
    uint8_t overflow;
    rx_stats_t stats;
} decoder_t;

uint16_t crc16_ccitt_false(const uint8_t *data, uint8_t length);

void decoder_init(decoder_t *decoder);

/* Take one byte from the line; returns 1 when it completes an intact message (then in *out,
 * its body pointing into the decoder, valid until the next byte). */
uint8_t decoder_feed(decoder_t *decoder, uint8_t byte, message_t *out);

/* Encode a message with both delimiters into out (MAX_WIRE_BYTES); returns its length. */
uint8_t encode_frame(uint8_t id, uint16_t seq, const uint8_t *body, uint8_t body_len,
                     uint8_t *out);

#endif
