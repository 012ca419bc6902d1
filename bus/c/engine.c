/* The tick engine (engine.h). One allocation, at eng_new; nothing per tick. */
#include "engine.h"
#include "checks.h"

#include <stdlib.h>
#include <string.h>

const uint16_t eng_layout[] = {(uint16_t)sizeof(eng_frame_t), (uint16_t)sizeof(eng_row_t)};
const uint16_t eng_layout_len = 2;

typedef struct {
    eng_receive_fn receive;          /* NULL for a Python node */
    eng_step_fn step;                /* NULL for a Python node and a tick frame */
    void *ctx;
    chk_rx_t *rx;                    /* the host's checks, or NULL */
    uint32_t period, phase;
    uint16_t slot;
    uint16_t tick_id;                /* a tick frame's id */
    uint8_t kind;                    /* NODE_C, NODE_PYTHON, NODE_TICK_FRAME */
} node_t;

enum { NODE_C, NODE_PYTHON, NODE_TICK_FRAME };

struct eng {
    node_t nodes[ENG_MAX_NODES];
    uint16_t order[ENG_MAX_NODES];   /* node indices by slot */
    uint16_t n_nodes;
    uint64_t subs[ENG_N_IDS];        /* per id: the C nodes that receive it */
    uint64_t python_subs[ENG_N_IDS]; /* per id: the Python nodes that receive it */
    uint64_t python_mask;
    uint16_t sync_id;
    uint32_t tick;                   /* the open tick */
    int opened;                      /* SYNC(tick) sent, the rows of tick - 1 delivered */
    uint32_t seq;                    /* sequence in the open tick */
    eng_row_t open_rows[ENG_MAX_TICK_ROWS];
    uint32_t n_open;
    eng_row_t ring[ENG_RING_ROWS];
    uint64_t head, tail;             /* rows written, rows read */
    uint64_t last_start, last_end;   /* ring rows of the last closed tick (delivered at the next SYNC) */
};

void eng_pack(const eng_codec_t *c, const int64_t *fields, eng_frame_t *out)
{
    uint64_t v = 0;
    uint8_t i, n = c->has_crc ? (uint8_t)(c->length - 1u) : c->length;
    for (i = 0; i < c->n_signals && i < ENG_MAX_SIGNALS; i++) {
        uint64_t mask = (c->bits[i] >= 64u) ? ~(uint64_t)0 : (((uint64_t)1 << c->bits[i]) - 1u);
        v |= ((uint64_t)fields[i] & mask) << c->start[i];
    }
    memset(out, 0, sizeof *out);
    out->id = c->id;
    out->len = c->length;
    for (i = 0; i < n && i < 8u; i++) {
        out->data[i] = (uint8_t)((v >> (8u * i)) & 0xFFu);
    }
    if (c->has_crc && n < 8u) {
        out->data[n] = chk_crc8(c->id, out->data, n);
    }
}

uint64_t eng_field(const eng_codec_t *c, const uint8_t *data, uint8_t i)
{
    uint64_t v = 0;
    uint8_t k;
    for (k = 0; k < c->length && k < 8u; k++) {
        v |= (uint64_t)data[k] << (8u * k);
    }
    return (v >> c->start[i]) & (((uint64_t)1 << c->bits[i]) - 1u);
}

eng_t *eng_new(uint16_t sync_id)
{
    eng_t *e = calloc(1, sizeof *e);
    if (e != NULL) {
        e->sync_id = (uint16_t)(sync_id & 0x7FFu);
    }
    return e;
}

void eng_free(eng_t *e)
{
    free(e);
}

static int add(eng_t *e, node_t n)
{
    uint16_t i, at;
    if (e->n_nodes >= ENG_MAX_NODES || e->opened || e->head != 0u) {
        return ENG_E_FULL;
    }
    e->nodes[e->n_nodes] = n;
    at = e->n_nodes;                          /* insert into order, stable by slot */
    while (at > 0 && e->nodes[e->order[at - 1]].slot > n.slot) {
        e->order[at] = e->order[at - 1];
        at--;
    }
    e->order[at] = e->n_nodes;
    i = e->n_nodes++;
    return (int)i;
}

