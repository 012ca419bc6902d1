/* One C frame around a Python callable that switches callgrind's collection on for exactly its
 * duration (run with valgrind --tool=callgrind --collect-atstart=no: bus/instructions.py). Outside
 * valgrind the client requests are a few no-op instructions. */
#include <valgrind/callgrind.h>

void adcs_measured_region(void (*fn)(void));

void adcs_measured_region(void (*fn)(void))
{
    CALLGRIND_TOGGLE_COLLECT;
    fn();
    CALLGRIND_TOGGLE_COLLECT;
}
