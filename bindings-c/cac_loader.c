/* cac_loader: see cac_loader.h. C99 + POSIX dlopen. */
#define _POSIX_C_SOURCE 200809L

#include "cac_loader.h"

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* Every pointer in the table is stored as the bytes of dlsym's void * (the POSIX idiom for
 * turning an object pointer into a function pointer without a cast ISO C forbids), so every
 * member must have the size of a void *. */
typedef char
    cac_loader_check_pointer_size_[sizeof(((cac_api *)0)->version) == sizeof(void *) ? 1 : -1];

typedef struct cac_loader_entry {
    const char *name;
    size_t offset;
} cac_loader_entry;

/* The unevaluated comparison with the declaration in cac.h makes the compiler diagnose a
 * member whose type drifted from its function ("comparison of distinct pointer types");
 * it references no symbol, so nothing is linked. */
#define CAC_LOADER_ENTRY(fn) \
    { "cac_" #fn, offsetof(cac_api, fn) + 0 * sizeof(((cac_api *)0)->fn == &cac_##fn) }

/* cac_version first: it is resolved and checked before the others, so a too-old library is
 * reported as a version mismatch rather than as the first call it lacks. */
static const cac_loader_entry cac_loader_entries[] = {
    CAC_LOADER_ENTRY(version),           CAC_LOADER_ENTRY(version_string),
    CAC_LOADER_ENTRY(status_string),     CAC_LOADER_ENTRY(last_error),
    CAC_LOADER_ENTRY(env_create),        CAC_LOADER_ENTRY(env_create_custom),
    CAC_LOADER_ENTRY(env_dims),          CAC_LOADER_ENTRY(env_reset),
    CAC_LOADER_ENTRY(env_step),          CAC_LOADER_ENTRY(env_describe),
    CAC_LOADER_ENTRY(env_destroy),       CAC_LOADER_ENTRY(agent_create),
    CAC_LOADER_ENTRY(agent_set_stage),   CAC_LOADER_ENTRY(agent_get_stage),
    CAC_LOADER_ENTRY(agent_act),         CAC_LOADER_ENTRY(agent_observe),
    CAC_LOADER_ENTRY(agent_update),      CAC_LOADER_ENTRY(train),
    CAC_LOADER_ENTRY(agent_stats),       CAC_LOADER_ENTRY(evaluate),
    CAC_LOADER_ENTRY(agent_save),        CAC_LOADER_ENTRY(agent_load),
    CAC_LOADER_ENTRY(agent_dims),        CAC_LOADER_ENTRY(agent_destroy),
    CAC_LOADER_ENTRY(query_safety),      CAC_LOADER_ENTRY(query_safety_batch),
    CAC_LOADER_ENTRY(agent_set_options), CAC_LOADER_ENTRY(env_get_state),
    CAC_LOADER_ENTRY(env_set_state),     CAC_LOADER_ENTRY(env_set_state_callbacks),
    CAC_LOADER_ENTRY(certify),           CAC_LOADER_ENTRY(calibrate),
    CAC_LOADER_ENTRY(agent_calibration), CAC_LOADER_ENTRY(shield),
    CAC_LOADER_ENTRY(agent_export),      CAC_LOADER_ENTRY(agent_is_exported),
    CAC_LOADER_ENTRY(agent_stats_sized), CAC_LOADER_ENTRY(env_spec),
    CAC_LOADER_ENTRY(agent_trained_env),
};

#define CAC_LOADER_N_ENTRIES (sizeof cac_loader_entries / sizeof cac_loader_entries[0])

static void cac_loader_message(char *err, size_t err_len, const char *format, ...) {
    va_list args;
    if (err == NULL || err_len == 0) return;
    va_start(args, format);
    vsnprintf(err, err_len, format, args);
    va_end(args);
}

static const char *cac_loader_dlerror(void) {
    const char *message = dlerror();
    return message != NULL ? message : "unknown error";
}

int cac_api_load(cac_api *api, const char *path, char *err, size_t err_len) {
    cac_api table;
    const char *name = path != NULL ? path : CAC_LOADER_DEFAULT_LIBRARY;
    int version, major, minor, patch;
    size_t i;

    if (err != NULL && err_len > 0) err[0] = '\0';
    if (api == NULL) {
        cac_loader_message(err, err_len, "cac_api_load: api is NULL");
        return CAC_LOADER_ERR_ARG;
    }
    memset(api, 0, sizeof *api);
    memset(&table, 0, sizeof table);

    (void)dlerror(); /* clear a stale message */
    table.handle = dlopen(name, RTLD_NOW | RTLD_LOCAL);
    if (table.handle == NULL) {
        cac_loader_message(err, err_len, "cannot load the cac library '%s': %s", name,
                           cac_loader_dlerror());
        return CAC_LOADER_ERR_OPEN;
    }

    for (i = 0; i < CAC_LOADER_N_ENTRIES; ++i) {
        void *symbol;
        (void)dlerror();
        symbol = dlsym(table.handle, cac_loader_entries[i].name);
        if (symbol == NULL) {
            cac_loader_message(err, err_len, "the cac library '%s' lacks the function %s: %s", name,
                               cac_loader_entries[i].name, cac_loader_dlerror());
            dlclose(table.handle);
            return CAC_LOADER_ERR_SYMBOL;
        }
        memcpy((char *)&table + cac_loader_entries[i].offset, &symbol, sizeof symbol);

        if (i == 0) { /* cac_version: check before resolving the rest */
            version = table.version();
            major = version / 10000;
            minor = version / 100 % 100;
            patch = version % 100;
            if (version < 0 || major != CAC_VERSION_MAJOR || minor < CAC_VERSION_MINOR) {
                cac_loader_message(err, err_len,
                                   "the cac library '%s' has version %d.%d.%d (cac_version() = "
                                   "%d), incompatible with cac.h %d.%d.%d: needs %d.x with "
                                   "x >= %d",
                                   name, major, minor, patch, version, CAC_VERSION_MAJOR,
                                   CAC_VERSION_MINOR, CAC_VERSION_PATCH, CAC_VERSION_MAJOR,
                                   CAC_VERSION_MINOR);
                dlclose(table.handle);
                return CAC_LOADER_ERR_VERSION;
            }
            table.lib_version = version;
        }
    }

    *api = table;
    return CAC_LOADER_OK;
}

void cac_api_unload(cac_api *api) {
    if (api == NULL) return;
    if (api->handle != NULL) dlclose(api->handle);
    memset(api, 0, sizeof *api);
}
