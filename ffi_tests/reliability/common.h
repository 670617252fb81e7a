/*
 * Shared helpers of the reliability harnesses (issue 5): check machinery (as in ffi_tests/test_api.c),
 * timing, a seeded RNG, file and design helpers, and the per-thread-safe bits the fuzzers and the
 * thread tests need. Header-only (static functions); every harness is a single translation unit.
 *
 * Library bugs found while writing these harnesses are checked with KNOWN_BUG(cond, ...): a failure
 * by default; with KPS_STRICT=0 in the environment only a printed finding (as in test_solve.c).
 */
#ifndef KPS_RELIABILITY_COMMON_H
#define KPS_RELIABILITY_COMMON_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include "kps.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../util.h"

#if defined(__GNUC__)
#define REL_UNUSED __attribute__((unused))
#define REL_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define REL_UNUSED
#define REL_PRINTF(a, b)
#endif

/* ------------------------------------------------------------------------------------------ */
/* Check machinery                                                                            */
/* ------------------------------------------------------------------------------------------ */

static REL_UNUSED long g_checks = 0;
static REL_UNUSED long g_failures = 0;
static REL_UNUSED long g_findings = 0;
static REL_UNUSED int g_strict = 1;
static REL_UNUSED const char *g_context = "";

static REL_UNUSED const char *last_message(void) {
    static char buf[4096];
    kps_last_error_message(buf, sizeof buf);
    return buf;
}

static REL_UNUSED void fail_at(const char *file, int line, const char *fmt, ...) REL_PRINTF(3, 4);
static REL_UNUSED void fail_at(const char *file, int line, const char *fmt, ...) {
    va_list ap;
    g_failures++;
    fprintf(stderr, "%s:%d: FAILED [%s]: ", file, line, g_context);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n");
    fflush(stderr);
}

static REL_UNUSED int check_impl(int ok, const char *expr, const char *file, int line) {
    g_checks++;
    if (!ok) {
        fail_at(file, line, "%s", expr);
        fprintf(stderr, "    kps_last_error_message: %s\n", last_message());
    }
    return ok;
}

static REL_UNUSED int check_status_impl(KpsStatus got, KpsStatus want, const char *expr, const char *file, int line) {
    g_checks++;
    if (got == want) return 1;
    fail_at(file, line, "%s returned %s (%d), expected %s (%d)", expr, kps_status_name((int32_t)got), (int)got,
            kps_status_name((int32_t)want), (int)want);
    fprintf(stderr, "    kps_last_error_message: %s\n", last_message());
    return 0;
}

#define CHECK(cond) check_impl((cond) ? 1 : 0, #cond, __FILE__, __LINE__)
#define CHECK_STATUS(expr, want) check_status_impl((expr), (want), #expr, __FILE__, __LINE__)
#define CHECK_OK(expr) CHECK_STATUS(expr, KPS_OK)
/* A check with a printf-style diagnostic printed on failure (an expression: its value is the
   condition). The diagnostic's arguments are evaluated either way. */
static REL_UNUSED int checkf_impl(int ok, const char *expr, const char *file, int line, const char *fmt, ...)
    REL_PRINTF(5, 6);
static REL_UNUSED int checkf_impl(int ok, const char *expr, const char *file, int line, const char *fmt, ...) {
    va_list ap;
    g_checks++;
    if (ok) return 1;
    fail_at(file, line, "%s", expr);
    fprintf(stderr, "    ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n");
    fflush(stderr);
    return 0;
}
#define CHECKF(cond, ...) checkf_impl((cond) ? 1 : 0, #cond, __FILE__, __LINE__, __VA_ARGS__)

#define FINDING(...)                                                                              \
    do {                                                                                          \
        g_findings++;                                                                             \
        fprintf(stderr, "%s:%d: FINDING [%s]: ", __FILE__, __LINE__, g_context);                  \
        fprintf(stderr, __VA_ARGS__);                                                             \
        fprintf(stderr, "\n");                                                                    \
        fflush(stderr);                                                                           \
    } while (0)

/* A contract check for a library bug found while writing these harnesses: a failure by default;
   with KPS_STRICT=0 only a printed finding. */
