/* The library's identity through the public header, as a host program sees it: the version
 * number and string agree with the header's macros, the status codes keep their append-only
 * values and each has its own name, and destroying NULL handles is a no-op. */
#include <stdio.h>
#include <string.h>

#include "c_check.h"
#include "c_hosts.h"
#include "cac/cac.h"

static void test_library(void) {
    char want[64];
    int codes[] = {CAC_OK,
                   CAC_ERR_NULL_ARG,
                   CAC_ERR_INVALID_ARG,
                   CAC_ERR_SIZE_MISMATCH,
                   CAC_ERR_NONFINITE,
                   CAC_ERR_BAD_STATE,
                   CAC_ERR_IO,
                   CAC_ERR_FORMAT,
                   CAC_ERR_BUFFER_TOO_SMALL,
                   CAC_ERR_NOMEM,
                   CAC_ERR_INTERNAL};
    size_t i, j;
    CHECK(cac_version() == CAC_VERSION_NUMBER);
    snprintf(want, sizeof want, "%d.%d.%d", CAC_VERSION_MAJOR, CAC_VERSION_MINOR,
             CAC_VERSION_PATCH);
    CHECK(cac_version_string() != NULL && strcmp(cac_version_string(), want) == 0);
    CHECK(cac_last_error() != NULL);
    /* Append-only values. */
    CHECK(CAC_OK == 0 && CAC_ERR_NULL_ARG == 1 && CAC_ERR_INVALID_ARG == 2 &&
          CAC_ERR_SIZE_MISMATCH == 3 && CAC_ERR_NONFINITE == 4 && CAC_ERR_BAD_STATE == 5 &&
          CAC_ERR_IO == 6 && CAC_ERR_FORMAT == 7 && CAC_ERR_BUFFER_TOO_SMALL == 8 &&
          CAC_ERR_NOMEM == 9 && CAC_ERR_INTERNAL == 10);
    for (i = 0; i < sizeof codes / sizeof codes[0]; ++i) {
        const char *s = cac_status_string((cac_status)codes[i]);
        CHECK(s != NULL && s[0] != '\0');
        for (j = 0; j < i; ++j)
            CHECK(s != NULL && strcmp(s, cac_status_string((cac_status)codes[j])) != 0);
    }
    CHECK(cac_status_string((cac_status)12345) != NULL);
    /* destroy(NULL) is a no-op. */
    cac_env_destroy(NULL);
    cac_agent_destroy(NULL);
    CHECK(1);
}

int main(void) {
    test_library();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
