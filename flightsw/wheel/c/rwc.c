/*
 * Reaction wheel controller firmware (see rwc.h). Each function names the Python function it
 * mirrors; the equations, Q formats and their sources are in those modules' docstrings.
 * Integer only: tests/flightsw/test_no_floats.py reads this file too.
 */
#include <string.h>

#include "rwc.h"
#include "adcs.h"       /* generated from bus/adcs.dbc by cantools (build.py) */
#include "contract.h"   /* generated from bus/contract.py and controller.py's timing (build.py) */

/* speed_loop.py */
#define KP_Q8 2797
#define KI_Q8 227
#define DUTY_MAX ((int32_t)CONTRACT_PWM_FULL_SCALE)
#define U_MAX_Q16 ((int64_t)DUTY_MAX * 65536)
/* controller.py */
#define SPEED_LOOP_TICKS ((uint32_t)RWC_SPEED_LOOP_TICKS)
#define HEARTBEAT_TICKS ((uint32_t)CONTRACT_HEARTBEAT_TICKS)
#define CMD_TIMEOUT_TICKS ((int64_t)RWC_CMD_TIMEOUT_TICKS)
#define ENCODER_TIMEOUT_TICKS ((uint32_t)RWC_ENCODER_TIMEOUT_TICKS)
#define HB_OPERATIONAL ((uint8_t)CONTRACT_HB_OPERATIONAL)
#define HALF_RPM_TO_Q16_NUM ((int64_t)1 << 22)
#define HALF_RPM_TO_Q16_DEN 375
#define TORQUE_RAMP_NUM ((int64_t)2048 * 65536 * 113)
#define TORQUE_RAMP_DEN_PER_NKGM2 710
#define SPEED_LIMIT_HALF_RPM ((int32_t)CONTRACT_WHEEL_SPEED_LIMIT_HALF_RPM)
#define TLM_SPEED_Q 8u               /* RW_TLM SPEED: Q8 counts per 5 ms (0.0114 rpm) */
#define TORQUE_LIMIT_UNM ((int32_t)CONTRACT_WHEEL_TORQUE_LIMIT_UNM)
#define REF_LIMIT_Q16 (((int64_t)SPEED_LIMIT_HALF_RPM * HALF_RPM_TO_Q16_NUM + HALF_RPM_TO_Q16_DEN / 2) \
                       / HALF_RPM_TO_Q16_DEN)   /* div_round(limit * 2**22, 375) = 134217728 */
/* frame ids of axis X; axis Y and Z are + 1 and + 2 (checked by build.py) */
#define ID_ENC ADCS_RW_ENC_X_FRAME_ID
#define ID_CMD ADCS_RW_CMD_X_FRAME_ID
#define ID_PWM ADCS_RW_PWM_X_FRAME_ID
#define ID_TLM ADCS_RW_TLM_X_FRAME_ID
#define ID_HB ADCS_HB_RWC_X_FRAME_ID
#define RX_SYNC 1u
#define RX_ENC 2u
#define RX_CMD 4u
#define RX_SYNC_PENDING 8u      /* rx_pend_sync holds an out-of-sequence SYNC tick */
#define RX_ENC_CAND 16u         /* rx_cand_enc holds an encoder counter rejected as a jump */
#define RX_CMD_CAND 32u         /* rx_cand_cmd: the same for the command */

/* --- fixedpoint.py ------------------------------------------------------------------------- */
static int64_t saturate_sym(int64_t x, int64_t limit)
{
    return x > limit ? limit : (x < -limit ? -limit : x);
}

/* x / 2**n rounded to nearest, ties away from zero (n >= 1; |x| < 2**62) */
static int64_t shift_round(int64_t x, unsigned n)
{
    const int64_t half = (int64_t)1 << (n - 1u);
    return x >= 0 ? (x + half) >> n : -((-x + half) >> n);
}

