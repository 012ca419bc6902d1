/* Receive checks (checks.h): bus/catalogue.py make_check, statement by statement. */
#include "checks.h"

#include <string.h>

static uint8_t crc8_table[256];
static int crc8_ready = 0;

static void crc8_init(void)
{
    unsigned b, k;
    for (b = 0; b < 256u; b++) {
        unsigned crc = b;
        for (k = 0; k < 8u; k++) {
            crc = (crc & 0x80u) ? ((crc << 1) ^ 0x1Du) & 0xFFu : (crc << 1) & 0xFFu;
        }
        crc8_table[b] = (uint8_t)crc;
    }
    crc8_ready = 1;
}

uint32_t chk_size(void)
{
    return (uint32_t)sizeof(chk_rx_t);
}

uint32_t chk_spec_size(void)
{
    return (uint32_t)sizeof(chk_spec_t);
}

uint8_t chk_crc8(uint16_t id, const uint8_t *data, uint8_t n)
{
    unsigned crc, i;
    if (!crc8_ready) {
        crc8_init();
    }
    crc = crc8_table[crc8_table[0xFFu ^ (id & 0xFFu)] ^ (unsigned)(id >> 8)];
    for (i = 0; i < n; i++) {
        crc = crc8_table[crc ^ data[i]];
    }
    return (uint8_t)(crc ^ 0xFFu);
}

void chk_init(chk_rx_t *rx, uint32_t resync_frames)
{
    unsigned i;
    memset(rx, 0, sizeof *rx);
    for (i = 0; i < CHK_N_IDS; i++) {
        rx->last_counter[i] = -1;
        rx->pending[i] = -1;
    }
    rx->resync_frames = resync_frames;
}

int chk_set_spec(chk_rx_t *rx, uint16_t id, const chk_spec_t *spec)
{
    unsigned i;
    if (id >= CHK_N_IDS || spec->length > 8u || spec->n_signals > CHK_MAX_SIGNALS
        || spec->counter_index >= spec->n_signals || spec->modulo == 0u || (spec->modulo & (spec->modulo - 1u))) {
        return -1;
    }
    for (i = 0; i < spec->n_signals; i++) {
        if (spec->sig[i].length == 0u || spec->sig[i].length > 32u || spec->sig[i].start + spec->sig[i].length > 64u) {
            return -1;
        }
    }
    rx->spec[id] = *spec;
    rx->spec[id].known = 1u;
    return 0;
}

void chk_counts(const chk_rx_t *rx, uint32_t out[CHK_N_REASONS])
{
    unsigned i;
    out[0] = rx->accepted;
    for (i = 1; i < CHK_N_REASONS; i++) {
        out[i] = rx->rejects[i];
    }
}

static int reject(chk_rx_t *rx, int reason)
{
    rx->rejects[reason]++;
    return reason;
}

int chk_check(chk_rx_t *rx, uint16_t id, const uint8_t *data, uint8_t len)
{
    const chk_spec_t *s;
    uint64_t v = 0;
    int64_t f[CHK_MAX_SIGNALS];
    int64_t c, last;
    uint64_t mask;
    unsigned i;
    if (id >= CHK_N_IDS || !rx->spec[id].known) {
        return reject(rx, CHK_UNKNOWN_ID);
    }
    s = &rx->spec[id];
    if (len != s->length) {
        return reject(rx, CHK_WRONG_LENGTH);
    }
    if (s->has_crc && chk_crc8(id, data, (uint8_t)(len - 1u)) != data[len - 1u]) {
        return reject(rx, CHK_BAD_CRC);
    }
    for (i = 0; i < len; i++) {
        v |= (uint64_t)data[i] << (8u * i);
    }
    for (i = 0; i < s->n_signals; i++) {
        const chk_signal_t *g = &s->sig[i];
        uint64_t raw = (v >> g->start) & (((uint64_t)1 << g->length) - 1u);
        f[i] = (int64_t)raw;
        if (g->is_signed && (raw & ((uint64_t)1 << (g->length - 1u)))) {
            f[i] -= (int64_t)((uint64_t)1 << g->length);
        }
    }
    mask = s->modulo - 1u;
    c = f[s->counter_index];
    last = rx->last_counter[id];
    if (last >= 0 && (((uint64_t)(c - last)) & mask) != 1u) {
        if (c == last) {
            return reject(rx, CHK_COUNTER_REPEATED);
        }
        if (s->is_tick) {                     /* bus/integrity.py follows_candidate: RESYNC_FRAMES in a row */
            uint32_t run = (rx->pending[id] >= 0 && (((uint64_t)(c - rx->pending[id])) & mask) == 1u)
                               ? rx->pending_run[id] + 1u : 1u;
            if (run < rx->resync_frames) {
                if (rx->pending[id] < 0) {
                    rx->n_pending++;
                }
                rx->pending[id] = c;
                rx->pending_run[id] = run;
                return reject(rx, CHK_TICK_OUT_OF_WINDOW);
            }
        } else {
            int64_t held = rx->pending[id] >= 0 ? rx->pending[id] : c;
            if ((((uint64_t)(c - held)) & mask) != 1u) {
                if (rx->pending[id] < 0) {
                    rx->n_pending++;
                }
                rx->pending[id] = c;
                return reject(rx, CHK_COUNTER_SKIPPED);
            }
        }
        if (rx->pending[id] >= 0) {              /* re-synchronised: the candidate is used up */
            rx->pending[id] = -1;
            rx->n_pending--;
        }
    } else if (rx->n_pending && rx->pending[id] >= 0) {
        rx->pending[id] = -1;                  /* in sequence again */
        rx->n_pending--;
    }
    rx->last_counter[id] = c;                  /* intact and in sequence, even if its content is bad */
    for (i = 0; i < s->n_signals; i++) {
        if (s->sig[i].range && (f[i] < s->sig[i].lo || f[i] > s->sig[i].hi)) {
            return reject(rx, CHK_OUT_OF_RANGE);
        }
    }
    rx->accepted++;
    return CHK_OK;
}
