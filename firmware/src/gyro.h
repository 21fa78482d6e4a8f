/* The ITG-3200 gyro (SparkFun 9DOF) on the TWI bus: its z rate, counter-clockwise positive. */
#ifndef BALLBOT_GYRO_H
#define BALLBOT_GYRO_H

#include <stdint.h>

/* Set the range; 0 if the gyro did not answer. */
uint8_t gyro_init(void);

/* The yaw rate in rad/s; the last good reading when the bus fails. */
float gyro_yaw_rate_radps(void);

#endif
