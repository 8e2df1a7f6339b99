/* Checkpoints through the C ABI: a saved and loaded agent answers bit-identically and resumes
 * training bit-exactly; saves leave no temporary file and fail cleanly on unwritable paths;
 * truncated, bit-flipped, re-checksummed, newer, foreign and empty files are FORMAT or IO
 * errors that leave *out alone, never a crash. Temporary files are created in the current
 * directory with names unique to this process and removed at the end. */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "c_check.h"
#include "c_files.h"
#include "c_hosts.h"
#include "cac/cac.h"

/* ---- checkpoints ---------------------------------------------------------------------- */

enum { NQ = 12 };

static void query_all(const cac_agent *a, const float *obs, const float *acts, cac_safety *v,
                      cac_safety *q) {
    int i;
    for (i = 0; i < NQ; ++i) {
        EXPECT_OK(cac_query_safety(a, obs + i * OBS, OBS, NULL, 0, &v[i]));
        EXPECT_OK(cac_query_safety(a, obs + i * OBS, OBS, acts + i * ACT, ACT, &q[i]));
    }
}

static int all_same(const cac_safety *x, const cac_safety *y) {
    int i;
    for (i = 0; i < NQ; ++i)
        if (!same_safety(&x[i], &y[i])) return 0;
    return 1;
}

/* Loads `path` expecting `want`, with *out left at the sentinel. */
static void expect_load_fails_at(int line, const char *path, cac_status want, const char *what) {
    cac_agent *out = AGENT_SENTINEL;
    cac_status s = cac_agent_load(path, &out);
    char expr[200];
    snprintf(expr, sizeof expr, "cac_agent_load(%s)", what);
    check_status_at(line, expr, s, want, NULL);
    if (out != AGENT_SENTINEL) {
        ++g_failed;
        printf("FAIL line %d: %s changed *out\n", line, expr);
        if (s == CAC_OK) cac_agent_destroy(out);
    } else {
        ++g_passed;
    }
}
#define EXPECT_LOAD_FAILS(path, want, what) expect_load_fails_at(__LINE__, path, want, what)

