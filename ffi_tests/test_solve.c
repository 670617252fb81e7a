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
 * Contract checks added for library bugs found while writing this harness (all fixed) count as
 * failures; KPS_STRICT=0 in the environment turns them into printed findings while debugging.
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

#include "check.h"

static int g_findings = 0;

/* A deviation worth reporting that the header does not strictly promise: printed, not failed. */
#define FINDING(...)                                                                              \
    do {                                                                                          \
        g_findings++;                                                                             \
        fprintf(stderr, "%s:%d: FINDING [%s]: ", __FILE__, __LINE__, g_context);                  \
        fprintf(stderr, __VA_ARGS__);                                                             \
        fprintf(stderr, "\n");                                                                    \
    } while (0)

/* A library contract check added for a bug found while writing this harness: a failure by default;
   with KPS_STRICT=0 it is only printed as a finding. */
static int g_strict = 0;
#define KNOWN_BUG(cond, ...)                                                                      \
    do {                                                                                          \
        if (g_strict) {                                                                           \
            if (!CHECK(cond)) {                                                                   \
                fprintf(stderr, "    ");                                                          \
                fprintf(stderr, __VA_ARGS__);                                                     \
                fprintf(stderr, "\n");                                                            \
            }                                                                                     \
        } else if (!(cond)) {                                                                     \
            g_findings++;                                                                         \
            fprintf(stderr, "%s:%d: FINDING (LIBRARY BUG) [%s]: %s is false: ", __FILE__, __LINE__, \
                    g_context, #cond);                                                            \
            fprintf(stderr, __VA_ARGS__);                                                         \
            fprintf(stderr, "\n");                                                                \
        }                                                                                         \
    } while (0)

#define SENTINEL_U32 ((uint32_t)0xA5A5A5A5u)
#define SENTINEL_DESIGN ((KpsDesign *)(uintptr_t)0xDEAD0000u)

/* ------------------------------------------------------------------------------------------ */
/* Utilities                                                                                  */
/* ------------------------------------------------------------------------------------------ */

static double now_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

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

static double max_abs_y(const double *xyz, size_t V) {
    double m = 0.0;
    size_t i;
    for (i = 0; i < V; i++)
        if (fabs(xyz[3 * i + 1]) > m) m = fabs(xyz[3 * i + 1]);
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

/* Sanity of any written report (of kps_scene_solve unless is_step). */
static void check_report_sane_impl(const KpsSolveReport *r, KpsStatus returned, int is_step) {
    CHECK(r->status == returned);
    CHECK(isfinite(r->residual) && r->residual >= 0.0);
    CHECK(isfinite(r->energy));
    CHECK(isfinite(r->seconds) && r->seconds >= 0.0 && r->seconds < 600.0);
    CHECK(isnan(r->min_eigenvalue) || isfinite(r->min_eigenvalue));
    /* "its sign agrees with the Cholesky inertia test behind `stable`" */
    if (r->stable && !isnan(r->min_eigenvalue)) CHECK(r->min_eigenvalue > 0.0);
    if (returned == KPS_OK && !is_step) CHECK(r->stable);
}
#define check_report_sane(r, returned) check_report_sane_impl((r), (returned), 0)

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
        static const double bad_tol[] = {0.0, -1e-9, -0.0, INFINITY, -INFINITY};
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
        {
            double mean = 0.0;
            for (i = 0; i < V; i++) mean += out->xyz[3 * i + 2] / (double)V;
            printf("    max |z| %.6f mm, mean z %.6f mm, %lu of %lu vertices off z = 0\n", max_abs_z(out->xyz, V), mean,
                   (unsigned long)nonzero, (unsigned long)V);
        }
    }
    free(xy);
    return out->xyz != NULL;
}

