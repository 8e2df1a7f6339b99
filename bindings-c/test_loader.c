/* Test of cac_loader against the built library:
 *   test_loader LIBCAC [partial=FAKE] [major=FAKE] [minor=FAKE] [default]
 * LIBCAC is the path of the built libcac; the optional FAKEs are stand-ins that export only
 * cac_version() (correct version, wrong major, too-old minor); `default` also loads by the
 * default name (needs LIBCAC's folder on LD_LIBRARY_PATH). */
#define _POSIX_C_SOURCE 200809L

#include <stdio.h>
#include <string.h>

#include "cac_loader.h"

static int passed = 0, failed = 0;

#define CHECK(cond)                                                                  \
    do {                                                                             \
        if (cond) {                                                                  \
            ++passed;                                                                \
        } else {                                                                     \
            ++failed;                                                                \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
        }                                                                            \
    } while (0)

static int is_zeroed(const cac_api *api) {
    static const cac_api zero;
    return memcmp(api, &zero, sizeof zero) == 0;
}

/* Every function pointer of a loaded table is set. */
static int all_resolved(const cac_api *api) {
    const char *p = (const char *)&api->version;
    const char *end = (const char *)api + sizeof *api;
    for (; p + sizeof(void *) <= end; p += sizeof(void *)) {
        void *fn;
        memcpy(&fn, p, sizeof fn);
        if (fn == NULL) return 0;
    }
    return 1;
}

/* A load of `path` fails with `code`, a message containing `needle`, and a zeroed table. */
static void expect_failure(const char *path, int code, const char *needle) {
    cac_api api;
    char err[512];
    int rc;
    memset(&api, 0xab, sizeof api);
    memset(err, 0, sizeof err);
    rc = cac_api_load(&api, path, err, sizeof err);
    printf("load '%s' -> %d: %s\n", path, rc, err);
    CHECK(rc == code);
    CHECK(err[0] != '\0');
    CHECK(strstr(err, needle) != NULL);
    CHECK(is_zeroed(&api));
    cac_api_unload(&api); /* a zeroed table is a no-op */
    CHECK(is_zeroed(&api));
}

static void test_library(const cac_api *api) {
    char expected[32];
    const char *text;
    cac_env *env = NULL;
    size_t obs_dim = 0, act_dim = 0;
    int version = api->version();

    CHECK(version == api->lib_version);
    CHECK(version / 10000 == CAC_VERSION_MAJOR);
    CHECK(version / 100 % 100 >= CAC_VERSION_MINOR);

    text = api->version_string();
    printf("library version %d, \"%s\"\n", version, text != NULL ? text : "(null)");
    CHECK(text != NULL && text[0] != '\0');
    snprintf(expected, sizeof expected, "%d.%d.%d", version / 10000, version / 100 % 100,
             version % 100);
    CHECK(text != NULL && strstr(text, expected) != NULL);

    text = api->status_string(CAC_ERR_NULL_ARG);
    CHECK(text != NULL && text[0] != '\0');
    CHECK(api->status_string(CAC_OK) != NULL);
    CHECK(text != NULL && api->status_string(CAC_OK) != NULL &&
          strcmp(text, api->status_string(CAC_OK)) != 0);
    CHECK(api->last_error() != NULL);

    /* a failing call through the table reports through the same library's last_error */
    CHECK(api->env_create("cartpole", NULL, 1, NULL) == CAC_ERR_NULL_ARG);
    CHECK(api->last_error() != NULL && api->last_error()[0] != '\0');

    CHECK(api->env_create("cartpole", NULL, 1, &env) == CAC_OK);
    CHECK(env != NULL);
    if (env != NULL) {
        CHECK(api->env_dims(env, &obs_dim, &act_dim) == CAC_OK);
        CHECK(obs_dim > 0 && act_dim > 0);
    }
    api->env_destroy(env);
    api->env_destroy(NULL);
    api->agent_destroy(NULL);
}

int main(int argc, char **argv) {
    cac_api api, second;
    char err[512];
    int i, rc;

    if (argc < 2) {
        fprintf(stderr, "usage: %s LIBCAC [partial=FAKE] [major=FAKE] [minor=FAKE] [default]\n",
                argv[0]);
        return 2;
    }

    rc = cac_api_load(&api, argv[1], err, sizeof err);
    if (rc != 0) fprintf(stderr, "cac_api_load: %s\n", err);
    CHECK(rc == CAC_LOADER_OK);
    CHECK(err[0] == '\0');
    if (rc == CAC_LOADER_OK) {
        CHECK(api.handle != NULL);
        CHECK(all_resolved(&api));
        test_library(&api);

        /* a second table of the same library is independent of the first */
        CHECK(cac_api_load(&second, argv[1], NULL, 0) == CAC_LOADER_OK);
        cac_api_unload(&api);
        CHECK(is_zeroed(&api));
        if (second.handle != NULL) {
            CHECK(second.version() == second.lib_version);
            CHECK(second.status_string(CAC_OK) != NULL);
        }
        cac_api_unload(&second);
        CHECK(is_zeroed(&second));
    }

    expect_failure("/nonexistent/dir/libcac.so.0", CAC_LOADER_ERR_OPEN,
                   "/nonexistent/dir/libcac.so.0");
    CHECK(cac_api_load(NULL, argv[1], err, sizeof err) == CAC_LOADER_ERR_ARG);
    CHECK(err[0] != '\0');
    CHECK(cac_api_load(&api, "/nonexistent/libcac.so", NULL, 0) == CAC_LOADER_ERR_OPEN);
    CHECK(cac_api_load(&api, "/nonexistent/libcac.so", err, 1) == CAC_LOADER_ERR_OPEN);
    CHECK(err[0] == '\0');
    CHECK(is_zeroed(&api));
    cac_api_unload(NULL);

    for (i = 2; i < argc; ++i) {
        if (strncmp(argv[i], "partial=", 8) == 0) {
            expect_failure(argv[i] + 8, CAC_LOADER_ERR_SYMBOL, "cac_version_string");
        } else if (strncmp(argv[i], "major=", 6) == 0) {
            expect_failure(argv[i] + 6, CAC_LOADER_ERR_VERSION, "version");
        } else if (strncmp(argv[i], "minor=", 6) == 0) {
            expect_failure(argv[i] + 6, CAC_LOADER_ERR_VERSION, "version");
        } else if (strcmp(argv[i], "default") == 0) {
            rc = cac_api_load(&api, NULL, err, sizeof err);
            if (rc != 0) fprintf(stderr, "cac_api_load(NULL): %s\n", err);
            CHECK(rc == CAC_LOADER_OK);
            CHECK(api.version != NULL && api.version() / 10000 == CAC_VERSION_MAJOR);
            cac_api_unload(&api);
        } else {
            fprintf(stderr, "unknown argument %s\n", argv[i]);
            ++failed;
        }
    }

    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
