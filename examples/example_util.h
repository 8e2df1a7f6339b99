/* Small helpers the example programs share: a status check that prints the library's own
 * message, and a monotonic clock for progress lines. */
#ifndef CAC_EXAMPLE_UTIL_H
#define CAC_EXAMPLE_UTIL_H

#include <stdio.h>
#include <time.h>

#include "cac/cac.h"

/* Prints "<what> failed: <status> (<message>)" and returns 1 when s is not CAC_OK. */
static inline int check(cac_status s, const char *what) {
    if (s != CAC_OK) {
        fprintf(stderr, "%s failed: %s (%s)\n", what, cac_status_string(s), cac_last_error());
        return 1;
    }
    return 0;
}

static inline double now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#endif
