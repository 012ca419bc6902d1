/* The wheels, on their test stand or in the spacecraft, as one node of the tick engine (bus/c/engine.h): a C twin of
 * plant/devices/wheel.py's WheelStandNode (the rotors' owner, a body-held gyrostat: gyrostat.c)
 * and its three WheelNodes (WheelMotor.torque_nm, the encoder, the PWM driver's timeout, the
 * heartbeat), transcribed expression by expression. In the spacecraft (owns_rotor 0) the rotor state
 * is the spacecraft gyrostat's (its C twin's state, stepped by plant/spacecraft.py); frame layouts come from the DBC through
 * bus/engine.py codec_of, the tick from contract.h (CONTRACT_TICK_MS, which the firmware build generates from
 * bus/contract.py). The node's frames, in the order the Python host sends them: RW_ENC_X,
 * HB_RW_X (each heartbeat period), then Y, then Z. */
#ifndef PLANT_WHEEL_STAND_H
#define PLANT_WHEEL_STAND_H

#include <stdint.h>

#include "engine.h"
#include "gyrostat.h"

typedef struct {                        /* WheelMotor */
    double stall_torque_nm, coulomb_friction_nm, inv_damping, tau_e, rotor_inertia_kg_m2;
    double duty, dt, decay;
    uint8_t seized, has_dt;
} ws_motor_t;

typedef struct {
    gyro_params_t gp;                   /* body held */
    gyro_state_t gs;
    ws_motor_t motor[3];
    eng_codec_t enc[3], hb[3], pwm[3];  /* RW_ENC_<axis>, HB_RW_<axis>, RW_PWM_<axis> */
    int64_t enc_counter[3], hb_counter[3];
    uint32_t ticks_since_pwm[3], pwm_timeout_ticks[3], pwm_frames[3];
    double counts_per_rad;
    uint32_t heartbeat_ticks, pwm_full_scale, encoder_counts;
    uint8_t hb_state;                   /* HB_OPERATIONAL */
    uint8_t pwm_duty, pwm_dir;          /* RW_PWM signal indices of DUTY and DIR */
    double *speed_log, *duty_log;       /* per tick and wheel, n_log ticks (tick * 3 + axis); may be NULL */
    uint32_t n_log;
    gyro_state_t *rotor;                /* the rotors' owner: &gs on the stand, else the spacecraft's */
    uint8_t owns_rotor;                 /* 1: the stand (body held) steps gs every tick */
} wheel_stand_t;

extern const uint16_t ws_layout[];      /* sizeof, offsets of motor, enc, counts_per_rad, speed_log */
extern const uint16_t ws_layout_len;

/* WheelMotor.torque_nm */
double ws_motor_torque(ws_motor_t *m, double speed_rad_s, double dt_s);
/* engine node interface: RW_PWM_<axis> frames (checked by the host), and the step of a tick */
void wheel_stand_receive(void *ctx, uint16_t id, const uint8_t *data, uint8_t len);
uint8_t wheel_stand_step(void *ctx, uint32_t tick, eng_frame_t *out);

#endif