static int add_scheduled(eng_t *e, uint16_t slot, uint32_t period, uint32_t phase, uint8_t kind,
                         eng_receive_fn receive, eng_step_fn step, void *ctx)
{
    node_t n;
    if (period == 0u || phase >= period || slot == 0u) {
        return ENG_E_ARG;
    }
    memset(&n, 0, sizeof n);
    n.receive = receive;
    n.step = step;
    n.ctx = ctx;
    n.period = period;
    n.phase = phase;
    n.slot = slot;
    n.kind = kind;
    return add(e, n);
}

int eng_add_node(eng_t *e, uint16_t slot, uint32_t period, uint32_t phase, eng_receive_fn receive,
                 eng_step_fn step, void *ctx)
{
    return add_scheduled(e, slot, period, phase, NODE_C, receive, step, ctx);
}

int eng_add_python(eng_t *e, uint16_t slot, uint32_t period, uint32_t phase)
{
    int i = add_scheduled(e, slot, period, phase, NODE_PYTHON, NULL, NULL, NULL);
    if (i >= 0) {
        e->python_mask |= (uint64_t)1u << (unsigned)i;
    }
    return i;
}

int eng_add_tick_frame(eng_t *e, uint16_t slot, uint16_t id)
{
    node_t n;
    if (slot == 0u || id >= ENG_N_IDS) {
        return ENG_E_ARG;
    }
    memset(&n, 0, sizeof n);
    n.period = 1u;
    n.slot = slot;
    n.tick_id = id;
    n.kind = NODE_TICK_FRAME;
    return add(e, n);
}

int eng_set_checks(eng_t *e, int node, void *rx)
{
    if (node < 0 || node >= (int)e->n_nodes || e->nodes[node].kind != NODE_C) {
        return ENG_E_ARG;
    }
    e->nodes[node].rx = (chk_rx_t *)rx;
    return 0;
}

int eng_subscribe(eng_t *e, int node, uint16_t id)
{
    if (node < 0 || node >= (int)e->n_nodes || id >= ENG_N_IDS || e->nodes[node].kind == NODE_TICK_FRAME) {
        return ENG_E_ARG;
    }
    if (e->nodes[node].kind == NODE_PYTHON) {
        e->python_subs[id] |= (uint64_t)1u << (unsigned)node;
    } else if (e->nodes[node].receive != NULL) {
        e->subs[id] |= (uint64_t)1u << (unsigned)node;
    }
    return 0;
}

uint32_t eng_tick(const eng_t *e)
{
    return e->tick;
}

static int due(const node_t *n, uint32_t tick)
{
    return tick % n->period == n->phase;
}

int eng_due(const eng_t *e, int node)
{
    return node >= 0 && node < (int)e->n_nodes && e->nodes[node].kind == NODE_PYTHON && due(&e->nodes[node], e->tick);
}

static int append(eng_t *e, uint16_t slot, uint16_t id, const uint8_t *data, uint8_t len)
{
    eng_row_t *r;
    if (e->n_open >= ENG_MAX_TICK_ROWS || len > 8u || id >= ENG_N_IDS) {
        return ENG_E_FULL;
    }
    r = &e->open_rows[e->n_open++];
    memset(r, 0, sizeof *r);
    r->tick = e->tick;
    r->slot = slot;
    r->seq = (uint16_t)e->seq++;
    r->id = id;
    r->len = len;
    memcpy(r->data, data, len);
    return 0;
}

int eng_push(eng_t *e, uint16_t slot, uint16_t id, const uint8_t *data, uint8_t len)
{
    if (!e->opened || slot == 0u) {
        return ENG_E_ARG;
    }
    return append(e, slot, id, data, len);
}

static void tick_frame(uint16_t id, uint32_t tick, uint8_t out[5])
{
    out[0] = (uint8_t)(tick & 0xFFu);
    out[1] = (uint8_t)((tick >> 8) & 0xFFu);
    out[2] = (uint8_t)((tick >> 16) & 0xFFu);
    out[3] = (uint8_t)(tick >> 24);
    out[4] = chk_crc8(id, out, 4u);
}

static void to_ring(eng_t *e, const eng_row_t *r)
{
    e->ring[e->head % ENG_RING_ROWS] = *r;
    e->head++;
}

