/* SLCAN frame lines (see slcan.h). */
#include "slcan.h"

static int hex_value(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
}

int slcan_parse(const char *line, unsigned n, uint16_t *id, uint8_t *len, uint8_t data[8])
{
    unsigned i;
    int v = 0;
    if (n < 5u || line[0] != 't') return -1;
    for (i = 1u; i < 4u; i++) {
        const int d = hex_value(line[i]);
        if (d < 0) return -1;
        v = v * 16 + d;
    }
    if (v > 0x7FF || line[4] < '0' || line[4] > '8') return -1;
    *id = (uint16_t)v;
    *len = (uint8_t)(line[4] - '0');
    if (n != 5u + 2u * *len) return -1;
    for (i = 0u; i < *len; i++) {
        const int hi = hex_value(line[5u + 2u * i]), lo = hex_value(line[6u + 2u * i]);
        if (hi < 0 || lo < 0) return -1;
        data[i] = (uint8_t)(hi * 16 + lo);
    }
    return 0;
}

unsigned slcan_format(uint16_t id, uint8_t len, const uint8_t *data, char *out)
{
    static const char digits[] = "0123456789ABCDEF";
    unsigned n = 0u, i;
    out[n++] = 't';
    out[n++] = digits[(id >> 8) & 0xFu];
    out[n++] = digits[(id >> 4) & 0xFu];
    out[n++] = digits[id & 0xFu];
    out[n++] = (char)('0' + len);
    for (i = 0u; i < len; i++) {
        out[n++] = digits[data[i] >> 4];
        out[n++] = digits[data[i] & 0xFu];
    }
    out[n++] = '\r';
    return n;
}
