/*
 * C-ABI test harness for the kps solver, forward edits and mesh export (libkps.so, include/kps.h).
 *
 * Usage: test_solve <repo-root>
 *
 * Exercises, through the public C API only: kps_solve_options_default and option validation,
 * kps_scene_solve (cold solve, idempotent re-solve, determinism, cancellation through the progress
 * callback, iteration limit), kps_scene_step, kps_scene_set_design (warm same-topology edit,
 * topology-changing rebuild, invalid handles), kps_scene_write_obj / kps_scene_write_ply (parsed
 * back and compared with the scene), the pinned-pinned elastica against the classical solution,
 * and NULL / garbage arguments of the new calls.
 *
 * Build (C11):
 *   gcc -std=c11 -Wall -Wextra -Werror -I include ffi_tests/test_solve.c -L target/release -lkps \
 *       -Wl,-rpath,$PWD/target/release -o build/test_solve
 * It also compiles as C++17 (g++ -x c++ -std=c++17 ...). tests/ffi_harness.rs builds and runs both.
 *
 * Exit status: 0 when every check passed, 1 otherwise (2 on a usage error).
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include "kps.h"

#include <ctype.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* ------------------------------------------------------------------------------------------ */
/* Check machinery (as in test_api.c)                                                         */
/* ------------------------------------------------------------------------------------------ */

static int g_checks = 0;
static int g_failures = 0;
static int g_findings = 0;
static KpsStatus g_status = KPS_OK; /* status of the most recent call made through a macro */
static const char *g_context = "";  /* what is being tested */

static const char *last_message(void) {
    static char buf[4096];
    kps_last_error_message(buf, sizeof buf);
    return buf;
}

static void report_failure(const char *file, int line, const char *what) {
    g_failures++;
    fprintf(stderr, "%s:%d: FAILED [%s]: %s\n    status of the last checked call: %s (%d)\n"
            "    kps_last_error_message (from the most recent failing call): %s\n", file,
            line, g_context, what, kps_status_name((int32_t)g_status), (int)g_status, last_message());
}

static int check_impl(int ok, const char *expr, const char *file, int line) {
    g_checks++;
    if (!ok) report_failure(file, line, expr);
    return ok;
}

static int check_status_impl(KpsStatus got, KpsStatus want, const char *expr, const char *file, int line) {
    char what[1024];
    g_checks++;
    g_status = got;
    if (got == want) return 1;
    snprintf(what, sizeof what, "%s returned %s (%d), expected %s (%d)", expr, kps_status_name((int32_t)got),
             (int)got, kps_status_name((int32_t)want), (int)want);
    report_failure(file, line, what);
    return 0;
}

/* The last error message contains `fragment` (ASCII case-insensitive). */
static int check_msg_impl(const char *fragment, const char *file, int line) {
    char what[1024];
    const char *msg = last_message();
    size_t n = strlen(fragment), i, j;
    g_checks++;
    for (i = 0; msg[i]; i++) {
        for (j = 0; j < n && msg[i + j]; j++)
            if (tolower((unsigned char)msg[i + j]) != tolower((unsigned char)fragment[j])) break;
        if (j == n) return 1;
    }
    snprintf(what, sizeof what, "last error message does not contain \"%s\"", fragment);
    report_failure(file, line, what);
    return 0;
}

#define CHECK(cond) check_impl((cond) ? 1 : 0, #cond, __FILE__, __LINE__)
#define CHECK_STATUS(expr, want) check_status_impl((expr), (want), #expr, __FILE__, __LINE__)
#define CHECK_OK(expr) CHECK_STATUS(expr, KPS_OK)
#define CHECK_MSG(fragment) check_msg_impl((fragment), __FILE__, __LINE__)

/* A deviation worth reporting that the header does not strictly promise: printed, not failed. */
#define FINDING(...)                                                                              \
    do {                                                                                          \
        g_findings++;                                                                             \
        fprintf(stderr, "%s:%d: FINDING [%s]: ", __FILE__, __LINE__, g_context);                  \
        fprintf(stderr, __VA_ARGS__);                                                             \
        fprintf(stderr, "\n");                                                                    \
    } while (0)

#define SENTINEL_U32 ((uint32_t)0xA5A5A5A5u)
#define SENTINEL_DESIGN ((KpsDesign *)(uintptr_t)0xDEAD0000u)

/* ------------------------------------------------------------------------------------------ */
/* Utilities                                                                                  */
/* ------------------------------------------------------------------------------------------ */

static void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (!p) {
        fprintf(stderr, "out of memory\n");
        exit(3);
    }
    return p;
}

static char *join_path(const char *a, const char *b) {
    size_t na = strlen(a), nb = strlen(b);
    char *p = (char *)xmalloc(na + nb + 2);
    memcpy(p, a, na);
    p[na] = '/';
    memcpy(p + na + 1, b, nb + 1);
    return p;
}