static void test_cold_solve(struct solved *a, struct solved *b) {
    KpsSolveReport r;
    double *again;
    g_context = "disk-cross cold solve";
    if (!cold_solve_disk_cross(a, "disk-cross cold solve (scene A)")) return;

    /* a second solve from the equilibrium: nothing to do */
    g_context = "disk-cross re-solve";
    sentinel_report(&r);
    CHECK_OK(kps_scene_solve(a->scene, NULL, &r));
    print_report("re-solve from the equilibrium", &r);
    check_report_sane(&r, KPS_OK);
    CHECK(r.iterations == 0);
    CHECK(r.stable);
    again = positions(a->scene, NULL);
    if (!CHECK(again && memcmp(again, a->xyz, 3 * a->V * sizeof(double)) == 0) && again)
        fprintf(stderr, "    max difference %.3e mm\n", max_abs_diff(again, a->xyz, 3 * a->V));
    free(again);

    /* determinism: another fresh scene gives bit-identical positions */
    g_context = "disk-cross determinism";
    if (cold_solve_disk_cross(b, "disk-cross cold solve (scene B)")) {
        CHECK(b->V == a->V);
        if (b->V == a->V && !CHECK(memcmp(a->xyz, b->xyz, 3 * a->V * sizeof(double)) == 0))
            fprintf(stderr, "    max difference between two fresh solves %.3e mm\n",
                    max_abs_diff(a->xyz, b->xyz, 3 * a->V));
        CHECK(a->report.iterations == b->report.iterations);
        CHECK(memcmp(&a->report.energy, &b->report.energy, sizeof(double)) == 0);
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Progress callback: cancel, user_data, BUSY from inside the callback                        */
/* ------------------------------------------------------------------------------------------ */

struct progress_log {
    int calls;
    int cancel_at_call; /* 1-based call number that returns non-zero (0: never) */
    int restarts;       /* calls whose iteration number is not larger than the previous one's */
    uint32_t last_iteration;
    uint32_t iteration[128];
    double residual[128];
    double energy[128];
};

static void *g_expected_user_data = NULL;
static int g_user_data_mismatches = 0;

static int32_t progress_cb(uint32_t iteration, double residual, double energy, void *user_data) {
    struct progress_log *log = (struct progress_log *)g_expected_user_data;
    if (user_data != g_expected_user_data || !log) {
        g_user_data_mismatches++;
        return 1; /* stop: something is badly wrong */
    }
    if (log->calls > 0 && iteration <= log->last_iteration) log->restarts++;
    log->last_iteration = iteration;
    if (log->calls < 128) {
        log->iteration[log->calls] = iteration;
        log->residual[log->calls] = residual;
        log->energy[log->calls] = energy;
    }
    log->calls++;
    return log->cancel_at_call != 0 && log->calls >= log->cancel_at_call ? 1 : 0;
}

/* Calls kps functions from inside the callback. */
struct reentry {
    KpsScene *self;  /* the scene being solved */
    KpsScene *other; /* a different scene */
    KpsStatus self_info, self_positions, self_solve, other_info;
    int calls;
};

static int32_t reentry_cb(uint32_t iteration, double residual, double energy, void *user_data) {
    struct reentry *re = (struct reentry *)user_data;
    KpsSceneInfo info;
    double xyz[3];
    (void)iteration;
    (void)residual;
    (void)energy;
    re->calls++;
    re->self_info = kps_scene_info(re->self, &info);
    re->self_positions = kps_scene_positions(re->self, xyz, 3);
    re->self_solve = kps_scene_solve(re->self, NULL, NULL);
    re->other_info = kps_scene_info(re->other, &info);
    return 1;
}

static void test_cancel(const struct solved *ref) {
    KpsScene *s;
    KpsSolveOptions o;
    KpsSolveReport r;
    struct progress_log log;
    double *xy, *xyz = NULL;
    size_t V = 0;
    int k;
    KpsStatus st;

    g_context = "cancel";
    s = new_scene("disk-cross.json");
    if (!s) return;
    xy = layout(s, &V);
    CHECK_OK(kps_solve_options_default(&o));
    memset(&log, 0, sizeof log);
    log.cancel_at_call = 5;
    o.progress = progress_cb;
    o.user_data = &log;
    g_expected_user_data = &log;
    g_user_data_mismatches = 0;
    sentinel_report(&r);
    st = kps_scene_solve(s, &o, &r);
    CHECK_STATUS(st, KPS_ERROR_CANCELLED);
    CHECK_MSG("cancel");
    print_report("cancelled at the 5th callback", &r);
    if (CHECK(!report_untouched(&r))) {
        check_report_sane(&r, st);
        CHECK(r.status == KPS_ERROR_CANCELLED);
        CHECK(r.iterations == 4);
        CHECK(!r.stable);
    }
    CHECK(g_user_data_mismatches == 0);
    CHECK(log.calls == 5);
    CHECK(log.restarts == 0);
    for (k = 0; k < log.calls && k < 128; k++) {
        if (!CHECK(log.iteration[k] == (uint32_t)k))
            fprintf(stderr, "    callback %d got iteration %u\n", k + 1, (unsigned)log.iteration[k]);
        CHECK(isfinite(log.residual[k]) && log.residual[k] >= 0.0);
        CHECK(isfinite(log.energy[k]));
    }
    /* the report describes the last accepted iterate, which the 5th callback was shown */
    if (log.calls == 5) {
        if (!CHECK(r.residual == log.residual[4] && r.energy == log.energy[4]))
            fprintf(stderr, "    report residual %.17g energy %.17g, 5th callback residual %.17g energy %.17g\n",
                    r.residual, r.energy, log.residual[4], log.energy[4]);
    }
    xyz = positions(s, NULL);
    if (CHECK(xyz != NULL) && xy) {
        CHECK(all_finite(xyz, 3 * V));
        CHECK(!is_flat_layout(xyz, xy, V)); /* four accepted iterates moved it */
    }
    free(xyz);

    /* continue normally from the cancelled state */
    g_context = "solve after cancel";
    memset(&log, 0, sizeof log); /* counting only, never cancels */
    sentinel_report(&r);
    CHECK_OK(st = kps_scene_solve(s, &o, &r));
    print_report("solve resumed after the cancel", &r);
    check_report_sane(&r, st);
    CHECK(r.stable);
    CHECK(r.iterations > 0);
    CHECK(g_user_data_mismatches == 0);
    CHECK(log.calls >= (int)r.iterations); /* called before every iteration */
    printf("    progress callback called %d times for %u iterations\n", log.calls, (unsigned)r.iterations);
    for (k = 0; k < log.calls && k < 128; k++) CHECK(log.iteration[k] == (uint32_t)k);
    xyz = positions(s, NULL);
    if (xyz && ref->xyz && V == ref->V)
        printf("    max difference from the uninterrupted solve: %.3e mm\n", max_abs_diff(xyz, ref->xyz, 3 * V));
    free(xyz);
    g_expected_user_data = NULL;

    /* kps calls on the same scene from inside the callback: KPS_ERROR_BUSY; other scenes work */
    g_context = "callback re-entry";
    {
        KpsScene *other = new_scene("elastica.json");
        KpsScene *fresh = new_scene("disk-cross.json");
        struct reentry re;
        if (other && fresh) {
            double *p0 = positions(fresh, NULL);
            double *p1;
            memset(&re, 0, sizeof re);
            re.self = fresh;
            re.other = other;
            re.self_info = re.self_positions = re.self_solve = re.other_info = KPS_ERROR_PANIC;
            CHECK_OK(kps_solve_options_default(&o));
            o.progress = reentry_cb;
            o.user_data = &re;
            sentinel_report(&r);
            CHECK_STATUS(kps_scene_solve(fresh, &o, &r), KPS_ERROR_CANCELLED);
            CHECK(re.calls == 1);
            CHECK(r.iterations == 0);
            CHECK(r.status == KPS_ERROR_CANCELLED);
            CHECK(re.self_info == KPS_ERROR_BUSY);
            CHECK(re.self_positions == KPS_ERROR_BUSY);
            CHECK(re.self_solve == KPS_ERROR_BUSY);
            CHECK(re.other_info == KPS_OK);
            /* cancelled before the first iteration: nothing moved */
            p1 = positions(fresh, NULL);
            CHECK(p0 && p1 && memcmp(p0, p1, 3 * V * sizeof(double)) == 0);
            free(p0);
            free(p1);
        }
        CHECK_OK(kps_scene_free(other));
        CHECK_OK(kps_scene_free(fresh));
    }
    free(xy);
    CHECK_OK(kps_scene_free(s));
}

/* ------------------------------------------------------------------------------------------ */
/* Iteration limit and single steps                                                           */
/* ------------------------------------------------------------------------------------------ */

static void test_limit_and_step(void) {
    KpsScene *d, *e;
    KpsSolveOptions o;
    KpsSolveReport r;
    KpsStatus st;
    double *pd = NULL, *pe = NULL, *xy = NULL;
    size_t V = 0;

    g_context = "iteration limit";
    d = new_scene("disk-cross.json");
    e = new_scene("disk-cross.json");
    if (!d || !e) goto out;
    xy = layout(d, &V);
    CHECK_OK(kps_solve_options_default(&o));
    o.max_iterations = 2;
    sentinel_report(&r);
    st = kps_scene_solve(d, &o, &r);
    CHECK_STATUS(st, KPS_ERROR_NOT_CONVERGED);
    print_report("max_iterations = 2", &r);
    if (CHECK(!report_untouched(&r))) {
        check_report_sane(&r, st);
        CHECK(r.status == KPS_ERROR_NOT_CONVERGED);
        CHECK(r.iterations == 2);
        CHECK(!r.stable);
        CHECK(r.residual > o.tolerance);
    }
    CHECK(strlen(last_message()) > 0);
    printf("    message: %s\n", last_message());
    pd = positions(d, NULL);
    if (CHECK(pd != NULL)) {
        CHECK(all_finite(pd, 3 * V));
        if (xy) CHECK(!is_flat_layout(pd, xy, V));
    }

    /* kps_scene_step: one iteration, KPS_OK */
    g_context = "step";
    sentinel_report(&r);
    CHECK_OK(st = kps_scene_step(e, &r));
    print_report("first kps_scene_step", &r);
    if (CHECK(!report_untouched(&r))) {
        check_report_sane_impl(&r, st, 1);
        CHECK(r.iterations == 1);
        CHECK(r.status == KPS_OK);
        CHECK(!r.stable); /* not converged after one step from the flat start */
    }
    CHECK_OK(kps_scene_step(e, NULL)); /* NULL report allowed */
    pe = positions(e, NULL);
    if (CHECK(pe != NULL) && pd) {
        CHECK(all_finite(pe, 3 * V));
        /* solve with max_iterations 2 stops at the last accepted iterate: two steps' worth */
        if (memcmp(pd, pe, 3 * V * sizeof(double)) != 0) {
            FINDING("kps_scene_solve(max_iterations = 2) and two kps_scene_step calls on fresh disk-cross scenes "
                    "end at different positions: max difference %.3e mm (max |z| %.6f vs %.6f)",
                    max_abs_diff(pd, pe, 3 * V), max_abs_z(pd, V), max_abs_z(pe, V));
        } else {
            printf("    solve(max_iterations = 2) == two kps_scene_step calls (bit-identical)\n");
        }
    }
    /* a step on a scene whose anchors have offsets (continuation stages): "KPS_OK unless the step failed" */
    g_context = "step (elastica)";
    {
        KpsScene *el = new_scene("elastica.json");
        if (el) {
            KpsStatus est;
            sentinel_report(&r);
            est = kps_scene_step(el, &r);
            CHECK(!report_untouched(&r));
            print_report("kps_scene_step on elastica", &r);
            KNOWN_BUG(est == KPS_OK,
                      "kps_scene_step on a fresh elastica.json scene returned %s (message: %s), expected KPS_OK "
                      "(kps.h: \"KPS_OK unless the step failed\")",
                      kps_status_name((int32_t)est), last_message());
            CHECK(r.status == est);
            CHECK(r.iterations == 1);
            CHECK(isfinite(r.residual) && isfinite(r.energy));
        }
        CHECK_OK(kps_scene_free(el));
    }
out:
    free(pd);
    free(pe);
    free(xy);
    CHECK_OK(kps_scene_free(d));
    CHECK_OK(kps_scene_free(e));
}

/* ------------------------------------------------------------------------------------------ */
/* Forward edits                                                                              */
/* ------------------------------------------------------------------------------------------ */

static char *design_json(const KpsDesign *d) {
    size_t len = 0;
    char *buf;
    if (!CHECK_OK(kps_design_to_json(d, NULL, 0, &len))) return NULL;
    buf = (char *)xmalloc(len);
    if (!CHECK_OK(kps_design_to_json(d, buf, len, &len))) {
        free(buf);
        return NULL;
    }
    return buf;
}

static char *scene_design_json(const KpsScene *s) {
    KpsDesign *d = NULL;
    char *j;
    if (!CHECK_OK(kps_scene_get_design(s, &d))) return NULL;
    j = design_json(d);
    CHECK_OK(kps_design_free(d));
    return j;
}

/* x of control_points[i] in a design's JSON text (NaN when not found). */
static double json_control_point_x(const char *json, size_t i) {
    const char *p = json ? strstr(json, "\"control_points\"") : NULL;
    size_t k = 0;
    int depth = 0;
    if (!p) return NAN;
    p = strchr(p, '[');
    if (!p) return NAN;
    for (; *p; p++) {
        if (*p == '[') {
            depth++;
            if (depth == 2) {
                if (k == i) return strtod(p + 1, NULL);
                k++;
            }
        } else if (*p == ']') {
            depth--;
            if (depth == 0) break;
        }
    }
    return NAN;
}

static void test_edits(struct solved *b) {
    KpsSceneInfo info0, info1;
    KpsDesign *d = NULL;
    KpsSolveReport r;
    double *p = NULL, *pos1 = NULL, *pos2 = NULL, *xy1 = NULL;
    size_t n = 0;
    uint32_t centre = SENTINEL_U32;
    char *j = NULL;
    KpsStatus st;

    g_context = "warm edit";
    if (!b->scene || !b->xyz) return;
    if (!scene_info(b->scene, &info0)) return;
    CHECK_OK(kps_scene_control_point_vertex(b->scene, 16, &centre));
    if (!CHECK_OK(kps_scene_get_design(b->scene, &d))) return;
    CHECK_OK(kps_design_parameter_count(d, &n));
    if (!CHECK(n == 4 * 17)) goto out;
    p = (double *)xmalloc(n * sizeof(double));
    CHECK_OK(kps_design_get_parameters(d, p, n));
    CHECK(p[32] == 0.0 && p[33] == 0.0); /* control point 16: the centre junction at the origin */
    p[32] += 1.0;
    if (!CHECK_OK(kps_design_set_parameters(d, p, n))) goto out;
    if (!CHECK_OK(kps_scene_set_design(b->scene, d))) goto out;
    /* same topology: the mesh is kept */
    if (scene_info(b->scene, &info1) && !CHECK(info_equal(&info0, &info1))) {
        print_info("before", &info0);
        print_info("after", &info1);
    }
    /* the next solve starts warm from the current equilibrium carried along by the first-order
       prediction of the edit: positions move by about the 1 mm edit, never by much more */
    pos1 = positions(b->scene, NULL);
    if (CHECK(pos1 != NULL)) {
        double moved = max_abs_diff(pos1, b->xyz, 3 * b->V);
        if (!CHECK(moved > 0.1 && moved < 3.0))
            fprintf(stderr, "    set_design moved the current positions by up to %.3e mm\n", moved);
    }
    /* the rest layout follows the new parameters */
    xy1 = layout(b->scene, NULL);
    if (xy1 && centre < b->V) {
        if (!CHECK(fabs(xy1[2 * centre] - 1.0) <= 1e-12 && fabs(xy1[2 * centre + 1]) <= 1e-12))
            fprintf(stderr, "    centre vertex %u layout (%.17g, %.17g), expected (1, 0)\n", (unsigned)centre,
                    xy1[2 * centre], xy1[2 * centre + 1]);
    }
    /* the scene's design has the moved point */
    j = scene_design_json(b->scene);
    if (!CHECK(json_control_point_x(j, 16) == 1.0))
        fprintf(stderr, "    control_points[16][0] in kps_scene_get_design JSON: %.17g\n", json_control_point_x(j, 16));
    CHECK(json_control_point_x(j, 0) == 60.0);
    free(j);
    j = NULL;

    sentinel_report(&r);
    CHECK_OK(st = kps_scene_solve(b->scene, NULL, &r));
    print_report("warm re-solve after +1 mm", &r);
    check_report_sane(&r, st);
    CHECK(r.stable);
    CHECK(r.iterations > 0);
    if (!CHECK(r.iterations < b->report.iterations))
        fprintf(stderr, "    warm %u iterations, cold %u\n", (unsigned)r.iterations, (unsigned)b->report.iterations);
    printf("    iterations: cold %u, warm %u\n", (unsigned)b->report.iterations, (unsigned)r.iterations);
    pos2 = positions(b->scene, NULL);
    if (CHECK(pos2 != NULL)) {
        CHECK(all_finite(pos2, 3 * b->V));
        CHECK(memcmp(pos2, b->xyz, 3 * b->V * sizeof(double)) != 0);
        if (centre < b->V)
            printf("    centre vertex moved from (%.6f, %.6f, %.6f) to (%.6f, %.6f, %.6f)\n", b->xyz[3 * centre],
                   b->xyz[3 * centre + 1], b->xyz[3 * centre + 2], pos2[3 * centre], pos2[3 * centre + 1],
                   pos2[3 * centre + 2]);
    }

    /* set_design with a freed, NULL, garbage or foreign design: error, scene unchanged */
    g_context = "set_design with bad handles";
    {
        KpsDesign *freed = NULL;
        char *j_before = scene_design_json(b->scene);
        KpsDesign *bad[3];
        KpsStatus want[3] = {KPS_ERROR_INVALID_HANDLE, KPS_ERROR_INVALID_HANDLE, KPS_ERROR_INVALID_HANDLE};
        size_t k;
        CHECK_OK(kps_design_clone(d, &freed));
        CHECK_OK(kps_design_free(freed));
        bad[0] = freed;
        bad[1] = (KpsDesign *)(uintptr_t)0x1234;
        bad[2] = (KpsDesign *)b->scene; /* a scene is not a design */
        for (k = 0; k < 3; k++) {
            double *now;
            KpsSceneInfo info2;
            CHECK_STATUS(kps_scene_set_design(b->scene, bad[k]), want[k]);
            now = positions(b->scene, NULL);
            CHECK(now && pos2 && memcmp(now, pos2, 3 * b->V * sizeof(double)) == 0);
            free(now);
            if (scene_info(b->scene, &info2)) CHECK(info_equal(&info2, &info0));
        }
        CHECK_MSG("handle");
        CHECK_STATUS(kps_scene_set_design(b->scene, NULL), KPS_ERROR_NULL_ARGUMENT);
        j = scene_design_json(b->scene);
        CHECK(j && j_before && strcmp(j, j_before) == 0);
        free(j);
        j = NULL;
        free(j_before);
        /* still at its equilibrium */
        sentinel_report(&r);
        CHECK_OK(kps_scene_solve(b->scene, NULL, &r));
        CHECK(r.iterations == 0);
    }

    /* topology change: rebuilt like a fresh scene of the new design */
    g_context = "set_design topology change";
    {
        KpsDesign *sq = load_design("square-frame.json");
        KpsScene *fresh = NULL;
        if (sq && CHECK_OK(kps_scene_new(sq, &fresh))) {
            KpsSceneInfo got, want_info;
            if (CHECK_OK(kps_scene_set_design(b->scene, sq)) && scene_info(b->scene, &got) &&
                scene_info(fresh, &want_info)) {
                if (!CHECK(info_equal(&got, &want_info))) {
                    print_info("after set_design", &got);
                    print_info("fresh scene", &want_info);
                }
                if (info_equal(&got, &want_info)) {
                    size_t V = got.vertices, T = got.triangles;
                    double *a = positions(b->scene, NULL), *f = positions(fresh, NULL);
                    double *la = layout(b->scene, NULL), *lf = layout(fresh, NULL);
                    uint32_t *ta = (uint32_t *)xmalloc((3 * T + 1) * sizeof(uint32_t));
                    uint32_t *tf = (uint32_t *)xmalloc((3 * T + 1) * sizeof(uint32_t));
                    char *ja = scene_design_json(b->scene), *jf = design_json(sq);
                    /* a new mesh and a flat start, identical to a fresh scene */
                    CHECK(la && lf && memcmp(la, lf, 2 * V * sizeof(double)) == 0);
                    CHECK(a && f && memcmp(a, f, 3 * V * sizeof(double)) == 0);
                    if (a && la) CHECK(is_flat_layout(a, la, V));
                    CHECK_OK(kps_scene_triangles(b->scene, ta, 3 * T));
                    CHECK_OK(kps_scene_triangles(fresh, tf, 3 * T));
                    CHECK(memcmp(ta, tf, 3 * T * sizeof(uint32_t)) == 0);
                    CHECK(ja && jf && strcmp(ja, jf) == 0);
                    free(a);
                    free(f);
                    free(la);
                    free(lf);
                    free(ta);
                    free(tf);
                    free(ja);
                    free(jf);
                }
                /* ...and iterates exactly like one (a few iterations: its full solve takes ~4 s) */
                {
                    KpsSolveReport ra, rf;
                    KpsSolveOptions o;
                    double *a, *f;
                    size_t V = got.vertices;
                    CHECK_OK(kps_solve_options_default(&o));
                    o.max_iterations = 5;
                    CHECK_STATUS(kps_scene_solve(b->scene, &o, &ra), KPS_ERROR_NOT_CONVERGED);
                    print_report("square-frame after set_design, 5 its", &ra);
                    CHECK_STATUS(kps_scene_solve(fresh, &o, &rf), KPS_ERROR_NOT_CONVERGED);
                    print_report("square-frame fresh scene, 5 its", &rf);
                    CHECK(ra.iterations == 5 && rf.iterations == 5);
                    CHECK(memcmp(&ra.residual, &rf.residual, sizeof(double)) == 0);
                    a = positions(b->scene, NULL);
                    f = positions(fresh, NULL);
                    if (!CHECK(a && f && memcmp(a, f, 3 * V * sizeof(double)) == 0) && a && f)
                        fprintf(stderr, "    max difference %.3e mm\n", max_abs_diff(a, f, 3 * V));
                    free(a);
                    free(f);
                }
            }
        }
        CHECK_OK(kps_scene_free(fresh));
        CHECK_OK(kps_design_free(sq));
    }
out:
    free(p);
    free(pos1);
    free(pos2);
    free(xy1);
    if (d) CHECK_OK(kps_design_free(d));
}

/* ------------------------------------------------------------------------------------------ */
/* OBJ and PLY export                                                                         */
/* ------------------------------------------------------------------------------------------ */

static int starts_with(const char *line, const char *prefix) { return strncmp(line, prefix, strlen(prefix)) == 0; }

/* Next line of a mutable text buffer (NUL-terminates it); NULL at the end. */
static char *next_line(char **cursor) {
    char *s = *cursor, *e;
    if (!s || !*s) return NULL;
    e = strchr(s, '\n');
    if (e) {
        *e = '\0';
        *cursor = e + 1;
    } else {
        *cursor = s + strlen(s);
    }
    if (e && e > s && e[-1] == '\r') e[-1] = '\0';
    return s;
}

/* Parse whitespace-separated doubles; returns how many were read (up to max) and whether the rest is blank. */
static size_t parse_doubles(const char *s, double *out, size_t max, int *rest_blank) {
    size_t k = 0;
    char *end;
    while (k < max) {
        double v = strtod(s, &end);
        if (end == s) break;
        out[k++] = v;
        s = end;
    }
    while (*s == ' ' || *s == '\t') s++;
    if (rest_blank) *rest_blank = *s == '\0';
    return k;
}

static double coord_tol(const double *xyz, size_t V) { return 1e-8 * (max_abs(xyz, 3 * V) > 1.0 ? max_abs(xyz, 3 * V) : 1.0); }

static void check_obj(const KpsScene *s, const char *path, const char *name) {
    KpsSceneInfo info;
    double *xyz;
    uint32_t *tri = NULL;
    char *text, *cur, *line;
    size_t nv = 0, nf = 0, nl = 0, bad_v = 0, bad_f = 0, bad_l = 0, len = 0;
    double maxdiff = 0.0, tol;
    (void)name;
    if (!scene_info(s, &info)) return;
    xyz = positions(s, NULL);
    if (!xyz) return;
    tol = coord_tol(xyz, info.vertices);
    tri = (uint32_t *)xmalloc((3 * info.triangles + 1) * sizeof(uint32_t));
    CHECK_OK(kps_scene_triangles(s, tri, 3 * info.triangles));
    text = read_file(path, &len);
    if (!CHECK(text != NULL)) {
        free(xyz);
        free(tri);
        return;
    }
    CHECK(len > 0 && text[len - 1] == '\n');
    cur = text;
    while ((line = next_line(&cur)) != NULL) {
        double v[4];
        int blank = 0;
        if (starts_with(line, "v ")) {
            size_t k = parse_doubles(line + 2, v, 4, &blank);
            if (k != 3 || !blank || nv >= info.vertices) {
                bad_v++;
            } else {
                size_t c;
                for (c = 0; c < 3; c++) {
                    double d = fabs(v[c] - xyz[3 * nv + c]);
                    if (!(d <= maxdiff)) maxdiff = d;
                }
            }
            nv++;
        } else if (starts_with(line, "f ")) {
            size_t k = parse_doubles(line + 2, v, 4, &blank);
            if (k != 3 || !blank || nf >= info.triangles || v[0] != (double)tri[3 * nf] + 1.0 ||
                v[1] != (double)tri[3 * nf + 1] + 1.0 || v[2] != (double)tri[3 * nf + 2] + 1.0)
                bad_f++;
            nf++;
        } else if (starts_with(line, "l ")) {
            /* rod nl as a polyline: its vertex chain (1-based), a closed rod repeating its first vertex */
            size_t count = 0, k = 0;
            const char *q = line + 2;
            char *end;
            uint32_t *idx = NULL;
            if (nl < info.rods && kps_scene_rod_vertices(s, nl, NULL, 0, &count) == KPS_OK && count > 0) {
                idx = (uint32_t *)xmalloc(count * sizeof(uint32_t));
                if (kps_scene_rod_vertices(s, nl, idx, count, &count) != KPS_OK) count = 0;
            }
            for (;;) {
                unsigned long x = strtoul(q, &end, 10);
                if (end == q) break;
                if (x < 1 || x > info.vertices) bad_l++;
                if (k < count) {
                    if (x != (unsigned long)idx[k] + 1) bad_l++;
                } else if (!(k == count && count > 0 && x == (unsigned long)idx[0] + 1)) {
                    bad_l++;
                }
                k++;
                q = end;
            }
            if (k < count || k < 2) bad_l++;
            free(idx);
            nl++;
        }
    }
    if (!CHECK(nv == info.vertices))
        fprintf(stderr, "    %lu v lines, %lu vertices\n", (unsigned long)nv, (unsigned long)info.vertices);
    if (!CHECK(nf == info.triangles))
        fprintf(stderr, "    %lu f lines, %lu triangles\n", (unsigned long)nf, (unsigned long)info.triangles);
    if (!CHECK(nl == info.rods)) fprintf(stderr, "    %lu l lines, %lu rods\n", (unsigned long)nl, (unsigned long)info.rods);
    CHECK(bad_v == 0);
    CHECK(bad_f == 0);
    if (!CHECK(bad_l == 0)) fprintf(stderr, "    %lu bad rod polyline entries\n", (unsigned long)bad_l);
    if (!CHECK(maxdiff <= tol)) fprintf(stderr, "    OBJ v lines differ from the positions by up to %.3e mm\n", maxdiff);
    printf("    OBJ: %lu v, %lu f, %lu l lines; max |v - position| %.2e mm\n", (unsigned long)nv, (unsigned long)nf,
           (unsigned long)nl, maxdiff);
    free(text);
    free(xyz);
    free(tri);
}

/* Parse a PLY written by kps_scene_write_ply and compare it with the scene: header counts and
   properties, x/y/z against the positions, min_stretch a number exactly on fabric vertices (those in
   a triangle), rod_strain 0 off rods, faces equal to kps_scene_triangles. The per-vertex fields are
   copied to the optional out arrays. */
static void check_ply(const KpsScene *s, const char *path, double *min_stretch_out, double *rod_strain_out) {
    KpsSceneInfo info;
    double *xyz;
    uint32_t *tri;
    unsigned char *in_fabric;
    char *text, *cur, *line;
    size_t len = 0, nvert = (size_t)-1, nface = (size_t)-1, nprop = 0, i;
    int col_x = -1, col_y = -1, col_z = -1, col_stretch = -1, col_strain = -1, in_vertex = 0, header_ok = 0;
    int ascii = 0;
    size_t bad_rows = 0, bad_strain = 0, nan_stretch = 0, bad_faces = 0, rows = 0, faces = 0;
    double maxdiff = 0.0, tol, smin = INFINITY, smax = -INFINITY, emin = INFINITY, emax = -INFINITY;

    if (!scene_info(s, &info)) return;
    xyz = positions(s, NULL);
    if (!xyz) return;
    tol = coord_tol(xyz, info.vertices);
    tri = (uint32_t *)xmalloc((3 * info.triangles + 1) * sizeof(uint32_t));
    CHECK_OK(kps_scene_triangles(s, tri, 3 * info.triangles));
    in_fabric = (unsigned char *)xmalloc(info.vertices);
    memset(in_fabric, 0, info.vertices);
    for (i = 0; i < 3 * info.triangles; i++)
        if (tri[i] < info.vertices) in_fabric[tri[i]] = 1;
    text = read_file(path, &len);
    if (!CHECK(text != NULL)) goto out;
    cur = text;
    line = next_line(&cur);
    CHECK(line && strcmp(line, "ply") == 0);
    while ((line = next_line(&cur)) != NULL) {
        char name[64];
        unsigned long count;
        if (strcmp(line, "end_header") == 0) {
            header_ok = 1;
            break;
        }
        if (strcmp(line, "format ascii 1.0") == 0) ascii = 1;
        if (sscanf(line, "element vertex %lu", &count) == 1) {
            nvert = count;
            in_vertex = 1;
            continue;
        }
        if (sscanf(line, "element face %lu", &count) == 1) {
            nface = count;
            in_vertex = 0;
            continue;
        }
        if (starts_with(line, "element ")) in_vertex = 0;
        if (in_vertex && sscanf(line, "property double %63s", name) == 1) {
            if (strcmp(name, "x") == 0) col_x = (int)nprop;
            if (strcmp(name, "y") == 0) col_y = (int)nprop;
            if (strcmp(name, "z") == 0) col_z = (int)nprop;
            if (strcmp(name, "min_stretch") == 0) col_stretch = (int)nprop;
            if (strcmp(name, "rod_strain") == 0) col_strain = (int)nprop;
            nprop++;
        } else if (in_vertex && starts_with(line, "property ")) {
            nprop++; /* some other scalar type: keep the column count right */
        }
    }
    CHECK(header_ok);
    CHECK(ascii);
    if (!CHECK(nvert == info.vertices))
        fprintf(stderr, "    element vertex %lu, scene vertices %lu\n", (unsigned long)nvert, (unsigned long)info.vertices);
    if (!CHECK(nface == info.triangles))
        fprintf(stderr, "    element face %lu, scene triangles %lu\n", (unsigned long)nface, (unsigned long)info.triangles);
    CHECK(col_x >= 0 && col_y >= 0 && col_z >= 0);
    CHECK(col_stretch >= 0);
    CHECK(col_strain >= 0);
    if (!header_ok || nvert != info.vertices || nface != info.triangles || col_x < 0 || col_y < 0 || col_z < 0 ||
        col_stretch < 0 || col_strain < 0 || nprop > 16)
        goto out;
    for (i = 0; i < nvert; i++) {
        double v[17];
        int blank = 0;
        double st, e;
        line = next_line(&cur);
        if (!line || parse_doubles(line, v, 17, &blank) != nprop || !blank) {
            bad_rows++;
            continue;
        }
        rows++;
        {
            double dx = fabs(v[col_x] - xyz[3 * i]), dy = fabs(v[col_y] - xyz[3 * i + 1]),
                   dz = fabs(v[col_z] - xyz[3 * i + 2]);
            if (!(dx <= maxdiff)) maxdiff = dx;
            if (!(dy <= maxdiff)) maxdiff = dy;
            if (!(dz <= maxdiff)) maxdiff = dz;
        }
        st = v[col_stretch];
        e = v[col_strain];
        if (in_fabric[i]) {
            if (isnan(st)) nan_stretch++;
            else {
                if (st < smin) smin = st;
                if (st > smax) smax = st;
            }
        } else if (!isnan(st)) {
            nan_stretch++; /* "NaN off fabric" */
        }
        if (i >= info.rod_vertices) {
            if (e != 0.0) bad_strain++;
        } else {
            if (!isfinite(e)) bad_strain++;
            if (e < emin) emin = e;
            if (e > emax) emax = e;
            if (rod_strain_out) rod_strain_out[i] = e;
        }
        if (min_stretch_out) min_stretch_out[i] = st;
    }
    for (i = 0; i < nface; i++) {
        double v[5];
        int blank = 0;
        line = next_line(&cur);
        faces++;
        if (!line || parse_doubles(line, v, 5, &blank) != 4 || !blank || v[0] != 3.0 || v[1] != (double)tri[3 * i] ||
            v[2] != (double)tri[3 * i + 1] || v[3] != (double)tri[3 * i + 2])
            bad_faces++;
    }
    /* nothing after the faces */
    while ((line = next_line(&cur)) != NULL) CHECK(line[strspn(line, " \t")] == '\0');
    if (!CHECK(bad_rows == 0)) fprintf(stderr, "    %lu vertex rows do not parse\n", (unsigned long)bad_rows);
    if (!CHECK(maxdiff <= tol)) fprintf(stderr, "    PLY x/y/z differ from the positions by up to %.3e mm\n", maxdiff);
    if (!CHECK(bad_strain == 0))
        fprintf(stderr, "    %lu vertices with a wrong rod_strain (non-zero off rods or non-finite)\n",
                (unsigned long)bad_strain);
    if (!CHECK(nan_stretch == 0))
        fprintf(stderr, "    %lu vertices with min_stretch NaN on fabric or a number off fabric\n",
                (unsigned long)nan_stretch);
    if (!CHECK(bad_faces == 0)) fprintf(stderr, "    %lu face rows differ from kps_scene_triangles\n", (unsigned long)bad_faces);
    printf("    PLY: %lu vertex rows, %lu faces; max |xyz - position| %.2e mm; ", (unsigned long)rows,
           (unsigned long)faces, maxdiff);
    if (smin <= smax)
        printf("min_stretch [%.6f, %.6f]; ", smin, smax);
    else
        printf("min_stretch NaN everywhere (no fabric); ");
    printf("rod_strain [%.3e, %.3e]\n", emin, emax);
out:
    free(text);
    free(xyz);
    free(tri);
    free(in_fabric);
}

static void test_exports(const KpsScene *s, const char *tmpdir, const char *name) {
    char fname[256];
    char *obj, *ply, *bad;
    KpsSceneInfo info;
    g_context = "export";
    if (!s || !scene_info(s, &info)) return;
    snprintf(fname, sizeof fname, "%s.obj", name);
    obj = join_path(tmpdir, fname);
    snprintf(fname, sizeof fname, "%s.ply", name);
    ply = join_path(tmpdir, fname);
    if (CHECK_OK(kps_scene_write_obj(s, obj))) check_obj(s, obj, name);
    if (CHECK_OK(kps_scene_write_ply(s, ply))) check_ply(s, ply, NULL, NULL);
    remove(obj);
    remove(ply);
    bad = join_path(tmpdir, "no-such-dir/shape.obj");
    CHECK_STATUS(kps_scene_write_obj(s, bad), KPS_ERROR_IO);
    CHECK_MSG("no-such-dir");
    CHECK(access(bad, F_OK) != 0);
    free(bad);
    bad = join_path(tmpdir, "no-such-dir/shape.ply");
    CHECK_STATUS(kps_scene_write_ply(s, bad), KPS_ERROR_IO);
    CHECK_MSG("no-such-dir");
    free(bad);
    CHECK_STATUS(kps_scene_write_obj(s, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_write_ply(s, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_write_obj(s, tmpdir), KPS_ERROR_IO); /* a directory */
    free(obj);
    free(ply);
}

/* ------------------------------------------------------------------------------------------ */
/* The pinned-pinned elastica                                                                 */
/* ------------------------------------------------------------------------------------------ */

static void test_elastica(const char *tmpdir) {
    /* Chord L/2: k² = 0.4640098 solves 2E(k)/K(k) − 1 = 1/2; midspan deflection δ/L = k/K(k). */
    const double L = 100.0, expect = 0.373306;
    KpsScene *s;
    KpsSolveReport r;
    KpsSceneInfo info;
    double *xyz = NULL, delta, zmid;
    uint32_t v0 = SENTINEL_U32, v1 = SENTINEL_U32, v2 = SENTINEL_U32;
    KpsStatus st;
    size_t V = 0;

    g_context = "elastica";
    s = new_scene("elastica.json");
    if (!s || !scene_info(s, &info)) goto out;
    CHECK(info.triangles == 0 && info.rod_vertices == info.vertices);
    sentinel_report(&r);
    CHECK_OK(st = kps_scene_solve(s, NULL, &r));
    print_report("elastica solve", &r);
    check_report_sane(&r, st);
    CHECK(r.stable);
    xyz = positions(s, &V);
    if (!CHECK(xyz != NULL)) goto out;
    CHECK(all_finite(xyz, 3 * V));
    delta = max_abs_z(xyz, V);
    if (!CHECK(fabs(delta / L - expect) <= 2e-3))
        fprintf(stderr, "    delta/L = %.6f, classical elastica %.6f\n", delta / L, expect);
    printf("    midspan deflection delta = %.6f mm, delta/L = %.6f (classical %.6f, difference %.2e)\n", delta,
           delta / L, expect, delta / L - expect);
    if (CHECK_OK(kps_scene_control_point_vertex(s, 0, &v0)) && CHECK(v0 < V)) {
        if (!CHECK(xyz[3 * v0] == 0.0 && xyz[3 * v0 + 1] == 0.0 && xyz[3 * v0 + 2] == 0.0))
            fprintf(stderr, "    control point 0 at (%.17g, %.17g, %.17g)\n", xyz[3 * v0], xyz[3 * v0 + 1], xyz[3 * v0 + 2]);
    }
    if (CHECK_OK(kps_scene_control_point_vertex(s, 2, &v2)) && CHECK(v2 < V)) {
        if (!CHECK(xyz[3 * v2] == 50.0 && xyz[3 * v2 + 1] == 0.0 && xyz[3 * v2 + 2] == 0.0))
            fprintf(stderr, "    control point 2 at (%.17g, %.17g, %.17g), anchored at (50, 0, 0)\n", xyz[3 * v2],
                    xyz[3 * v2 + 1], xyz[3 * v2 + 2]);
    }
    /* symmetric first mode: the deflection peaks at midspan (control point 1) */
    if (CHECK_OK(kps_scene_control_point_vertex(s, 1, &v1)) && CHECK(v1 < V)) {
        zmid = fabs(xyz[3 * v1 + 2]);
        if (!CHECK(fabs(zmid - delta) <= 1e-3 * delta))
            fprintf(stderr, "    |z| at midspan %.6f, max |z| %.6f\n", zmid, delta);
        CHECK(fabs(xyz[3 * v1] - 25.0) <= 1e-6 * L); /* midway between the supports */
        /* initial.buckle "up" (docs/DESIGN.md §3): escape with positive mean z, and no branch flips after */
        KNOWN_BUG(xyz[3 * v1 + 2] > 0.0,
                  "elastica.json has initial.buckle \"up\" but the solved midspan is at z = %.6f mm (buckled down)",
                  xyz[3 * v1 + 2]);
        printf("    midspan vertex at (%.6f, %.3e, %.6f); max |y| %.3e\n", xyz[3 * v1], xyz[3 * v1 + 1],
               xyz[3 * v1 + 2], max_abs_y(xyz, V));
    }
    /* a second solve: already there */
    CHECK_OK(kps_scene_solve(s, NULL, NULL)); /* NULL report allowed */
    /* PLY of a rod-only scene: no faces, min_stretch NaN everywhere, compression at midspan */
    {
        char *ply = join_path(tmpdir, "elastica.ply");
        double *stretch = (double *)xmalloc(V * sizeof(double));
        double *strain = (double *)xmalloc(V * sizeof(double));
        size_t i;
        for (i = 0; i < V; i++) stretch[i] = strain[i] = 0.0;
        if (CHECK_OK(kps_scene_write_ply(s, ply))) {
            check_ply(s, ply, stretch, strain);
            if (v1 < V) CHECK(strain[v1] < 0.0);
        }
        remove(ply);
        free(ply);
        ply = join_path(tmpdir, "elastica.obj");
        if (CHECK_OK(kps_scene_write_obj(s, ply))) check_obj(s, ply, "elastica");
        remove(ply);
        free(ply);
        free(stretch);
        free(strain);
    }
    /* anchor continuation (the end offset is applied in stages) and the solve options */
    g_context = "elastica continuation";
    {
        KpsSolveOptions o;
        struct progress_log log;
        KpsScene *f = new_scene("elastica.json");
        if (f) {
            /* max_iterations bounds the Newton iterations of the call */
            CHECK_OK(kps_solve_options_default(&o));
            o.max_iterations = 60;
            memset(&log, 0, sizeof log);
            o.progress = progress_cb;
            o.user_data = &log;
            g_expected_user_data = &log;
            g_user_data_mismatches = 0;
            sentinel_report(&r);
            st = kps_scene_solve(f, &o, &r);
            print_report("elastica, max_iterations = 60", &r);
            CHECK(r.status == st);
            CHECK(g_user_data_mismatches == 0);
            KNOWN_BUG(r.iterations <= o.max_iterations,
                      "kps_scene_solve(elastica.json, max_iterations = 60) returned %s after %u iterations: the limit "
                      "is applied per anchor-continuation stage, not to the call (KpsSolveOptions.max_iterations: "
                      "\"Newton iteration limit\")",
                      kps_status_name((int32_t)st), (unsigned)r.iterations);
            if (log.restarts)
                FINDING("the progress callback's iteration number restarts at 0 %d times during one kps_scene_solve "
                        "of elastica.json (once per anchor-continuation stage; %d callbacks for %u iterations)",
                        log.restarts, log.calls, (unsigned)r.iterations);
            g_expected_user_data = NULL;
        }
        CHECK_OK(kps_scene_free(f));

        /* a cancel before the first iteration leaves the scene where it was */
        f = new_scene("elastica.json");
        if (f) {
            double *p0 = positions(f, NULL), *p1;
            CHECK_OK(kps_solve_options_default(&o));
            memset(&log, 0, sizeof log);
            log.cancel_at_call = 1;
            o.progress = progress_cb;
            o.user_data = &log;
            g_expected_user_data = &log;
            sentinel_report(&r);
            CHECK_STATUS(kps_scene_solve(f, &o, &r), KPS_ERROR_CANCELLED);
            CHECK(r.iterations == 0);
            p1 = positions(f, NULL);
            if (p0 && p1 && v2 < V)
                KNOWN_BUG(memcmp(p0, p1, 3 * V * sizeof(double)) == 0,
                          "elastica.json cancelled at the first progress callback (0 iterations) but the positions "
                          "changed by up to %.3f mm (the anchored end moved from x = %.6f to x = %.6f: the first "
                          "continuation stage's predicted supports were kept, not an accepted iterate)",
                          max_abs_diff(p0, p1, 3 * V), p0[3 * v2], p1[3 * v2]);
            g_expected_user_data = NULL;
            free(p0);
            free(p1);
        }
        CHECK_OK(kps_scene_free(f));
    }
out:
    free(xyz);
    CHECK_OK(kps_scene_free(s));
}

/* ------------------------------------------------------------------------------------------ */
/* NULL, garbage, foreign and freed handles                                                   */
/* ------------------------------------------------------------------------------------------ */

static void test_bad_arguments(const char *tmpdir) {
    KpsSolveReport r;
    KpsSolveOptions o;
    KpsScene *garbage = (KpsScene *)(uintptr_t)0x1234;
    KpsScene *s, *freed = NULL;
    KpsDesign *d;
    char stack_buf[64];
    char *path = join_path(tmpdir, "x.obj");
    KpsScene *bad[3];
    size_t k;

    g_context = "bad arguments";
    memset(stack_buf, 0, sizeof stack_buf);
    sentinel_report(&r);
    CHECK_STATUS(kps_scene_solve(NULL, NULL, &r), KPS_ERROR_NULL_ARGUMENT);
    CHECK(report_untouched(&r));
    CHECK_STATUS(kps_scene_solve(NULL, NULL, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_step(NULL, &r), KPS_ERROR_NULL_ARGUMENT);
    CHECK(report_untouched(&r));
    CHECK_STATUS(kps_scene_step(NULL, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_write_obj(NULL, path), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_write_ply(NULL, path), KPS_ERROR_NULL_ARGUMENT);

    d = load_design("elastica.json");
    s = new_scene("elastica.json");
    if (d) CHECK_STATUS(kps_scene_set_design(NULL, d), KPS_ERROR_NULL_ARGUMENT);
    if (d && CHECK_OK(kps_scene_new(d, &freed))) CHECK_OK(kps_scene_free(freed));
    bad[0] = garbage;
    bad[1] = (KpsScene *)(void *)stack_buf;
    bad[2] = freed;
    for (k = 0; k < 3; k++) {
        if (!bad[k]) continue;
        sentinel_report(&r);
        CHECK_STATUS(kps_scene_solve(bad[k], NULL, &r), KPS_ERROR_INVALID_HANDLE);
        CHECK(report_untouched(&r));
        CHECK_STATUS(kps_scene_step(bad[k], &r), KPS_ERROR_INVALID_HANDLE);
        CHECK(report_untouched(&r));
        if (d) CHECK_STATUS(kps_scene_set_design(bad[k], d), KPS_ERROR_INVALID_HANDLE);
        CHECK_STATUS(kps_scene_write_obj(bad[k], path), KPS_ERROR_INVALID_HANDLE);
        CHECK_STATUS(kps_scene_write_ply(bad[k], path), KPS_ERROR_INVALID_HANDLE);
        CHECK(access(path, F_OK) != 0); /* nothing written */
    }
    CHECK_MSG("handle");
    /* a design handle is not a scene */
    if (d) {
        sentinel_report(&r);
        CHECK_STATUS(kps_scene_solve((KpsScene *)d, NULL, &r), KPS_ERROR_INVALID_HANDLE);
        CHECK(report_untouched(&r));
        CHECK_STATUS(kps_scene_step((KpsScene *)d, &r), KPS_ERROR_INVALID_HANDLE);
    }
    /* a NULL report is allowed and the status still tells the outcome */
    {
        KpsScene *dc = new_scene("disk-cross.json");
        if (dc) {
            CHECK_OK(kps_solve_options_default(&o));
            o.max_iterations = 1;
            CHECK_STATUS(kps_scene_solve(dc, &o, NULL), KPS_ERROR_NOT_CONVERGED);
            CHECK_OK(kps_scene_step(dc, NULL));
        }
        CHECK_OK(kps_scene_free(dc));
    }
    if (s) {
        /* bad options are rejected before the scene is touched, also with NULL report */
        CHECK_OK(kps_solve_options_default(&o));
        o.max_iterations = 0;
        CHECK_STATUS(kps_scene_solve(s, &o, NULL), KPS_ERROR_INVALID_ARGUMENT);
    }
    CHECK_OK(kps_scene_free(s));
    if (d) CHECK_OK(kps_design_free(d));
    free(path);
}

int main(int argc, char **argv) {
    char tmpl[] = "/tmp/kps-test-solve-XXXXXX";
    char *tmpdir;
    struct solved a, b;
    double t0 = now_seconds(), t;

    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root>\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    g_strict = !(getenv("KPS_STRICT") != NULL && strcmp(getenv("KPS_STRICT"), "0") == 0);
    tmpdir = mkdtemp(tmpl);
    if (!tmpdir) {
        perror("mkdtemp");
        return 2;
    }
    printf("kps %s (header %d.%d.%d), repo %s\n", kps_version_string(), KPS_VERSION_MAJOR, KPS_VERSION_MINOR,
           KPS_VERSION_PATCH, g_root);
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);

#define PHASE(label, call)                                                                   \
    do {                                                                                     \
        int before_ = g_failures;                                                            \
        t = now_seconds();                                                                   \
        printf("%s\n", label);                                                               \
        fflush(stdout);                                                                      \
        call;                                                                                \
        printf("  %-40s %s (%.2f s)\n", label, g_failures == before_ ? "ok" : "FAILED", now_seconds() - t); \
        fflush(stdout);                                                                      \
    } while (0)

    PHASE("options", test_options());
    PHASE("cold solve, re-solve, determinism", test_cold_solve(&a, &b));
    PHASE("export (solved disk-cross)", test_exports(a.scene, tmpdir, "disk-cross"));
    PHASE("progress callback and cancel", test_cancel(&a));
    PHASE("iteration limit and step", test_limit_and_step());
    PHASE("forward edits", test_edits(&b));
    PHASE("elastica", test_elastica(tmpdir));
    PHASE("bad arguments", test_bad_arguments(tmpdir));

    if (a.scene) CHECK_OK(kps_scene_free(a.scene));
    if (b.scene) CHECK_OK(kps_scene_free(b.scene));
    free(a.xyz);
    free(b.xyz);
    rmdir(tmpdir);

    printf("%d checks, %d failures, %d findings (%.2f s)\n", g_checks, g_failures, g_findings, now_seconds() - t0);
    return g_failures == 0 ? 0 : 1;
}