/* num / den rounded to nearest, ties away from zero (den > 0) */
static int64_t div_round(int64_t num, int64_t den)
{
    return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

/* Python's num // den (floor), den > 0 */
static int64_t floor_div(int64_t num, int64_t den)
{
    const int64_t q = num / den;
    return (num % den != 0 && num < 0) ? q - 1 : q;
}

/* a value to its 16-bit two's-complement field, as the Python packer's mask does */
static int16_t wrap16(int64_t x)
{
    return (int16_t)(((x + 32768) & 0xFFFF) - 32768);
}

static uint32_t inc_sat(uint32_t n)
{
    return n < UINT32_MAX ? n + 1u : n;
}

/* --- bus/integrity.py ---------------------------------------------------------------------- */
static uint8_t crc8_byte(uint8_t crc, uint8_t b)
{
    unsigned c = (unsigned)(crc ^ b);
    unsigned i;
    for (i = 0u; i < 8u; i++) {
        c = (c & 0x80u) ? ((c << 1) ^ 0x1Du) & 0xFFu : (c << 1) & 0xFFu;
    }
    return (uint8_t)c;
}

uint8_t rwc_frame_crc(uint16_t id, const uint8_t *payload, uint8_t n)
{
    uint8_t crc = 0xFFu;
    uint8_t i;
    crc = crc8_byte(crc, (uint8_t)(id & 0xFFu));
    crc = crc8_byte(crc, (uint8_t)(id >> 8));
    for (i = 0u; i < n; i++) {
        crc = crc8_byte(crc, payload[i]);
    }
    return (uint8_t)(crc ^ 0xFFu);
}

/* the CRC signal is the last byte (bus/catalogue.py checks this of every frame of the DBC) */
static void seal(rwc_frame_t *f, uint16_t id, int len)
{
    f->id = id;
    f->len = (uint8_t)len;
    f->data[len - 1] = rwc_frame_crc(id, f->data, (uint8_t)(len - 1));
}

static uint8_t next_counter(uint8_t c)        /* transmitter.py: 4-bit alive counters */
{
    return (uint8_t)((c + 1u) & 0x0Fu);
}

/* --- speed_loop.py ------------------------------------------------------------------------- */
static void loop_reset(rwc_state_t *st, int32_t y, int32_t duty)
{
    st->y_prev = y;
    st->u = (int32_t)saturate_sym((int64_t)duty * 65536, U_MAX_Q16);
}

static int32_t loop_update(rwc_state_t *st, int32_t ref, int32_t y)
{
    const int64_t du = shift_round((int64_t)st->ki * ((int64_t)ref - y)
                                   - (int64_t)st->kp * ((int64_t)y - st->y_prev), 8u);
    const int64_t u = st->u + du;
    st->y_prev = y;
    st->saturated = (uint8_t)(u > U_MAX_Q16 || u < -U_MAX_Q16);
    st->u = (int32_t)saturate_sym(u, U_MAX_Q16);
    return (int32_t)saturate_sym(shift_round(st->u, 16u), DUTY_MAX);
}

/* --- speed_filter.py ----------------------------------------------------------------------- */
static void filter_update(rwc_state_t *st, int32_t delta)
{
    const int64_t n = (int64_t)delta * 65536 - st->y;
    int64_t y = st->y + (n >= 0 ? (n + 10) / 20 : -((10 - n) / 20));
    y = y > INT32_MAX ? INT32_MAX : (y < INT32_MIN ? INT32_MIN : y);
    st->y = (int32_t)y;
}

/* --- controller.py ------------------------------------------------------------------------- */
void rwc_init(rwc_state_t *st, uint8_t axis, uint32_t rotor_inertia_nkgm2, uint8_t loop_phase)
{
    memset(st, 0, sizeof *st);
    st->axis = axis;
    st->phase = loop_phase;
    st->ramp_den = (int64_t)TORQUE_RAMP_DEN_PER_NKGM2 * rotor_inertia_nkgm2;
    st->kp = KP_Q8;
    st->ki = KI_Q8;
    st->last_cmd_tick = -1;
    st->mode = RWC_MODE_IDLE;
}

void rwc_on_encoder(rwc_state_t *st, uint16_t angle, uint8_t valid, uint8_t counter)
{
    st->pend = 1u;
    st->pend_angle = angle;
    st->pend_valid = valid;
    st->pend_counter = counter;
}

static int32_t setpoint_limit(uint8_t mode)
{
    switch (mode) {
    case RWC_MODE_IDLE: return 0;
    case RWC_MODE_DUTY: return DUTY_MAX;
    case RWC_MODE_SPEED: return SPEED_LIMIT_HALF_RPM;
    case RWC_MODE_TORQUE: return TORQUE_LIMIT_UNM;
    default: return -1;                        /* no such mode: every setpoint refused */
    }
}

void rwc_on_command(rwc_state_t *st, uint8_t mode, uint8_t counter, int16_t setpoint)
{
    const int32_t limit = setpoint_limit(mode);
    (void)counter;
    if (limit < 0 || setpoint > limit || setpoint < -limit) {
        st->rejected_commands = inc_sat(st->rejected_commands);
        st->status = (uint8_t)(st->status | RWC_STATUS_CMD_REJECTED);
        return;
    }
    st->status = (uint8_t)(st->status & ~(RWC_STATUS_CMD_REJECTED | RWC_STATUS_CMD_TIMEOUT));
    st->last_cmd_tick = st->tick;
    if (mode != st->mode) {
        loop_reset(st, st->y, st->duty);
        st->ref = st->y;
        st->ramp_rem = 0;
    }
    st->mode = mode;
    st->setpoint = setpoint;
}

/* encoder.py Encoder.update and controller.py _encoder_task */
static void encoder_task(rwc_state_t *st)
{
    int consecutive;
    if (!st->pend || !st->pend_valid) {
        st->pend = 0u;
        st->enc_age = inc_sat(st->enc_age);
        return;
    }
    st->pend = 0u;
    st->enc_age = 0u;
    consecutive = st->enc_referenced && ((st->pend_counter - st->enc_counter) & 0xFF) == 1;
    if (consecutive) {
        filter_update(st, ((st->pend_angle - st->enc_angle + 2048) & 0xFFF) - 2048);
    } else if (st->enc_referenced) {
        st->enc_gaps = inc_sat(st->enc_gaps);
    }
    st->enc_angle = st->pend_angle;
    st->enc_counter = st->pend_counter;
    st->enc_referenced = 1u;
}

static void speed_task(rwc_state_t *st, rwc_frame_t *out, uint8_t *n)
{
    const uint16_t axis = st->axis;
    int encoder_ok;
    int32_t y;
    uint8_t mode;
    struct adcs_rw_pwm_x_t pwm;
    struct adcs_rw_tlm_x_t tlm;

    if (st->last_cmd_tick >= 0 && st->mode != RWC_MODE_IDLE && st->tick - st->last_cmd_tick > CMD_TIMEOUT_TICKS) {
        st->mode = RWC_MODE_IDLE;
        st->setpoint = 0;
        st->status = (uint8_t)(st->status | RWC_STATUS_CMD_TIMEOUT);
    }
    encoder_ok = st->enc_age <= ENCODER_TIMEOUT_TICKS;
    st->status = (uint8_t)(encoder_ok ? st->status & ~RWC_STATUS_ENCODER_FAULT
                                      : st->status | RWC_STATUS_ENCODER_FAULT);
    y = st->y;
    mode = st->mode;
    if (mode == RWC_MODE_DUTY) {
        st->duty = st->setpoint;
    } else if (mode == RWC_MODE_SPEED || mode == RWC_MODE_TORQUE) {
        if (mode == RWC_MODE_SPEED) {
            st->ref = (int32_t)div_round(st->setpoint * HALF_RPM_TO_Q16_NUM, HALF_RPM_TO_Q16_DEN);
        } else {
            const int64_t num = st->setpoint * TORQUE_RAMP_NUM + st->ramp_rem;
            const int64_t step = floor_div(num, st->ramp_den);
            st->ramp_rem = num - step * st->ramp_den;
            st->ref = (int32_t)saturate_sym(st->ref + step, REF_LIMIT_Q16);
        }
        if (encoder_ok) {
            st->duty = loop_update(st, st->ref, y);
        } else {
            st->duty = 0;
            loop_reset(st, y, 0);
        }
    } else {
        st->duty = 0;
    }
    st->status = (uint8_t)(st->saturated && mode >= RWC_MODE_SPEED ? st->status | RWC_STATUS_SATURATED
                                                                  : st->status & ~RWC_STATUS_SATURATED);

    st->cnt_pwm = next_counter(st->cnt_pwm);
    memset(&pwm, 0, sizeof pwm);
    pwm.duty = (uint16_t)(st->duty < 0 ? -st->duty : st->duty);
    pwm.dir = (uint8_t)(st->duty < 0 ? ADCS_RW_PWM_X_DIR_NEGATIVE_CHOICE : ADCS_RW_PWM_X_DIR_POSITIVE_CHOICE);
    pwm.counter = st->cnt_pwm;
    seal(&out[*n], (uint16_t)(ID_PWM + axis), adcs_rw_pwm_x_pack(out[*n].data, &pwm, sizeof out[*n].data));
    (*n)++;

    st->cnt_tlm = next_counter(st->cnt_tlm);
    memset(&tlm, 0, sizeof tlm);
    /* |y| < 2**31, so the Q8 speed fits int32_t; the codec keeps its 20 bits, as the Python packer's mask */
    tlm.speed = (int32_t)shift_round(y, 16u - TLM_SPEED_Q);
    tlm.duty = (int16_t)st->duty;
    tlm.mode = mode;
    tlm.status = st->status;
    tlm.counter = st->cnt_tlm;
    tlm.ref = wrap16(shift_round((int64_t)st->ref * 375, 22u));
    seal(&out[*n], (uint16_t)(ID_TLM + axis), adcs_rw_tlm_x_pack(out[*n].data, &tlm, sizeof out[*n].data));
    (*n)++;
}

uint8_t rwc_step(rwc_state_t *st, uint32_t tick, rwc_frame_t out[RWC_MAX_FRAMES])
{
    uint8_t n = 0u;
    st->tick = tick;
    encoder_task(st);
    if (tick % SPEED_LOOP_TICKS == st->phase) {
        speed_task(st, out, &n);
    }
    if (tick % HEARTBEAT_TICKS == st->phase) {
        struct adcs_hb_rwc_x_t hb;
        st->cnt_hb = next_counter(st->cnt_hb);
        memset(&hb, 0, sizeof hb);
        hb.state = HB_OPERATIONAL;
        hb.counter = st->cnt_hb;
        out[n].id = (uint16_t)(ID_HB + st->axis);
        out[n].len = (uint8_t)adcs_hb_rwc_x_pack(out[n].data, &hb, sizeof out[n].data);
        n++;
    }
    return n;
}

/* --- bus/receiver.py: the checks a received frame passes before its handler ---------------- */
static int reject(rwc_state_t *st, int reason)
{
    st->rx_rejects[reason - 1] = inc_sat(st->rx_rejects[reason - 1]);
    return reason;
}

/* alive counter check (E2E profile 1 style): 0 in sequence, else the reason. A jump is rejected
 * and held in `*cand` (bit `cand_bit`); the sequence moves only when the next frame follows it
 * (bus/receiver.py): one stale frame never moves it. `*last` and the bit `have` in rx_have hold
 * the last accepted counter. */
static int check_counter(rwc_state_t *st, uint32_t counter, uint32_t *last, uint32_t modulo_mask, uint8_t have,
                         uint8_t *cand, uint8_t cand_bit)
{
    if ((st->rx_have & have) && ((counter - *last) & modulo_mask) != 1u) {
        if (counter == *last) {
            return RWC_RX_COUNTER_REPEATED;
        }
        if (!((st->rx_have & cand_bit) && ((counter - *cand) & modulo_mask) == 1u)) {
            *cand = (uint8_t)counter;
            st->rx_have = (uint8_t)(st->rx_have | cand_bit);
            return RWC_RX_COUNTER_SKIPPED;
        }
    }
    st->rx_have = (uint8_t)((st->rx_have | have) & (uint8_t)~cand_bit);
    *last = counter;
    return RWC_RX_OK;
}

/* length, then CRC over the id and payload (bus/receiver.py's order): RWC_RX_OK, else the reason, counted */
static int check_intact(rwc_state_t *st, uint16_t id, const uint8_t *data, uint8_t len, uint8_t length)
{
    if (len != length) return reject(st, RWC_RX_WRONG_LENGTH);
    if (rwc_frame_crc(id, data, (uint8_t)(len - 1u)) != data[len - 1u]) return reject(st, RWC_RX_BAD_CRC);
    return RWC_RX_OK;
}

int rwc_receive(rwc_state_t *st, uint16_t id, const uint8_t *data, uint8_t len)
{
    uint32_t last;
    int r;
    if (id == ADCS_SYNC_FRAME_ID) {
        struct adcs_sync_t m;
        r = check_intact(st, id, data, len, ADCS_SYNC_LENGTH);
        if (r != RWC_RX_OK) return r;
        (void)adcs_sync_unpack(&m, data, len);
        /* a time frame (bus/integrity.py follows_candidate): only the next tick; CONTRACT_RESYNC_FRAMES
         * out-of-sequence ticks in a row re-synchronise (a restarted master), fewer are refused */
        if ((st->rx_have & RX_SYNC) && (uint32_t)(m.tick - st->rx_last_sync) != 1u) {
            if (m.tick == st->rx_last_sync) return reject(st, RWC_RX_COUNTER_REPEATED);
            if ((st->rx_have & RX_SYNC_PENDING) && (uint32_t)(m.tick - st->rx_pend_sync) == 1u) {
                st->rx_pend_run++;
            } else {
                st->rx_pend_run = 1u;
            }
            if (st->rx_pend_run < (uint32_t)CONTRACT_RESYNC_FRAMES) {
                st->rx_pend_sync = m.tick;
                st->rx_have = (uint8_t)(st->rx_have | RX_SYNC_PENDING);
                return reject(st, RWC_RX_TICK_OUT_OF_WINDOW);
            }
        }
        st->rx_have = (uint8_t)((st->rx_have | RX_SYNC) & ~RX_SYNC_PENDING);
        st->rx_pend_run = 0u;
        st->rx_last_sync = m.tick;
        st->sync_tick = m.tick;
        return RWC_RX_SYNC;
    }
    if (id == ID_ENC + st->axis) {
        struct adcs_rw_enc_x_t m;
        r = check_intact(st, id, data, len, ADCS_RW_ENC_X_LENGTH);
        if (r != RWC_RX_OK) return r;
        (void)adcs_rw_enc_x_unpack(&m, data, len);
        last = st->rx_last_enc;
        r = check_counter(st, m.counter, &last, 0xFFu, RX_ENC, &st->rx_cand_enc, RX_ENC_CAND);
        st->rx_last_enc = (uint8_t)last;
        if (r != RWC_RX_OK) return reject(st, r);
        if (!adcs_rw_enc_x_angle_is_in_range(m.angle) || !adcs_rw_enc_x_valid_is_in_range(m.valid)) {
            return reject(st, RWC_RX_OUT_OF_RANGE);
        }
        rwc_on_encoder(st, m.angle, m.valid, m.counter);
        return RWC_RX_OK;
    }
    if (id == ID_CMD + st->axis) {
        struct adcs_rw_cmd_x_t m;
        r = check_intact(st, id, data, len, ADCS_RW_CMD_X_LENGTH);
        if (r != RWC_RX_OK) return r;
        (void)adcs_rw_cmd_x_unpack(&m, data, len);
        last = st->rx_last_cmd;
        r = check_counter(st, m.counter, &last, 0x0Fu, RX_CMD, &st->rx_cand_cmd, RX_CMD_CAND);
        st->rx_last_cmd = (uint8_t)last;
        if (r != RWC_RX_OK) return reject(st, r);
        if (!adcs_rw_cmd_x_mode_is_in_range(m.mode) || !adcs_rw_cmd_x_setpoint_is_in_range(m.setpoint)) {
            return reject(st, RWC_RX_OUT_OF_RANGE);
        }
        rwc_on_command(st, m.mode, m.counter, m.setpoint);
        return RWC_RX_OK;
    }
    return RWC_RX_NOT_MINE;
}