#define KNOWN_BUG(cond, ...)                                                                      \
    do {                                                                                          \
        if (g_strict) {                                                                           \
            CHECKF(cond, __VA_ARGS__);                                                            \
        } else if (!(cond)) {                                                                     \
            g_findings++;                                                                         \
            fprintf(stderr, "%s:%d: FINDING (LIBRARY BUG) [%s]: %s is false: ", __FILE__, __LINE__, \
                    g_context, #cond);                                                            \
            fprintf(stderr, __VA_ARGS__);                                                         \
            fprintf(stderr, "\n");                                                                \
            fflush(stderr);                                                                       \
        }                                                                                         \
    } while (0)

static REL_UNUSED void init_strict(void) {
    const char *s = getenv("KPS_STRICT");
    g_strict = !(s != NULL && strcmp(s, "0") == 0);
}

/* ------------------------------------------------------------------------------------------ */
/* Utilities                                                                                  */
/* ------------------------------------------------------------------------------------------ */

static REL_UNUSED int write_file(const char *path, const char *data, size_t len) {
    FILE *f = fopen(path, "wb");
    int ok;
    if (!f) return 0;
    ok = fwrite(data, 1, len, f) == len;
    return fclose(f) == 0 && ok;
}

static REL_UNUSED double now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static REL_UNUSED void sleep_seconds(double s) {
    struct timespec ts;
    if (s <= 0) return;
    ts.tv_sec = (time_t)s;
    ts.tv_nsec = (long)((s - (double)ts.tv_sec) * 1e9);
    nanosleep(&ts, NULL);
}

static REL_UNUSED double env_double(const char *name, double dflt) {
    const char *s = getenv(name);
    char *end;
    double v;
    if (!s || !*s) return dflt;
    v = strtod(s, &end);
    return end != s ? v : dflt;
}

static REL_UNUSED long env_long(const char *name, long dflt) {
    const char *s = getenv(name);
    char *end;
    long v;
    if (!s || !*s) return dflt;
    v = strtol(s, &end, 0);
    return end != s ? v : dflt;
}

/* FNV-1a 64 over bytes. */
static REL_UNUSED uint64_t fnv1a(const void *data, size_t n, uint64_t h) {
    const unsigned char *p = (const unsigned char *)data;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}
#define FNV_OFFSET 0xcbf29ce484222325ull

static REL_UNUSED double max_abs_diff(const double *a, const double *b, size_t n) {
    double m = 0.0;
    size_t i;
    for (i = 0; i < n; i++) {
        double d = fabs(a[i] - b[i]);
        if (!(d <= m)) m = d; /* NaN propagates */
    }
    return m;
}

/* Index of the first differing double (n when equal bitwise). */
static REL_UNUSED size_t first_diff(const double *a, const double *b, size_t n) {
    size_t i;
    for (i = 0; i < n; i++)
        if (memcmp(&a[i], &b[i], sizeof(double)) != 0) return i;
    return n;
}

/* ------------------------------------------------------------------------------------------ */
/* Seeded RNG (splitmix64 seeding, xoshiro256**)                                              */
/* ------------------------------------------------------------------------------------------ */

typedef struct {
    uint64_t s[4];
} rng_t;

static REL_UNUSED uint64_t splitmix64(uint64_t *x) {
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static REL_UNUSED void rng_seed(rng_t *r, uint64_t seed, uint64_t stream) {
    uint64_t x = seed ^ (stream * 0xd1342543de82ef95ull + 0x632be59bd9b4e019ull);
    int i;
    for (i = 0; i < 4; i++) r->s[i] = splitmix64(&x);
}

static REL_UNUSED uint64_t rotl64(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static REL_UNUSED uint64_t rng_next(rng_t *r) {
    uint64_t *s = r->s;
    uint64_t result = rotl64(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl64(s[3], 45);
    return result;
}

/* Uniform in [0, n) (n > 0). */
static REL_UNUSED size_t rng_below(rng_t *r, size_t n) { return n ? (size_t)(rng_next(r) % (uint64_t)n) : 0; }
static REL_UNUSED double rng_unit(rng_t *r) { return (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0); }
static REL_UNUSED int rng_chance(rng_t *r, double p) { return rng_unit(r) < p; }
/* log-uniform in [lo, hi] (0 < lo < hi). */
static REL_UNUSED double rng_log(rng_t *r, double lo, double hi) { return lo * pow(hi / lo, rng_unit(r)); }

/* ------------------------------------------------------------------------------------------ */
/* The status codes                                                                           */
/* ------------------------------------------------------------------------------------------ */

#define N_STATUS 13
#define ST(s) (1u << (unsigned)(s))

static REL_UNUSED int status_in(KpsStatus st, unsigned set) { return (int)st >= 0 && (int)st < N_STATUS && (set & ST(st)); }

/* "A|B|C" for a set of statuses. */
static REL_UNUSED const char *status_set_name(unsigned set) {
    static char buf[512];
    int i;
    buf[0] = '\0';
    for (i = 0; i < N_STATUS; i++) {
        if (set & ST(i)) {
            if (buf[0]) strcat(buf, "|");
            strcat(buf, kps_status_name(i) + 4); /* without "KPS_" */
        }
    }
    return buf;
}

/* ------------------------------------------------------------------------------------------ */
/* Designs and scenes                                                                         */
/* ------------------------------------------------------------------------------------------ */

static REL_UNUSED const char *g_root = ".";

static REL_UNUSED char *design_path(const char *name) {
    char *rel = join_path("designs", name);
    char *path = join_path(g_root, rel);
    free(rel);
    return path;
}

static REL_UNUSED KpsDesign *load_design(const char *name) {
    char *path = design_path(name);
    KpsDesign *d = NULL;
    if (!CHECK_OK(kps_design_from_file(path, &d))) d = NULL;
    free(path);
    return d;
}

static REL_UNUSED KpsScene *new_scene(const char *name) {
    KpsDesign *d = load_design(name);
    KpsScene *s = NULL;
    if (!d) return NULL;
    if (!CHECK_OK(kps_scene_new(d, &s))) s = NULL;
    CHECK_OK(kps_design_free(d));
    return s;
}

/* Canonical JSON of a design (malloc'd) or NULL; no checks counted. */
static REL_UNUSED char *design_json_quiet(const KpsDesign *d) {
    size_t len = 0;
    char *buf;
    if (kps_design_to_json(d, NULL, 0, &len) != KPS_OK || len == 0) return NULL;
    buf = (char *)xmalloc(len);
    if (kps_design_to_json(d, buf, len, &len) != KPS_OK) {
        free(buf);
        return NULL;
    }
    return buf;
}

static REL_UNUSED char *scene_design_json(const KpsScene *s) {
    KpsDesign *d = NULL;
    char *j;
    if (kps_scene_get_design(s, &d) != KPS_OK) return NULL;
    j = design_json_quiet(d);
    kps_design_free(d);
    return j;
}

/* Current positions (3·vertices doubles, malloc'd) or NULL (no checks counted). */
static REL_UNUSED double *positions_quiet(const KpsScene *s, size_t *V_out) {
    KpsSceneInfo info;
    double *xyz;
    if (kps_scene_info(s, &info) != KPS_OK) return NULL;
    xyz = (double *)xmalloc((3 * info.vertices + 1) * sizeof(double));
    if (kps_scene_positions(s, xyz, 3 * info.vertices) != KPS_OK) {
        free(xyz);
        return NULL;
    }
    if (V_out) *V_out = info.vertices;
    return xyz;
}

static REL_UNUSED double *layout_quiet(const KpsScene *s, size_t *V_out) {
    KpsSceneInfo info;
    double *xy;
    if (kps_scene_info(s, &info) != KPS_OK) return NULL;
    xy = (double *)xmalloc((2 * info.vertices + 1) * sizeof(double));
    if (kps_scene_layout_positions(s, xy, 2 * info.vertices) != KPS_OK) {
        free(xy);
        return NULL;
    }
    if (V_out) *V_out = info.vertices;
    return xy;
}

static REL_UNUSED int info_equal(const KpsSceneInfo *a, const KpsSceneInfo *b) {
    return a->vertices == b->vertices && a->triangles == b->triangles && a->rods == b->rods &&
           a->rod_vertices == b->rod_vertices && a->junctions == b->junctions && a->dofs == b->dofs &&
           a->parameters == b->parameters;
}

static REL_UNUSED uint64_t positions_hash(const double *xyz, size_t n) { return fnv1a(xyz, n * sizeof(double), FNV_OFFSET); }

static REL_UNUSED void sentinel_report(KpsSolveReport *r) { memset(r, 0x5A, sizeof *r); }

static REL_UNUSED int report_untouched(const KpsSolveReport *r) {
    KpsSolveReport s;
    sentinel_report(&s);
    return memcmp(&s, r, sizeof s) == 0;
}

/* Two reports agree in everything but the wall time. */
static REL_UNUSED int reports_match(const KpsSolveReport *a, const KpsSolveReport *b) {
    return a->iterations == b->iterations && memcmp(&a->residual, &b->residual, sizeof(double)) == 0 &&
           memcmp(&a->energy, &b->energy, sizeof(double)) == 0 &&
           (memcmp(&a->min_eigenvalue, &b->min_eigenvalue, sizeof(double)) == 0 ||
            (isnan(a->min_eigenvalue) && isnan(b->min_eigenvalue))) &&
           a->stable == b->stable && a->status == b->status;
}

static REL_UNUSED void print_report(const char *label, const KpsSolveReport *r) {
    printf("    %-44s %s: %u iterations, residual %.3e, energy %.12g, %.3f s, %s\n", label,
           kps_status_name((int32_t)r->status), (unsigned)r->iterations, r->residual, r->energy, r->seconds,
           r->stable ? "stable" : "not stable");
    fflush(stdout);
}

/* The last error message starts with "<fn>: " and says something after it. */
static REL_UNUSED int message_names_call(const char *fn) {
    const char *m = last_message();
    size_t n = strlen(fn);
    return strncmp(m, fn, n) == 0 && m[n] == ':' && m[n + 1] == ' ' && strlen(m) > n + 3;
}

#endif /* KPS_RELIABILITY_COMMON_H */
