/*
 * Host-only glue for the ctypes wrapper (flightsw/wheel/c/__init__.py): the layout of
 * rwc_state_t, so the wrapper can refuse a library whose struct differs from its own mirror.
 * Not part of the MCU sources (it needs <stddef.h> for offsetof).
 */
#include <stddef.h>

#include "rwc.h"

#define F(name) (uint16_t)offsetof(rwc_state_t, name)

/* sizeof(rwc_state_t), sizeof(rwc_frame_t), then the offset of every field in declaration order */
const uint16_t rwc_layout[] = {
    (uint16_t)sizeof(rwc_state_t), (uint16_t)sizeof(rwc_frame_t),
    F(ramp_den), F(ramp_rem), F(tick), F(last_cmd_tick), F(y), F(u), F(y_prev), F(kp), F(ki), F(ref),
    F(setpoint), F(duty), F(enc_gaps), F(enc_age), F(rejected_commands), F(sync_tick), F(rx_last_sync), F(rx_pend_sync), F(rx_pend_run),
    F(rx_rejects), F(enc_angle), F(pend_angle), F(axis), F(phase), F(enc_counter), F(enc_referenced),
    F(pend), F(pend_valid), F(pend_counter), F(saturated), F(mode), F(status), F(cnt_pwm), F(cnt_tlm),
    F(cnt_hb), F(rx_last_enc), F(rx_last_cmd), F(rx_have), F(rx_cand_enc), F(rx_cand_cmd),
};
const uint16_t rwc_layout_len = (uint16_t)(sizeof rwc_layout / sizeof rwc_layout[0]);