static void test_checkpoints(void) {
    cac_agent *a = small_agent(8), *b = NULL;
    host_tr h;
    static float qobs[NQ * OBS], qact[NQ * ACT];
    cac_safety va[NQ], qa[NQ], vb[NQ], qb[NQ];
    char good[128], good2[128], bad[128], dir[128], base[128];
    unsigned char *bytes = NULL, *copy = NULL;
    size_t size = 0, len;
    int i;
    if (!a) return;

    tmp_name(good, sizeof good, "ckpt.cac");
    tmp_name(good2, sizeof good2, "ckpt2.cac");
    tmp_name(bad, sizeof bad, "bad.cac");
    tmp_name(dir, sizeof dir, "dir");
    for (i = 0; i < NQ * OBS; ++i) qobs[i] = uniform_pm1();
    for (i = 0; i < NQ * ACT; ++i) qact[i] = uniform_pm1();

    for (i = 0; i < 30; ++i) {
        make_transition(&h);
        EXPECT_OK(cac_agent_observe(a, &h.t));
    }
    EXPECT_OK(cac_agent_update(a, 5));

    EXPECT_ERR(CAC_ERR_NULL_ARG, "agent", cac_agent_save(NULL, good));
    EXPECT_ERR(CAC_ERR_NULL_ARG, "path", cac_agent_save(a, NULL));
    EXPECT_OK(cac_agent_save(a, good));

    /* round trip: bit-identical answers */
    b = AGENT_SENTINEL;
    EXPECT_ERR(CAC_ERR_NULL_ARG, "path", cac_agent_load(NULL, &b));
    CHECK(b == AGENT_SENTINEL);
    EXPECT_ERR(CAC_ERR_NULL_ARG, "out", cac_agent_load(good, NULL));
    b = NULL;
    EXPECT_OK(cac_agent_load(good, &b));
    CHECK(b != NULL && b != AGENT_SENTINEL);
    if (!b || b == AGENT_SENTINEL) goto done;
    query_all(a, qobs, qact, va, qa);
    query_all(b, qobs, qact, vb, qb);
    CHECK(all_same(va, vb));
    CHECK(all_same(qa, qb));
    {
        size_t od = 0, ad = 0;
        int sa = 0, sb = 0;
        float xa[ACT], xb[ACT];
        cac_train_stats ta, tb;
        EXPECT_OK(cac_agent_dims(b, &od, &ad));
        CHECK(od == OBS && ad == ACT);
        EXPECT_OK(cac_agent_get_stage(a, &sa));
        EXPECT_OK(cac_agent_get_stage(b, &sb));
        CHECK(sa == sb);
        for (i = 0; i < NQ; ++i) {
            EXPECT_OK(cac_agent_act(a, qobs + i * OBS, OBS, 1, xa, ACT));
            EXPECT_OK(cac_agent_act(b, qobs + i * OBS, OBS, 1, xb, ACT));
            CHECK(memcmp(xa, xb, sizeof xa) == 0);
        }
        EXPECT_OK(cac_agent_stats(a, &ta));
        EXPECT_OK(cac_agent_stats(b, &tb));
        CHECK(ta.env_steps == tb.env_steps && ta.gradient_steps == tb.gradient_steps &&
              ta.episodes == tb.episodes && ta.alpha == tb.alpha);
        CHECK(ta.gradient_steps == 5);
        /* saving the loaded agent gives the same file */
        EXPECT_OK(cac_agent_save(b, good2));
        CHECK(same_file_bytes(good, good2));
        /* training resumes bit-exactly (stochastic act and gradient steps) */
        EXPECT_OK(cac_agent_act(a, qobs, OBS, 0, xa, ACT));
        EXPECT_OK(cac_agent_act(b, qobs, OBS, 0, xb, ACT));
        CHECK(memcmp(xa, xb, sizeof xa) == 0);
        EXPECT_OK(cac_agent_update(a, 3));
        EXPECT_OK(cac_agent_update(b, 3));
        query_all(a, qobs, qact, va, qa);
        query_all(b, qobs, qact, vb, qb);
        CHECK(all_same(va, vb));
        CHECK(all_same(qa, qb));
        /* stage 2 survives a round trip */
        EXPECT_OK(cac_agent_set_stage(a, 2));
        EXPECT_OK(cac_agent_save(a, good2));
        cac_agent_destroy(b);
        b = NULL;
        EXPECT_OK(cac_agent_load(good2, &b));
        if (b) {
            EXPECT_OK(cac_agent_get_stage(b, &sb));
            CHECK(sb == 2);
            cac_agent_destroy(b);
            b = NULL;
        }
    }

    /* saving over an existing good checkpoint leaves no temporary file behind */
    EXPECT_OK(cac_agent_save(a, good));
    EXPECT_OK(cac_agent_save(a, good));
    snprintf(base, sizeof base, "%s", good);
    CHECK(count_entries_with_prefix(base, base) == 0);
    b = NULL;
    EXPECT_OK(cac_agent_load(good, &b));
    cac_agent_destroy(b);
    b = NULL;

    /* unwritable paths */
    EXPECT_ERR(CAC_ERR_IO, "path", cac_agent_save(a, "/nonexistent/dir/x.cac"));
    CHECK(mkdir(dir, 0755) == 0);
    EXPECT_ERR(CAC_ERR_IO, "path", cac_agent_save(a, dir)); /* rename onto a directory */
    CHECK(count_entries_with_prefix(dir, dir) == 0);        /* its temporary file is gone */
    EXPECT_ERR(CAC_ERR_IO, "path", cac_agent_save(a, ""));

    /* missing file, directory */
    EXPECT_LOAD_FAILS("/nonexistent/dir/x.cac", CAC_ERR_IO, "missing");
    {
        char missing[128];
        tmp_name(missing, sizeof missing, "does_not_exist.cac");
        EXPECT_LOAD_FAILS(missing, CAC_ERR_IO, "missing in cwd");
    }
    EXPECT_LOAD_FAILS(dir, CAC_ERR_IO, "directory");
    EXPECT_LOAD_FAILS("", CAC_ERR_IO, "empty path");

    bytes = read_bytes(good, &size);
    CHECK(bytes != NULL && size > 64);
    if (!bytes || size <= 64) goto done;
    copy = (unsigned char *)malloc(size + 16);
    if (!copy) goto done;

    /* truncations */
    {
        int ok_all = 1;
        size_t lens[4];
        for (len = 0; len <= 400 && len < size; ++len) {
            cac_agent *out = AGENT_SENTINEL;
            cac_status s;
            if (!write_bytes(bad, bytes, len)) {
                ok_all = 0;
                break;
            }
            s = cac_agent_load(bad, &out);
            if (s != CAC_ERR_FORMAT || out != AGENT_SENTINEL) {
                printf("FAIL truncated to %lu bytes: status %d (%s), *out %s\n", (unsigned long)len,
                       (int)s, cac_last_error(), out == AGENT_SENTINEL ? "unchanged" : "CHANGED");
                if (s == CAC_OK && out != AGENT_SENTINEL) cac_agent_destroy(out);
                ok_all = 0;
            }
        }
        CHECK(ok_all);
        lens[0] = size - 1;
        lens[1] = size - 4;
        lens[2] = size / 2;
        lens[3] = size - 5;
        for (i = 0; i < 4; ++i) {
            char what[64];
            snprintf(what, sizeof what, "truncated to %lu of %lu", (unsigned long)lens[i],
                     (unsigned long)size);
            CHECK(write_bytes(bad, bytes, lens[i]));
            EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, what);
        }
        /* trailing garbage */
        memcpy(copy, bytes, size);
        copy[size] = 0;
        CHECK(write_bytes(bad, copy, size + 1));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "one trailing byte");
    }

    /* one flipped byte (checksum not repaired) */
    {
        size_t positions[16];
        int np = 0, k;
        unsigned char masks[3] = {0x01, 0x80, 0xFF};
        positions[np++] = 0;
        positions[np++] = 7;
        positions[np++] = 8;  /* format version */
        positions[np++] = 12; /* kind */
        positions[np++] = 16; /* payload size */
        positions[np++] = 23;
        positions[np++] = 24; /* payload start */
        positions[np++] = 40;
        positions[np++] = size / 3;
        positions[np++] = size / 2;
        positions[np++] = size - 5;
        positions[np++] = size - 4; /* checksum */
        positions[np++] = size - 1;
        for (k = 0; k < np; ++k) {
            int m;
            for (m = 0; m < 3; ++m) {
                char what[64];
                memcpy(copy, bytes, size);
                copy[positions[k]] ^= masks[m];
                snprintf(what, sizeof what, "byte %lu ^ 0x%02x", (unsigned long)positions[k],
                         masks[m]);
                CHECK(write_bytes(bad, copy, size));
                EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, what);
            }
        }
        /* every 61st byte */
        {
            int ok_all = 1;
            size_t p;
            for (p = 0; p < size; p += 61) {
                cac_agent *out = AGENT_SENTINEL;
                cac_status s;
                memcpy(copy, bytes, size);
                copy[p] ^= 0x10;
                if (!write_bytes(bad, copy, size)) {
                    ok_all = 0;
                    break;
                }
                s = cac_agent_load(bad, &out);
                if (s != CAC_ERR_FORMAT || out != AGENT_SENTINEL) {
                    printf("FAIL flipped byte %lu: status %d (%s)\n", (unsigned long)p, (int)s,
                           cac_last_error());
                    if (s == CAC_OK && out != AGENT_SENTINEL) cac_agent_destroy(out);
                    ok_all = 0;
                }
            }
            CHECK(ok_all);
        }
    }

    /* a corrupted payload behind a repaired checksum: never a crash; FORMAT, or a loadable
     * agent that answers queries */
    {
        size_t p;
        int ok_all = 1;
        memcpy(copy, bytes, size);
        fix_crc(copy, size);
        CHECK(memcmp(copy, bytes, size) == 0); /* our CRC agrees with the file's */
        for (p = 0; p + 4 < size; ++p) {
            cac_agent *out = AGENT_SENTINEL;
            cac_status s;
            cac_safety sf;
            if (p > 400 && p % 13 != 0) continue; /* every byte of header, options and more */
            memcpy(copy, bytes, size);
            copy[p] ^= (unsigned char)(p % 2 ? 0x04 : 0x41);
            fix_crc(copy, size);
            if (!write_bytes(bad, copy, size)) {
                ok_all = 0;
                break;
            }
            s = cac_agent_load(bad, &out);
            if (s == CAC_OK && out != AGENT_SENTINEL && out != NULL) {
                cac_status q = cac_query_safety(out, qobs, OBS, NULL, 0, &sf);
                if (q != CAC_OK) {
                    printf("FAIL repaired-CRC flip at %lu loaded but query gave %d\n",
                           (unsigned long)p, (int)q);
                    ok_all = 0;
                }
                cac_agent_destroy(out);
            } else if (s != CAC_ERR_FORMAT || out != AGENT_SENTINEL) {
                printf("FAIL repaired-CRC flip at %lu: status %d (%s)\n", (unsigned long)p, (int)s,
                       cac_last_error());
                ok_all = 0;
            }
        }
        CHECK(ok_all);
        /* header fields behind a valid checksum */
        memcpy(copy, bytes, size);
        copy[8] = 6; /* version 6, newer than this library */
        fix_crc(copy, size);
        CHECK(write_bytes(bad, copy, size));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "format version 6");
        memcpy(copy, bytes, size);
        copy[12] = 9; /* another kind */
        fix_crc(copy, size);
        CHECK(write_bytes(bad, copy, size));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "kind 9");
        memcpy(copy, bytes, size);
        copy[12] = 2; /* a checkpoint's payload under the certificate file's kind */
        fix_crc(copy, size);
        CHECK(write_bytes(bad, copy, size));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "kind 2 with a checkpoint's payload");
        memcpy(copy, bytes, size);
        copy[16] ^= 0x01; /* payload size */
        fix_crc(copy, size);
        CHECK(write_bytes(bad, copy, size));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "payload size off by one");
    }

    /* foreign files */
    {
        const char *text = "This is not a checkpoint, just some text in a file.\n";
        unsigned char zeros[256];
        CHECK(write_bytes(bad, (const unsigned char *)text, strlen(text)));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "text file");
        memset(zeros, 0, sizeof zeros);
        CHECK(write_bytes(bad, zeros, sizeof zeros));
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "zeros");
        CHECK(write_bytes(bad, bytes, 8)); /* magic only */
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "magic only");
        CHECK(write_bytes(bad, bytes, 28)); /* header and a checksum-sized tail */
        EXPECT_LOAD_FAILS(bad, CAC_ERR_FORMAT, "header only");
    }

    /* the good file still loads after all that */
    b = NULL;
    EXPECT_OK(cac_agent_load(good, &b));
    cac_agent_destroy(b);
    b = NULL;

done:
    free(bytes);
    free(copy);
    if (b != AGENT_SENTINEL) cac_agent_destroy(b);
    cac_agent_destroy(a);
    remove(good);
    remove(good2);
    remove(bad);
    rmdir(dir);
    CHECK(count_entries_with_prefix(g_prefix, NULL) == 0);
}

int main(void) {
    snprintf(g_prefix, sizeof g_prefix, "test_checkpoints_%ld_", (long)getpid());
    test_checkpoints();
    printf("%d passed, %d failed\n", g_passed, g_failed);
    return g_failed > 0 ? 1 : 0;
}
