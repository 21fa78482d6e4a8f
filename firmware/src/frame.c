/* COBS (Cheshire and Baker, IEEE/ACM ToN 7(2), 1999), CRC-16/CCITT-FALSE and the frame
 * decoder, byte for byte the behaviour of ballbot/hal/protocol.py's FrameDecoder. */
#include "frame.h"

#include <math.h>
#include <string.h>
#include <util/crc16.h>

#include "board.h"

typedef struct {
    uint8_t id;
    uint8_t body_len;
    uint8_t float_mask; /* bit i: a float at body offset 4 i */
} known_message_t;

static const known_message_t KNOWN[KNOWN_MESSAGE_COUNT] = KNOWN_MESSAGES;

uint16_t crc16_ccitt_false(const uint8_t *data, uint8_t length) {
    /* avr-libc's XMODEM update is the CCITT polynomial 0x1021, MSB first, unreflected;
     * CCITT-FALSE is that with the initial value 0xFFFF and no final XOR. */
    uint16_t crc = 0xFFFF;
    for (uint8_t i = 0; i < length; i++) crc = _crc_xmodem_update(crc, data[i]);
    return crc;
}

void decoder_init(decoder_t *decoder) { memset(decoder, 0, sizeof *decoder); }

/* COBS-decode encoded[0..n) into out; the decoded length, or -1 for a broken encoding. */
static int16_t cobs_decode(const uint8_t *encoded, uint8_t n, uint8_t *out) {
    uint8_t i = 0, length = 0;
    while (i < n) {
        uint8_t code = encoded[i];
        uint16_t end = (uint16_t)i + code;
        if (code == 0 || end > n) return -1; /* zeros never reach here: the delimiter */
        for (uint8_t j = i + 1; j < end; j++) out[length++] = encoded[j];
        if (code != 0xFF && end < n) out[length++] = 0;
        i = (uint8_t)end;
    }
    return length;
}

static const known_message_t *known(uint8_t id) {
    for (uint8_t i = 0; i < KNOWN_MESSAGE_COUNT; i++)
        if (KNOWN[i].id == id) return &KNOWN[i];
    return 0;
}

static uint8_t floats_finite(const uint8_t *body, uint8_t mask) {
    for (uint8_t i = 0; mask; i++, mask >>= 1) {
        float value;
        if (!(mask & 1)) continue;
        memcpy(&value, body + 4 * i, sizeof value);
        if (!isfinite(value)) return 0;
    }
    return 1;
}

static uint8_t decode(decoder_t *d, message_t *out) {
    int16_t length = cobs_decode(d->buffer, d->length, d->payload);
    if (length < HEADER_BYTES + CRC_BYTES) { /* broken COBS, or too short */
        d->stats.dropped_framing++;
        return 0;
    }
    uint8_t body_end = (uint8_t)length - CRC_BYTES;
    uint16_t crc = d->payload[body_end] | (uint16_t)d->payload[body_end + 1] << 8;
    if (crc != crc16_ccitt_false(d->payload, body_end)) {
        d->stats.dropped_crc++;
        return 0;
    }
    const known_message_t *kind = known(d->payload[0]);
    if (!kind) {
        d->stats.unknown++;
        return 0;
    }
    uint8_t body_len = body_end - HEADER_BYTES;
    if (body_len != kind->body_len || !floats_finite(d->payload + HEADER_BYTES, kind->float_mask)) {
        d->stats.dropped_framing++;
        return 0;
    }
    d->stats.frames++;
    out->id = kind->id;
    out->seq = d->payload[1] | (uint16_t)d->payload[2] << 8;
    out->body_len = body_len;
    out->body = d->payload + HEADER_BYTES;
    return 1;
}

uint8_t decoder_feed(decoder_t *d, uint8_t byte, message_t *out) {
    if (byte == 0) { /* a delimiter ends the frame (or the overlong run being skipped) */
        uint8_t whole = 0;
        if (!d->overflow && d->length) {
            board_decode_busy(1);
            whole = decode(d, out);
            board_decode_busy(0);
        }
        d->overflow = 0;
        d->length = 0;
        return whole;
    }
    if (d->overflow) return 0;
    if (d->length == MAX_FRAME_BYTES) { /* longer than any frame: drop it, skip to the next 0 */
        d->stats.dropped_framing++;
        d->length = 0;
        d->overflow = 1;
        return 0;
    }
    d->buffer[d->length++] = byte;
    return 0;
}

uint8_t encode_frame(uint8_t id, uint16_t seq, const uint8_t *body, uint8_t body_len,
                     uint8_t *out) {
    uint8_t payload[MAX_PAYLOAD_BYTES];
    uint8_t n = 0;
    payload[n++] = id;
    payload[n++] = (uint8_t)seq;
    payload[n++] = (uint8_t)(seq >> 8);
    memcpy(payload + n, body, body_len);
    n += body_len;
    uint16_t crc = crc16_ccitt_false(payload, n);
    payload[n++] = (uint8_t)crc;
    payload[n++] = (uint8_t)(crc >> 8);
    /* COBS: every payload here is under 254 bytes, so one block per zero. */
    uint8_t length = 0;
    out[length++] = 0;
    uint8_t code_at = length++, code = 1;
    for (uint8_t i = 0; i < n; i++) {
        if (payload[i] == 0) {
            out[code_at] = code;
            code_at = length++;
            code = 1;
        } else {
            out[length++] = payload[i];
            code++;
        }
    }
    out[code_at] = code;
    out[length++] = 0;
    return length;
}
