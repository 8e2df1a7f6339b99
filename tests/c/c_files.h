/* Temporary files for the plain C tests: names unique to the process (g_prefix, set by the
 * test's main), whole-file reads and writes, and the CRC-32 of the library's file format, so a
 * test can corrupt a file and repair its checksum. Needs _POSIX_C_SOURCE for dirent.h. */
#ifndef CAC_TESTS_C_FILES_H
#define CAC_TESTS_C_FILES_H

#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char g_prefix[64];

static inline void tmp_name(char *out, size_t cap, const char *what) {
    snprintf(out, cap, "%s%s", g_prefix, what);
}

static inline int write_bytes(const char *path, const unsigned char *data, size_t n) {
    FILE *f = fopen(path, "wb");
    size_t done;
    if (!f) return 0;
    done = n ? fwrite(data, 1, n, f) : 0;
    if (fclose(f) != 0) return 0;
    return done == n;
}

static inline unsigned char *read_bytes(const char *path, size_t *size) {
    FILE *f = fopen(path, "rb");
    unsigned char *buf = NULL;
    size_t cap = 0, n = 0;
    if (!f) return NULL;
    for (;;) {
        size_t got;
        if (n == cap) {
            unsigned char *nb;
            cap = cap ? 2 * cap : 4096;
            nb = (unsigned char *)realloc(buf, cap);
            if (!nb) {
                free(buf);
                fclose(f);
                return NULL;
            }
            buf = nb;
        }
        got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0) break;
    }
    fclose(f);
    *size = n;
    return buf;
}

static inline int same_file_bytes(const char *a, const char *b) {
    size_t na = 0, nb = 0;
    unsigned char *x = read_bytes(a, &na), *y = read_bytes(b, &nb);
    int same = x && y && na == nb && memcmp(x, y, na) == 0;
    free(x);
    free(y);
    return same;
}

/* Number of entries in the current directory whose name starts with `prefix`, except `except`
 * itself (may be NULL). */
static inline int count_entries_with_prefix(const char *prefix, const char *except) {
    DIR *d = opendir(".");
    struct dirent *e;
    int n = 0;
    if (!d) return -1;
    while ((e = readdir(d)) != NULL) {
        if (strncmp(e->d_name, prefix, strlen(prefix)) != 0) continue;
        if (except && strcmp(e->d_name, except) == 0) continue;
        ++n;
    }
    closedir(d);
    return n;
}

static inline uint32_t crc32_of(const unsigned char *data, size_t n) {
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; ++i) {
        c ^= data[i];
        for (k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    return c ^ 0xFFFFFFFFu;
}

/* Rewrites the trailing little-endian CRC-32 of a cac file image. */
static inline void fix_crc(unsigned char *file, size_t n) {
    uint32_t c = crc32_of(file, n - 4);
    file[n - 4] = (unsigned char)(c & 0xFF);
    file[n - 3] = (unsigned char)((c >> 8) & 0xFF);
    file[n - 2] = (unsigned char)((c >> 16) & 0xFF);
    file[n - 1] = (unsigned char)((c >> 24) & 0xFF);
}

#endif
