/*
 * Small utilities shared by every C test program (the harnesses via check.h, the reliability
 * programs via reliability/common.h): checked allocation, string and path helpers, reading a
 * whole file. Header-only; each program uses some of them.
 */
#ifndef KPS_FFI_TESTS_UTIL_H
#define KPS_FFI_TESTS_UTIL_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__)
#define KPS_UTIL_UNUSED __attribute__((unused))
#else
#define KPS_UTIL_UNUSED
#endif

/* malloc that exits (status 3) when out of memory; never returns NULL, also for n = 0. */
static KPS_UTIL_UNUSED void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (!p) {
        fprintf(stderr, "out of memory (%lu bytes)\n", (unsigned long)n);
        exit(3);
    }
    return p;
}

static KPS_UTIL_UNUSED void *xrealloc(void *p, size_t n) {
    void *q = realloc(p, n ? n : 1);
    if (!q) {
        fprintf(stderr, "out of memory (%lu bytes)\n", (unsigned long)n);
        exit(3);
    }
    return q;
}

static KPS_UTIL_UNUSED char *xstrdup(const char *s) {
    size_t n = strlen(s) + 1;
    char *p = (char *)xmalloc(n);
    memcpy(p, s, n);
    return p;
}

/* "a/b" (caller frees). */
static KPS_UTIL_UNUSED char *join_path(const char *a, const char *b) {
    size_t na = strlen(a), nb = strlen(b);
    char *p = (char *)xmalloc(na + nb + 2);
    memcpy(p, a, na);
    p[na] = '/';
    memcpy(p + na + 1, b, nb + 1);
    return p;
}

/* Whole file, NUL-terminated (caller frees); *len (if not NULL) gets the byte count without the
   NUL. NULL when the file cannot be read. */
static KPS_UTIL_UNUSED char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    char *buf;
    long n;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return NULL;
    }
    buf = (char *)xmalloc((size_t)n + 1);
    if (fread(buf, 1, (size_t)n, f) != (size_t)n) {
        fclose(f);
        free(buf);
        return NULL;
    }
    fclose(f);
    buf[n] = '\0';
    if (len) *len = (size_t)n;
    return buf;
}

#endif
