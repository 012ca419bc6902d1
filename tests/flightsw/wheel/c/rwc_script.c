/*
 * Test driver for the C wheel firmware (host only, built with sanitizers by test_c_build.py):
 * reads one event per line from stdin and prints every frame the firmware sends.
 *     E angle valid counter      rwc_on_encoder         C mode counter setpoint   rwc_on_command
 *     S tick                     rwc_step               R id hexbytes             rwc_receive
 * Output: "id hexbytes" per frame sent, "r code" per R line, and "state ..." at the end.
 */
#include <stdio.h>
#include <stdlib.h>

#include "rwc.h"

int main(int argc, char **argv)
{
    rwc_state_t st;
    rwc_frame_t out[RWC_MAX_FRAMES];
    char line[128];
    rwc_init(&st, (uint8_t)(argc > 1 ? atoi(argv[1]) : 0), RWC_ROTOR_INERTIA_NKGM2, 0u);
    while (fgets(line, sizeof line, stdin) != NULL) {
        long a = 0, b = 0, c = 0;
        unsigned long t = 0;
        if (line[0] == 'E' && sscanf(line + 1, "%ld %ld %ld", &a, &b, &c) == 3) {
            rwc_on_encoder(&st, (uint16_t)a, (uint8_t)b, (uint8_t)c);
        } else if (line[0] == 'C' && sscanf(line + 1, "%ld %ld %ld", &a, &b, &c) == 3) {
            rwc_on_command(&st, (uint8_t)a, (uint8_t)b, (int16_t)c);
        } else if (line[0] == 'S' && sscanf(line + 1, "%lu", &t) == 1) {
            uint8_t i, n = rwc_step(&st, (uint32_t)t, out);
            for (i = 0u; i < n; i++) {
                uint8_t j;
                printf("%03x ", out[i].id);
                for (j = 0u; j < out[i].len; j++) printf("%02x", out[i].data[j]);
                printf("\n");
            }
        } else if (line[0] == 'R') {
            uint8_t data[8];
            unsigned id = 0, len = 0, byte;
            int off = 0, used = 0;
            if (sscanf(line + 1, "%x%n", &id, &off) != 1) return 2;
            while (len < 8u && sscanf(line + 1 + off, "%2x%n", &byte, &used) == 1) {
                data[len++] = (uint8_t)byte;
                off += used;
            }
            printf("r %d\n", rwc_receive(&st, (uint16_t)id, data, (uint8_t)len));
        } else {
            return 2;
        }
    }
    printf("state %ld %ld %ld %ld %d %d\n", (long)st.y, (long)st.u, (long)st.ref, (long)st.duty, st.mode, st.status);
    return 0;
}