/* Whole file, NUL-terminated. NULL on error. */
static char *read_file(const char *path, size_t *len) {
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

static double now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static const char *g_root = ".";

static KpsDesign *load_design(const char *name) {
    char *rel = join_path("designs", name);
    char *path = join_path(g_root, rel);
    KpsDesign *d = NULL;
    if (!CHECK_OK(kps_design_from_file(path, &d))) d = NULL;
    free(path);
    free(rel);
    return d;
}

static KpsScene *new_scene(const char *name) {
    KpsDesign *d = load_design(name);
    KpsScene *s = NULL;
    if (!d) return NULL;
    if (!CHECK_OK(kps_scene_new(d, &s))) s = NULL;
    CHECK_OK(kps_design_free(d));
    return s;
}

static int scene_info(const KpsScene *s, KpsSceneInfo *info) {
    memset(info, 0, sizeof *info);
    return CHECK_OK(kps_scene_info(s, info));
}

static int info_equal(const KpsSceneInfo *a, const KpsSceneInfo *b) {
    return a->vertices == b->vertices && a->triangles == b->triangles && a->rods == b->rods &&
           a->rod_vertices == b->rod_vertices && a->junctions == b->junctions && a->dofs == b->dofs &&
           a->parameters == b->parameters;
}

static void print_info(const char *label, const KpsSceneInfo *i) {
    printf("    %s: vertices %lu, triangles %lu, rods %lu, rod vertices %lu, junctions %lu, dofs %lu, "
           "parameters %lu\n",
           label, (unsigned long)i->vertices, (unsigned long)i->triangles, (unsigned long)i->rods,
           (unsigned long)i->rod_vertices, (unsigned long)i->junctions, (unsigned long)i->dofs,
           (unsigned long)i->parameters);
}

/* Current positions (3·vertices doubles, malloc'd) or NULL. */
static double *positions(const KpsScene *s, size_t *V_out) {
    KpsSceneInfo info;
    double *xyz;
    if (!scene_info(s, &info)) return NULL;
    xyz = (double *)xmalloc(3 * info.vertices * sizeof(double));
    if (!CHECK_OK(kps_scene_positions(s, xyz, 3 * info.vertices))) {
        free(xyz);
        return NULL;
    }
    if (V_out) *V_out = info.vertices;
    return xyz;
}

static double *layout(const KpsScene *s, size_t *V_out) {
    KpsSceneInfo info;
    double *xy;
    if (!scene_info(s, &info)) return NULL;
    xy = (double *)xmalloc(2 * info.vertices * sizeof(double));
    if (!CHECK_OK(kps_scene_layout_positions(s, xy, 2 * info.vertices))) {
        free(xy);
        return NULL;
    }
    if (V_out) *V_out = info.vertices;
    return xy;
}

static int all_finite(const double *a, size_t n) {
    size_t i;
    for (i = 0; i < n; i++)
        if (!isfinite(a[i])) return 0;
    return 1;
}

static double max_abs_diff(const double *a, const double *b, size_t n) {
    double m = 0.0;
    size_t i;
    for (i = 0; i < n; i++) {
        double d = fabs(a[i] - b[i]);
        if (!(d <= m)) m = d; /* NaN propagates */
    }
    return m;
}

static double max_abs(const double *a, size_t n) {
    double m = 0.0;
    size_t i;
    for (i = 0; i < n; i++)
        if (fabs(a[i]) > m) m = fabs(a[i]);
    return m;
}

static double max_abs_z(const double *xyz, size_t V) {
    double m = 0.0;
    size_t i;
    for (i = 0; i < V; i++)
        if (fabs(xyz[3 * i + 2]) > m) m = fabs(xyz[3 * i + 2]);
    return m;
}

/* Positions equal the flat layout at z = 0, exactly. */
static int is_flat_layout(const double *xyz, const double *xy, size_t V) {
    size_t i;
    for (i = 0; i < V; i++)
        if (xyz[3 * i] != xy[2 * i] || xyz[3 * i + 1] != xy[2 * i + 1] || xyz[3 * i + 2] != 0.0) return 0;
    return 1;
}

static void sentinel_report(KpsSolveReport *r) { memset(r, 0x5A, sizeof *r); }

static int report_untouched(const KpsSolveReport *r) {
    KpsSolveReport s;
    sentinel_report(&s);
    return memcmp(&s, r, sizeof s) == 0;
}

static void print_report(const char *label, const KpsSolveReport *r) {
    printf("    %-36s %s: %u iterations, residual %.3e, energy %.9g N*mm, min eigenvalue %.3e, %.3f s, %s\n", label,
           kps_status_name((int32_t)r->status), (unsigned)r->iterations, r->residual, r->energy, r->min_eigenvalue,
           r->seconds, r->stable ? "stable" : "not stable");
    fflush(stdout);
}

/* Sanity of any written report. */
static void check_report_sane(const KpsSolveReport *r, KpsStatus returned) {
    CHECK(r->status == returned);
    CHECK(isfinite(r->residual) && r->residual >= 0.0);
    CHECK(isfinite(r->energy));
    CHECK(isfinite(r->seconds) && r->seconds >= 0.0 && r->seconds < 600.0);
    CHECK(isnan(r->min_eigenvalue) || isfinite(r->min_eigenvalue));
    /* "its sign agrees with the Cholesky inertia test behind `stable`" */
    if (r->stable && !isnan(r->min_eigenvalue)) CHECK(r->min_eigenvalue > 0.0);
    if (returned == KPS_OK) CHECK(r->stable);
}

/* ------------------------------------------------------------------------------------------ */
/* Options                                                                                    */
/* ------------------------------------------------------------------------------------------ */

static void test_options(void) {
    KpsSolveOptions o;
    KpsSolveReport r;
    KpsScene *s;
    double *before, *after;
    size_t V = 0, k;
    g_context = "options";
    memset(&o, 0x5A, sizeof o);
    if (CHECK_OK(kps_solve_options_default(&o))) {
        CHECK(isfinite(o.tolerance) && o.tolerance > 0.0);
        CHECK(o.max_iterations > 0);
        CHECK(o.progress == NULL);
        CHECK(o.user_data == NULL);
        /* kps.h: "Default options (tolerance 1e-9, 500 iterations, no callback)." */
        CHECK(o.tolerance == 1e-9);
        CHECK(o.max_iterations == 500);
        printf("    defaults: tolerance %g, max_iterations %u\n", o.tolerance, (unsigned)o.max_iterations);
    }
    CHECK_STATUS(kps_solve_options_default(NULL), KPS_ERROR_NULL_ARGUMENT);

    s = new_scene("disk-cross.json");
    if (!s) return;
    before = positions(s, &V);
    if (before) {
        static const double bad_tol[] = {0.0, -1e-9, -0.0, 1.0 / 0.0, -1.0 / 0.0};
        for (k = 0; k < sizeof bad_tol / sizeof bad_tol[0] + 2; k++) {
            CHECK_OK(kps_solve_options_default(&o));
            if (k < sizeof bad_tol / sizeof bad_tol[0])
                o.tolerance = bad_tol[k];
            else if (k == sizeof bad_tol / sizeof bad_tol[0])
                o.tolerance = NAN;
            else
                o.max_iterations = 0;
            sentinel_report(&r);
            CHECK_STATUS(kps_scene_solve(s, &o, &r), KPS_ERROR_INVALID_ARGUMENT);
            CHECK_MSG(o.max_iterations == 0 ? "max_iterations" : "tolerance");
            CHECK(report_untouched(&r)); /* the solver did not run */
            after = positions(s, NULL);
            CHECK(after && memcmp(before, after, 3 * V * sizeof(double)) == 0);
            free(after);
        }
        /* invalid options with a NULL report are rejected the same way */
        CHECK_OK(kps_solve_options_default(&o));
        o.tolerance = NAN;
        CHECK_STATUS(kps_scene_solve(s, &o, NULL), KPS_ERROR_INVALID_ARGUMENT);
        after = positions(s, NULL);
        CHECK(after && memcmp(before, after, 3 * V * sizeof(double)) == 0);
        free(after);
    }
    free(before);
    CHECK_OK(kps_scene_free(s));
}

/* ------------------------------------------------------------------------------------------ */
/* Cold solve, re-solve, determinism                                                          */
/* ------------------------------------------------------------------------------------------ */

struct solved {
    KpsScene *scene;
    double *xyz;
    size_t V;
    KpsSolveReport report;
};

/* Solve a fresh disk-cross scene with NULL options; checks the outcome. */
static int cold_solve_disk_cross(struct solved *out, const char *label) {
    KpsSolveReport r;
    KpsSolveOptions def;
    double *xy;
    KpsStatus st;
    size_t V = 0, i;
    memset(out, 0, sizeof *out);
    out->scene = new_scene("disk-cross.json");
    if (!out->scene) return 0;
    xy = layout(out->scene, &V);
    CHECK_OK(kps_solve_options_default(&def));
    sentinel_report(&r);
    st = kps_scene_solve(out->scene, NULL, &r);
    CHECK_STATUS(st, KPS_OK);
    CHECK(!report_untouched(&r));
    print_report(label, &r);
    check_report_sane(&r, st);
    CHECK(r.status == KPS_OK);
    CHECK(r.stable);
    CHECK(r.residual <= def.tolerance);
    CHECK(r.iterations > 0);
    out->report = r;
    out->xyz = positions(out->scene, &out->V);
    if (CHECK(out->xyz != NULL) && xy) {
        size_t nonzero = 0;
        CHECK(all_finite(out->xyz, 3 * V));
        for (i = 0; i < V; i++) nonzero += out->xyz[3 * i + 2] != 0.0;
        CHECK(nonzero > 0); /* it deployed out of the plane */
        CHECK(!is_flat_layout(out->xyz, xy, V));
        printf("    max |z| %.6f mm, %lu of %lu vertices off z = 0\n", max_abs_z(out->xyz, V),
               (unsigned long)nonzero, (unsigned long)V);
    }
    free(xy);
    return out->xyz != NULL;
}
