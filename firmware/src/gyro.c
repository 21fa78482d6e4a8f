#include "gyro.h"

#include <avr/io.h>
#include <util/twi.h>

#include "ballbot_config.h"

/* A byte on the bus at 400 kHz takes 23 us (368 cycles); a stuck bus is given up on after
 * about ten times that, so a dead gyro never stalls the control tick. */
#define TWI_SPINS 2000
#define SLA_W (GYRO_I2C_ADDRESS << 1 | TW_WRITE)
#define SLA_R (GYRO_I2C_ADDRESS << 1 | TW_READ)

static float last_radps;

static uint8_t twi_run(uint8_t control) {
    TWCR = control | _BV(TWINT) | _BV(TWEN);
    for (uint16_t spin = 0; spin < TWI_SPINS; spin++)
        if (TWCR & _BV(TWINT)) return TW_STATUS;
    return 0xFF;
}

static void twi_stop(void) { TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO); }

static uint8_t twi_write(uint8_t byte, uint8_t expect) {
    TWDR = byte;
    return twi_run(0) == expect;
}

static uint8_t start_register(uint8_t reg) {
    uint8_t status = twi_run(_BV(TWSTA));
    if (status != TW_START && status != TW_REP_START) return 0;
    return twi_write(SLA_W, TW_MT_SLA_ACK) && twi_write(reg, TW_MT_DATA_ACK);
}

uint8_t gyro_init(void) {
    TWSR = 0; /* prescaler 1 */
    TWBR = (uint8_t)((F_CPU / GYRO_I2C_HZ - 16) / 2);
    uint8_t ok = start_register(GYRO_DLPF_FS) && twi_write(GYRO_DLPF_FS_VALUE, TW_MT_DATA_ACK);
    twi_stop();
    return ok;
}

static uint8_t read_z(int16_t *raw) {
    if (!start_register(GYRO_ZOUT_H)) return 0;
    uint8_t status = twi_run(_BV(TWSTA)); /* repeated start, then read two bytes */
    if (status != TW_REP_START || !twi_write(SLA_R, TW_MR_SLA_ACK)) return 0;
    if (twi_run(_BV(TWEA)) != TW_MR_DATA_ACK) return 0;
    uint8_t high = TWDR;
    if (twi_run(0) != TW_MR_DATA_NACK) return 0;
    *raw = (int16_t)((uint16_t)high << 8 | TWDR);
    return 1;
}

float gyro_yaw_rate_radps(void) {
    int16_t raw;
    if (read_z(&raw)) last_radps = raw * GYRO_RADPS_PER_LSB;
    twi_stop();
    return last_radps;
}
