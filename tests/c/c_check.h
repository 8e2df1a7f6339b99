/* The check helpers the plain C tests share: CHECK(cond), and EXPECT_OK / EXPECT_ERR for a
 * cac_status whose failure must come with a message (containing `needle`, when given, the
 * argument or option at fault), and the sentinels that show a failed call left its outputs
 * alone. Each test prints "N passed, M failed" from g_passed and g_failed. */
#ifndef CAC_TESTS_C_CHECK_H
#define CAC_TESTS_C_CHECK_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "cac/cac.h"

static int g_passed = 0, g_failed = 0;

#define CHECK(cond)                                        \
    do {                                                   \
        if (cond) {                                        \
            ++g_passed;                                    \
        } else {                                           \
            ++g_failed;                                    \
            printf("FAIL line %d: %s\n", __LINE__, #cond); \
            fflush(stdout);                                \
        }                                                  \
    } while (0)

static void check_status_at(int line, const char *expr, cac_status got, cac_status want,
                            const char *needle) {
    const char *msg = cac_last_error();
    int ok = got == want;
    if (ok && want != CAC_OK) {
        if (msg == NULL || msg[0] == '\0') ok = 0;
        if (ok && needle != NULL && strstr(msg, needle) == NULL) ok = 0;
    }
    if (ok) {
        ++g_passed;
    } else {
        ++g_failed;
        printf("FAIL line %d: %s\n    status %d (%s), expected %d (%s)", line, expr, (int)got,
               cac_status_string(got), (int)want, cac_status_string(want));
        if (want != CAC_OK && needle != NULL) printf(", message should contain \"%s\"", needle);
        printf("\n    last error: \"%s\"\n", msg ? msg : "(NULL)");
        fflush(stdout);
    }
}

#define EXPECT_OK(call) check_status_at(__LINE__, #call, (call), CAC_OK, NULL)
#define EXPECT_ERR(want, needle, call) check_status_at(__LINE__, #call, (call), (want), (needle))

/* A failing call must leave its outputs alone: fill them with a byte pattern no call would
 * produce by chance, then check that the pattern is still there. */
#define SENTINEL 0xA5
static inline void fill_sentinel(void *p, size_t n) {
    memset(p, SENTINEL, n);
}
static inline int is_sentinel(const void *p, size_t n) {
    const unsigned char *b = (const unsigned char *)p;
    size_t i;
    for (i = 0; i < n; ++i)
        if (b[i] != SENTINEL) return 0;
    return 1;
}

/* A pointer value never returned by the library, to check that *out is left alone. */
#define AGENT_SENTINEL ((cac_agent *)(uintptr_t)0x5EA1u)
#define ENV_SENTINEL ((cac_env *)(uintptr_t)0x5EA2u)

#endif
