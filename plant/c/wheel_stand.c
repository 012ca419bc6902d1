/* Twin of plant/devices/wheel.py's stand and wheel nodes; see wheel_stand.h. */
#include "wheel_stand.h"

#include <math.h>
#include <stddef.h>

#include "contract.h"

/* bus/contract.py TICK_S = TICK_MS / 1000.0: the same division of the same numbers, the same double */
#define WS_TICK_S ((double)CONTRACT_TICK_MS / 1000.0)

const uint16_t ws_layout[] = {(uint16_t)sizeof(wheel_stand_t), (uint16_t)offsetof(wheel_stand_t, motor),
                              (uint16_t)offsetof(wheel_stand_t, enc), (uint16_t)offsetof(wheel_stand_t, counts_per_rad),
                              (uint16_t)offsetof(wheel_stand_t, speed_log)};
const uint16_t ws_layout_len = 5;

double ws_motor_torque(ws_motor_t *m, double speed_rad_s, double dt_s)
{
    double w0, drive, ref, w_ss, w1;
    int sign;
    if (m->seized) {
        return 0.0;
    }
    w0 = speed_rad_s;
    drive = m->stall_torque_nm * m->duty;
    ref = w0 != 0.0 ? w0 : drive;
    sign = (ref > 0.0) - (ref < 0.0);
    if (w0 == 0.0 && fabs(drive) <= m->coulomb_friction_nm) {
        return 0.0;                                     /* static friction holds the rotor */
    }
    w_ss = (drive - m->coulomb_friction_nm * (double)sign) * m->inv_damping;
    if (!m->has_dt || dt_s != m->dt) {
        m->dt = dt_s;
        m->decay = exp(-dt_s / m->tau_e);
        m->has_dt = 1u;
    }
    w1 = w_ss + (w0 - w_ss) * m->decay;
    if (m->coulomb_friction_nm != 0.0 && w1 * (double)sign < 0.0) {
        if (fabs(drive) <= m->coulomb_friction_nm) {
            w1 = 0.0;                                   /* friction stops it, not reverses it */
        } else {                                        /* the drive breaks it away the other way */
            double t_zero = m->tau_e * log((w0 - w_ss) / -w_ss);
            int d = (drive > 0.0) - (drive < 0.0);
            double w_ss2 = (drive - m->coulomb_friction_nm * (double)d) * m->inv_damping;
            w1 = w_ss2 * -expm1(-(dt_s - t_zero) / m->tau_e);
        }
    }
    return m->rotor_inertia_kg_m2 * (w1 - w0) / dt_s;
}

void wheel_stand_receive(void *ctx, uint16_t id, const uint8_t *data, uint8_t len)
{
    wheel_stand_t *s = (wheel_stand_t *)ctx;
    int i;
    (void)len;
    for (i = 0; i < 3; i++) {
        if (id == s->pwm[i].id) {                       /* WheelNode._on_pwm */
            int32_t duty = (int32_t)eng_field(&s->pwm[i], data, s->pwm_duty);
            int32_t v = eng_field(&s->pwm[i], data, s->pwm_dir) ? -duty : duty;
            s->motor[i].duty = (double)v / (double)s->pwm_full_scale;
            s->ticks_since_pwm[i] = 0u;
            s->pwm_frames[i]++;
        }
    }
}

uint8_t wheel_stand_step(void *ctx, uint32_t tick, eng_frame_t *out)
{
    wheel_stand_t *s = (wheel_stand_t *)ctx;
    uint8_t n = 0;
    int i;
    if (s->owns_rotor && tick > 0u) {                   /* WheelStandNode.on_sync */
        double tau[3], none[3] = {0.0, 0.0, 0.0};
        for (i = 0; i < 3; i++) {
            tau[i] = ws_motor_torque(&s->motor[i], s->rotor->om[i], WS_TICK_S);
        }
        gyro_step(&s->gp, s->rotor, tau, none, WS_TICK_S);
    }
    for (i = 0; i < 3; i++) {                           /* WheelNode.on_sync */
        double angle;
        int64_t f[ENG_MAX_SIGNALS] = {0};
        s->ticks_since_pwm[i]++;
        if (s->ticks_since_pwm[i] > s->pwm_timeout_ticks[i]) {
            s->motor[i].duty = 0.0;
        }
        angle = gyro_wheel_angle_at(s->rotor, i, (double)tick * WS_TICK_S);
        s->enc_counter[i] = (s->enc_counter[i] + 1) & (((int64_t)1 << s->enc[i].bits[s->enc[i].counter_index]) - 1);
        f[0] = (int64_t)(angle * s->counts_per_rad) % (int64_t)s->encoder_counts;   /* ANGLE, VALID, COUNTER */
        f[1] = 1;
        f[s->enc[i].counter_index] = s->enc_counter[i];
        eng_pack(&s->enc[i], f, &out[n++]);
        if (tick % s->heartbeat_ticks == 0u) {
            int64_t h[ENG_MAX_SIGNALS] = {0};
            s->hb_counter[i] = (s->hb_counter[i] + 1) & (((int64_t)1 << s->hb[i].bits[s->hb[i].counter_index]) - 1);
            h[0] = s->hb_state;
            h[s->hb[i].counter_index] = s->hb_counter[i];
            eng_pack(&s->hb[i], h, &out[n++]);
        }
        if (s->speed_log != NULL && tick < s->n_log) {
            s->speed_log[3u * tick + (unsigned)i] = s->rotor->om[i];
            s->duty_log[3u * tick + (unsigned)i] = s->motor[i].duty;
        }
    }
    return n;
}
