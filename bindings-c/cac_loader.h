/*
 * cac_loader: load libcac at run time (dlopen) instead of linking it at build time.
 *
 * For hosts that treat cac as a plugin, e.g. a controller that may run without it. The
 * loader is plain C99 + POSIX (dlopen); compile cac_loader.c into the host (it is installed
 * next to this header) or link the `cac_loader` static library of the cac build, and link
 * the host with -ldl where the C library needs it.
 *
 *     cac_api api;
 *     char err[256];
 *     if (cac_api_load(&api, NULL, err, sizeof err) != 0) {
 *         fprintf(stderr, "cac unavailable: %s\n", err);
 *     } else {
 *         cac_agent *agent = NULL;
 *         if (api.agent_load("policy.cac", &agent) != CAC_OK) puts(api.last_error());
 *         ...
 *         api.agent_destroy(agent);
 *         cac_api_unload(&api);
 *     }
 *
 * The table holds one pointer per public function of cac.h, named without the `cac_`
 * prefix (`api.agent_create` is `cac_agent_create`). cac.h is included for its types
 * only: a host using the loader calls no `cac_*` function directly and needs no -lcac.
 *
 * Version rule: the library's cac_version() must have the MAJOR of the cac.h this file was
 * compiled with and a MINOR at least as large (newer libraries only add calls).
 *
 * The table is not thread-safe to load or unload; once loaded, its functions follow the
 * threading rules of cac.h.
 */
#ifndef CAC_LOADER_H
#define CAC_LOADER_H

#include <cac/cac.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Default library name for cac_api_load(api, NULL, ...): the shared library's SONAME. */
#define CAC_LOADER_DEFAULT_LIBRARY "libcac.so.0"

/* Return codes of cac_api_load (0 is success). */
#define CAC_LOADER_OK 0
#define CAC_LOADER_ERR_ARG 1     /* api is NULL */
#define CAC_LOADER_ERR_OPEN 2    /* dlopen failed (not found, wrong architecture, ...) */
#define CAC_LOADER_ERR_SYMBOL 3  /* a cac_* function is missing from the library */
#define CAC_LOADER_ERR_VERSION 4 /* the library's version does not satisfy the header's */

typedef struct cac_api {
    void *handle;    /* dlopen handle; NULL when not loaded */
    int lib_version; /* the library's cac_version() */

    /* ---- library ---- */
    int (*version)(void);
    const char *(*version_string)(void);
    const char *(*status_string)(cac_status status);
    const char *(*last_error)(void);

    /* ---- environments ---- */
    cac_status (*env_create)(const char *name, const char *options, uint64_t seed, cac_env **out);
    cac_status (*env_create_custom)(const cac_env_callbacks *callbacks, void *user, cac_env **out);
    cac_status (*env_dims)(const cac_env *env, size_t *obs_dim, size_t *act_dim);
    cac_status (*env_reset)(cac_env *env, float *obs, size_t obs_len);
    cac_status (*env_step)(cac_env *env, const float *action, size_t act_len, float *next_obs,
                           size_t obs_len, cac_step_info *info);
    cac_status (*env_describe)(const cac_env *env, char *buffer, size_t capacity, size_t *written);
    void (*env_destroy)(cac_env *env);

    /* ---- agents ---- */
    cac_status (*agent_create)(size_t obs_dim, size_t act_dim, const char *options, uint64_t seed,
                               cac_agent **out);
    cac_status (*agent_set_stage)(cac_agent *agent, int stage);
    cac_status (*agent_get_stage)(const cac_agent *agent, int *stage);
    cac_status (*agent_act)(cac_agent *agent, const float *obs, size_t obs_len, int deterministic,
                            float *action, size_t act_len);
    cac_status (*agent_observe)(cac_agent *agent, const cac_transition *transition);
    cac_status (*agent_update)(cac_agent *agent, uint32_t gradient_steps);
    cac_status (*train)(cac_agent *agent, cac_env *env, int stage, uint64_t env_steps,
                        cac_progress_fn progress, void *user);
    cac_status (*agent_stats)(const cac_agent *agent, cac_train_stats *out);
    cac_status (*evaluate)(cac_agent *agent, cac_env *env, uint32_t episodes, cac_eval_result *out);
    cac_status (*agent_save)(const cac_agent *agent, const char *path);
    cac_status (*agent_load)(const char *path, cac_agent **out);
    cac_status (*agent_dims)(const cac_agent *agent, size_t *obs_dim, size_t *act_dim);
    void (*agent_destroy)(cac_agent *agent);

    /* ---- safety queries ---- */
    cac_status (*query_safety)(const cac_agent *agent, const float *obs, size_t obs_len,
                               const float *action, size_t act_len, cac_safety *out);
    cac_status (*query_safety_batch)(const cac_agent *agent, size_t n, const float *obs,
                                     size_t obs_len, const float *actions, size_t act_len,
                                     cac_safety *out);

    /* ---- added in 0.1 after the first calls (new entries go at the end) ---- */
    cac_status (*agent_set_options)(cac_agent *agent, const char *options);

    /* ---- added in 0.2: environment state and the safety runtime ---- */
    cac_status (*env_get_state)(const cac_env *env, double *state, size_t capacity,
                                size_t *written);
    cac_status (*env_set_state)(cac_env *env, const double *state, size_t len, float *obs,
                                size_t obs_len);
    cac_status (*env_set_state_callbacks)(cac_env *env, const cac_env_state_callbacks *callbacks);
    cac_status (*certify)(cac_agent *agent, cac_env *env, uint64_t env_steps, const char *options,
                          cac_progress_fn progress, void *user);
    cac_status (*calibrate)(cac_agent *agent, cac_env *env, uint32_t states, uint32_t horizon,
                            double confidence, cac_calibration *out);
    cac_status (*agent_calibration)(const cac_agent *agent, cac_calibration *out);
    cac_status (*shield)(const cac_agent *agent, const float *obs, size_t obs_len,
                         const float *nominal, size_t act_len, float *action,
                         cac_shield_info *info);
    cac_status (*agent_export)(const cac_agent *agent, const char *path);
    cac_status (*agent_is_exported)(const cac_agent *agent, int *exported);
    cac_status (*agent_stats_sized)(const cac_agent *agent, cac_train_stats *out, size_t size);

    /* ---- added in 0.3: which environment an agent was trained in ---- */
    cac_status (*env_spec)(const cac_env *env, char *buffer, size_t capacity, size_t *written);
    cac_status (*agent_trained_env)(const cac_agent *agent, char *buffer, size_t capacity,
                                    size_t *written);
} cac_api;

/*
 * Opens the library at `path` (NULL: CAC_LOADER_DEFAULT_LIBRARY, found by the dynamic
 * linker's search) with RTLD_NOW | RTLD_LOCAL, resolves every function and checks the
 * version. Returns 0 on success. On failure returns a CAC_LOADER_ERR_* code, closes the
 * library, leaves *api zeroed and writes a NUL-terminated message naming the missing symbol
 * or the version mismatch into err (err may be NULL or err_len 0; long messages are cut).
 */
int cac_api_load(cac_api *api, const char *path, char *err, size_t err_len);

/* Closes the library and zeroes *api. NULL and an unloaded (zeroed) table are no-ops. */
void cac_api_unload(cac_api *api);

#ifdef __cplusplus
}
#endif

#endif /* CAC_LOADER_H */