static void deliver(eng_t *e, const eng_row_t *r, int *python)
{
    uint64_t m = e->subs[r->id];
    if (e->python_subs[r->id] != 0u) {
        *python = 1;
    }
    chk_rx_t *seen[ENG_MAX_NODES];           /* hosts that checked this frame, and their verdicts */
    int verdict[ENG_MAX_NODES];
    unsigned n_seen = 0, h;
    while (m != 0u) {
        unsigned i = (unsigned)__builtin_ctzll(m);
        node_t *n = &e->nodes[i];
        int ok = 1;
        m &= m - 1u;
        if (n->rx != NULL) {
            for (h = 0; h < n_seen && seen[h] != n->rx; h++) {
            }
            if (h == n_seen) {
                seen[n_seen] = n->rx;
                verdict[n_seen++] = chk_check(n->rx, r->id, r->data, r->len);
            }
            ok = verdict[h] == CHK_OK;
        }
        if (ok) {
            n->receive(n->ctx, r->id, r->data, r->len);
        }
    }
}

/* Open e->tick: deliver the last tick's rows, then SYNC(tick). 1 when Python has work. */
static int open_tick(eng_t *e)
{
    uint8_t d[5];
    eng_row_t sync;
    uint64_t k;
    uint16_t i;
    int python = 0;
    for (k = e->last_start; k < e->last_end; k++) {
        deliver(e, &e->ring[k % ENG_RING_ROWS], &python);
    }
    tick_frame(e->sync_id, e->tick, d);
    memset(&sync, 0, sizeof sync);
    sync.tick = e->tick;
    sync.id = e->sync_id;
    sync.len = 5u;
    memcpy(sync.data, d, 5u);
    to_ring(e, &sync);
    deliver(e, &sync, &python);
    e->opened = 1;
    e->seq = 0u;
    e->n_open = 0u;
    for (i = 0; i < e->n_nodes && !python; i++) {
        if (e->nodes[i].kind == NODE_PYTHON && due(&e->nodes[i], e->tick)) {
            python = 1;
        }
    }
    return python;
}

/* Step the C nodes and tick frames of the open tick, sort its rows by (slot, seq), close it. */
static int close_tick(eng_t *e)
{
    eng_frame_t out[ENG_MAX_STEP_FRAMES];
    uint32_t i, j;
    for (i = 0; i < e->n_nodes; i++) {
        node_t *n = &e->nodes[e->order[i]];
        if (n->kind == NODE_TICK_FRAME) {
            uint8_t d[5];
            tick_frame(n->tick_id, e->tick, d);
            if (append(e, n->slot, n->tick_id, d, 5u) != 0) {
                return ENG_E_FULL;
            }
        } else if (n->kind == NODE_C && n->step != NULL && due(n, e->tick)) {
            uint8_t m = n->step(n->ctx, e->tick, out), f;
            for (f = 0; f < m && f < ENG_MAX_STEP_FRAMES; f++) {
                if (append(e, n->slot, out[f].id, out[f].data, out[f].len) != 0) {
                    return ENG_E_FULL;
                }
            }
        }
    }
    for (i = 1; i < e->n_open; i++) {          /* insertion sort: stable, by slot then seq */
        eng_row_t r = e->open_rows[i];
        j = i;
        while (j > 0 && (e->open_rows[j - 1].slot > r.slot
                         || (e->open_rows[j - 1].slot == r.slot && e->open_rows[j - 1].seq > r.seq))) {
            e->open_rows[j] = e->open_rows[j - 1];
            j--;
        }
        e->open_rows[j] = r;
    }
    e->last_start = e->head;
    for (i = 0; i < e->n_open; i++) {
        to_ring(e, &e->open_rows[i]);
    }
    e->last_end = e->head;
    e->opened = 0;
    e->tick++;
    return 0;
}

int eng_run(eng_t *e, uint32_t until)
{
    while (e->opened || e->tick < until) {
        if (!e->opened) {
            /* room for the closed tick's rows and this tick's, unread rows kept */
            if (e->head - e->tail + 2u * ENG_MAX_TICK_ROWS > ENG_RING_ROWS) {
                return ENG_RING_FULL;
            }
            if (open_tick(e)) {
                return ENG_PYTHON;
            }
        }
        if (close_tick(e) != 0) {
            return ENG_E_FULL;
        }
    }
    return ENG_DONE;
}

uint32_t eng_rows(eng_t *e, eng_row_t *out, uint32_t max)
{
    uint32_t n = 0;
    while (e->tail < e->head && n < max) {
        out[n++] = e->ring[e->tail % ENG_RING_ROWS];
        e->tail++;
    }
    return n;
}
