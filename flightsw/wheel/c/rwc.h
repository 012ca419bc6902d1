/*
 * Reaction wheel controller firmware, portable C99: the same loop as the Python firmware in
 * flightsw/wheel/ (controller.py, encoder.py, speed_filter.py, speed_loop.py, fixedpoint.py),
 * bit for bit. Integer only, no dynamic memory, no libc beyond <stdint.h> and <string.h>; all
 * state in one rwc_state_t. Frame layouts come from bus/adcs.dbc through the codec cantools
 * generates at build time (adcs.h / adcs.c, node RWC_X; the three axes share one layout and
 * their ids differ by the axis index, which the build checks).
 *
 * Use (one controller, one MCU or one host instance):
 *     rwc_init(&st, axis, ROTOR_INERTIA, 0);
 *     CAN receive interrupt:  rwc_receive(&st, id, data, len);        checks, then the handlers
 *     every 5 ms (on SYNC):   n = rwc_step(&st, tick, out);           send out[0..n-1] in order
 * The host wrapper (flightsw/wheel/c/__init__.py) calls rwc_on_encoder / rwc_on_command with
 * fields the Python receiver already checked, as the Python firmware's handlers get them.
 */
#ifndef RWC_H
#define RWC_H

#include <stdint.h>

/* modes (RW_CMD MODE) and status bits (RW_TLM STATUS), as controller.py */
#define RWC_MODE_IDLE 0u
#define RWC_MODE_DUTY 1u
#define RWC_MODE_SPEED 2u
#define RWC_MODE_TORQUE 3u
#define RWC_STATUS_SATURATED 1u
#define RWC_STATUS_CMD_TIMEOUT 2u
#define RWC_STATUS_ENCODER_FAULT 4u
#define RWC_STATUS_CMD_REJECTED 8u

#define RWC_ROTOR_INERTIA_NKGM2 88100u  /* 88.1e-6 kg m^2, docs/reference.md */
#define RWC_MAX_FRAMES 3u               /* frames one step can send: PWM, TLM, HB */

/* rwc_receive results; 1..6 are counted in rx_rejects[] */
#define RWC_RX_OK 0
#define RWC_RX_WRONG_LENGTH 1
#define RWC_RX_BAD_CRC 2
#define RWC_RX_COUNTER_REPEATED 3
#define RWC_RX_COUNTER_SKIPPED 4
#define RWC_RX_OUT_OF_RANGE 5
#define RWC_RX_TICK_OUT_OF_WINDOW 6     /* a SYNC whose tick is not the next one */
#define RWC_RX_NOT_MINE 7               /* another node's frame: ignored, not counted */
#define RWC_RX_SYNC 8                   /* SYNC accepted: st->sync_tick holds its tick */

typedef struct {
    uint16_t id;                        /* 11-bit CAN id */
    uint8_t len;                        /* DLC */
    uint8_t data[8];
} rwc_frame_t;

/* Fields ordered by width, so the layout has no padding (the host wrapper mirrors it and checks
 * it against rwc_layout[] in rwc_host.c). */
typedef struct {
    int64_t ramp_den;                   /* 710 * rotor inertia [1e-9 kg m^2] */
    int64_t ramp_rem;                   /* torque ramp division remainder, [0, ramp_den) */
    int64_t tick;                       /* tick of the last step */
    int64_t last_cmd_tick;              /* tick of the last accepted command, -1 none yet */
    int32_t y;                          /* filtered speed, Q16 counts per 5 ms */
    int32_t u;                          /* speed loop accumulator, Q16 PWM counts */
    int32_t y_prev;                     /* speed at the previous loop step, Q16 */
    int32_t kp;                         /* Q8 gains, PWM counts per count/5 ms */
    int32_t ki;
    int32_t ref;                        /* speed reference, Q16 counts per 5 ms */
    int32_t setpoint;                   /* RW_CMD SETPOINT of the mode in force */
    int32_t duty;                       /* signed PWM counts, +-CONTRACT_PWM_FULL_SCALE (contract.h) */
    uint32_t enc_gaps;                  /* encoder samples that were not consecutive */
    uint32_t enc_age;                   /* ticks since the last valid encoder sample */
    uint32_t rejected_commands;
    uint32_t sync_tick;                 /* tick of the last SYNC rwc_receive accepted */
    uint32_t rx_last_sync;              /* last accepted alive counters (rwc_receive) */
    uint32_t rx_pend_sync;              /* the last out-of-sequence SYNC tick (RX_SYNC_PENDING) */
    uint32_t rx_pend_run;               /* consecutive ticks ending at rx_pend_sync (CONTRACT_RESYNC_FRAMES) */
    uint32_t rx_rejects[6];             /* by reason, index = RWC_RX_* - 1 */
    uint16_t enc_angle;                 /* last encoder angle, 12 bits */
    uint16_t pend_angle;                /* encoder sample received for the next step */
    uint8_t axis;                       /* 0 X, 1 Y, 2 Z */
    uint8_t phase;                      /* tick of the 100 ms and 1 s tasks in their period */
    uint8_t enc_counter;
    uint8_t enc_referenced;
    uint8_t pend;                       /* a sample is pending */
    uint8_t pend_valid;
    uint8_t pend_counter;
    uint8_t saturated;                  /* the speed loop clipped at its last step */
    uint8_t mode;
    uint8_t status;
    uint8_t cnt_pwm;                    /* alive counters of the frames sent */
    uint8_t cnt_tlm;
    uint8_t cnt_hb;
    uint8_t rx_last_enc;
    uint8_t rx_last_cmd;
    uint8_t rx_have;                    /* bit 0 SYNC, 1 encoder, 2 command: a counter was seen;
                                           bit 3 rx_pend_sync, 4 rx_cand_enc, 5 rx_cand_cmd hold one */
    uint8_t rx_cand_enc;                /* the last counter rejected as a jump (rwc_receive) */
    uint8_t rx_cand_cmd;
} rwc_state_t;

/* Reset state; axis 0..2 selects the frame ids (X id + axis). */
void rwc_init(rwc_state_t *st, uint8_t axis, uint32_t rotor_inertia_nkgm2, uint8_t loop_phase);

/* An encoder sample (RW_ENC ANGLE, VALID, COUNTER) for the next step; the last one wins. */
void rwc_on_encoder(rwc_state_t *st, uint16_t angle, uint8_t valid, uint8_t counter);

/* A command (RW_CMD MODE, COUNTER, SETPOINT): accepted or refused at once. */
void rwc_on_command(rwc_state_t *st, uint8_t mode, uint8_t counter, int16_t setpoint);

/* The work of SYNC(tick): encoder task, the 100 ms speed task, the 1 s heartbeat. Writes the
 * frames to send into out[] in sending order and returns how many (0..RWC_MAX_FRAMES). */
uint8_t rwc_step(rwc_state_t *st, uint32_t tick, rwc_frame_t out[RWC_MAX_FRAMES]);

/* A raw frame from the CAN driver: length, CRC-8, alive counter and DBC range checked as
 * bus/receiver.py does, then handed to rwc_on_encoder / rwc_on_command. Returns RWC_RX_*. */
int rwc_receive(rwc_state_t *st, uint16_t id, const uint8_t *data, uint8_t len);

/* CRC-8 SAE J1850 (AUTOSAR) over the data id (CAN id, 2 bytes little endian) and payload. */
uint8_t rwc_frame_crc(uint16_t id, const uint8_t *payload, uint8_t n);

#endif
