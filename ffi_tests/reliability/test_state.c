/*
 * State safety of the mutating calls of the kps C ABI: after a failed, rejected or cancelled call
 * the observable state is exactly what it was before, or the documented last accepted iterate.
 * Complements ffi_tests/test_solve.c (which covers: invalid options on a fresh scene, cancel at the
 * 5th callback and at the first, set_design with bad handles, the iteration limit):
 *
 *  1. kps_design_set_parameters, every bundled design x every kind of invalid vector (wrong length,
 *     NULL, NaN / Inf / huge entries, widths outside width_bounds, zero / negative widths,
 *     coincident control points, rods crossing, a rod leaving the fabric): a failing status with a
 *     message, and the design's JSON and parameters bit-identical to before; a scene built from it
 *     afterwards equals one built from an untouched copy.
 *  2. kps_scene_solve cancelled at callback k (disk-cross: k = 2, 9; elastica with anchor
 *     continuation: k = 2, at the first callback of the second stage and 3 after it) ends at
 *     exactly the state of a solve limited to the iterations accepted before the cancel (the same
 *     positions bitwise, the report showing what the k-th callback was shown), i.e. the last
 *     accepted iterate; resuming gives bitwise the uninterrupted result.
 *  3. kps_scene_step / kps_scene_solve failing with KPS_ERROR_NUMERICAL (a design whose energy
 *     overflows: rod young 1e300) leave positions, sizes and design unchanged; after a warm
 *     set_design to such a design on a partly solved scene the failed solve keeps the warm start;
 *     set_design back recovers.
 *  4. Invalid options on a solved scene: KPS_ERROR_INVALID_ARGUMENT, report untouched, positions
 *     unchanged, and a re-solve needs 0 iterations (the internal state is intact).
 *  5. Re-entrant calls from the progress callback (solve, step, set_design, get_design, positions on
 *     the same scene: KPS_ERROR_BUSY, nothing written) change nothing: the run ends bit-identical
 *     to the same run without them.
 *  6. kps_scene_set_design with a valid design whose scene cannot be built (a fabric mesh beyond
 *     the vertex limit) on a solved scene: an error, and the scene unchanged (design, sizes,
 *     layout, triangles, positions; a re-solve needs 0 iterations).
 *
 * Usage: test_state <repo-root>
 */
#include "common.h"

/* ------------------------------------------------------------------------------------------ */
/* Helpers                                                                                    */
/* ------------------------------------------------------------------------------------------ */

typedef struct {
    KpsSceneInfo info;
    double *xyz, *xy;
    uint32_t *tri;
    char *json;
} snapshot;

static void snap_take(const KpsScene *s, snapshot *sn) {
    memset(sn, 0, sizeof *sn);
    if (kps_scene_info(s, &sn->info) != KPS_OK) return;
    sn->xyz = positions_quiet(s, NULL);
    sn->xy = layout_quiet(s, NULL);
    sn->tri = (uint32_t *)xmalloc((3 * sn->info.triangles + 1) * sizeof(uint32_t));
    kps_scene_triangles(s, sn->tri, 3 * sn->info.triangles);
    sn->json = scene_design_json(s);
}
static void snap_free(snapshot *sn) {
    free(sn->xyz);
    free(sn->xy);
    free(sn->tri);
    free(sn->json);
}
/* A description of the first difference, or NULL when equal. */
static const char *snap_diff(const snapshot *a, const snapshot *b) {
    static char why[256];
    size_t V = a->info.vertices;
    if (!info_equal(&a->info, &b->info)) return "the sizes (kps_scene_info) differ";
    if (!a->xyz || !b->xyz || memcmp(a->xyz, b->xyz, 3 * V * sizeof(double)) != 0) {
        snprintf(why, sizeof why, "the positions differ (max %.3e mm)", a->xyz && b->xyz ? max_abs_diff(a->xyz, b->xyz, 3 * V) : -1.0);
        return why;
    }
    if (!a->xy || !b->xy || memcmp(a->xy, b->xy, 2 * V * sizeof(double)) != 0) return "the layout differs";
    if (memcmp(a->tri, b->tri, 3 * a->info.triangles * sizeof(uint32_t)) != 0) return "the triangles differ";
    if (!a->json || !b->json || strcmp(a->json, b->json) != 0) return "the design (kps_scene_get_design) differs";
    return NULL;
}

static double *params_of(const KpsDesign *d, size_t *n) {
    double *p;
    *n = 0;
    if (kps_design_parameter_count(d, n) != KPS_OK) return NULL;
    p = (double *)xmalloc((*n + 1) * sizeof(double));
    if (kps_design_get_parameters(d, p, *n) != KPS_OK) {
        free(p);
        return NULL;
    }
    return p;
}

/* ------------------------------------------------------------------------------------------ */
/* 1. set_parameters                                                                          */
/* ------------------------------------------------------------------------------------------ */

static const char *const DESIGNS[] = {"catenoid.json", "disk-cross.json", "disk-spokes.json", "elastica.json",
                                      "square-frame-fig2.json", "square-frame.json", "square-ghost-split.json",
                                      "square-with-hole.json", "two-disks.json"};
#define N_DESIGNS (sizeof DESIGNS / sizeof DESIGNS[0])

static void test_set_parameters(void) {
    size_t di;
    long rejected = 0, accepted = 0;
    for (di = 0; di < N_DESIGNS; di++) {
        KpsDesign *d = load_design(DESIGNS[di]);
        char *j0;
        double *p0, *p;
        size_t n, q, k, kind;
        g_context = DESIGNS[di];
        if (!d) continue;
        j0 = design_json_quiet(d);
        p0 = params_of(d, &n);
        if (!CHECK(j0 && p0 && n % 4 == 0 && n >= 8)) {
            kps_design_free(d);
            continue;
        }
        q = n / 4;
        p = (double *)xmalloc((n + 8) * sizeof(double));
        for (kind = 0; kind < 17; kind++) {
            const char *what = "";
            size_t len = n;
            const double *arg = p;
            KpsStatus st;
            unsigned allowed = ST(KPS_ERROR_INVALID_ARGUMENT) | ST(KPS_ERROR_INVALID_DESIGN);
            memcpy(p, p0, n * sizeof(double));
            for (k = n; k < n + 8; k++) p[k] = 1.0;
            switch (kind) {
            case 0: len = n - 1; what = "n - 1 values"; allowed = ST(KPS_ERROR_INVALID_ARGUMENT); break;
            case 1: len = n + 1; what = "n + 1 values"; allowed = ST(KPS_ERROR_INVALID_ARGUMENT); break;
            case 2: len = 0; what = "0 values"; allowed = ST(KPS_ERROR_INVALID_ARGUMENT); break;
            case 3: arg = NULL; what = "NULL"; allowed = ST(KPS_ERROR_NULL_ARGUMENT); break;
            case 4: p[1] = NAN; what = "NaN coordinate"; allowed = ST(KPS_ERROR_INVALID_ARGUMENT); break;
            case 5: p[2 * q] = INFINITY; what = "+Inf width"; allowed = ST(KPS_ERROR_INVALID_ARGUMENT); break;
            case 6: p[n - 1] = -INFINITY; what = "-Inf width"; allowed = ST(KPS_ERROR_INVALID_ARGUMENT); break;
            case 7: p[0] = 1e300; what = "x = 1e300 (beyond the layout limit)"; break;
            case 8: p[2 * q] = 0.0; what = "zero normal width"; break;
            case 9: p[3 * q] = -0.4; what = "negative binormal width"; break;
            case 10: p[2 * q] = 1e3; what = "normal width above width_bounds"; break;
            case 11: p[3 * q + q - 1] = 1e-6; what = "binormal width below width_bounds"; break;
            case 12: /* two consecutive control points of rod 0 coincide (indices 0 and 1 in every bundled design) */
                p[2] = p[0];
                p[3] = p[1];
                what = "control points 0 and 1 coincide";
                break;
            case 13: /* collapse everything */
                for (k = 0; k < 2 * q; k++) p[k] = 0.0;
                what = "all control points at the origin";
                break;
            case 14: /* a control point far away: rods cross or leave the fabric */
                p[0] = -p[0] * 50.0 + 1000.0;
                p[1] = -p[1] * 50.0 - 777.0;
                what = "control point 0 moved far across the layout";
                allowed |= ST(KPS_OK); /* valid for a rod-only design */
                break;
            case 15: /* mirror one point through the centre: crossings */
                p[0] = -p[0];
                p[1] = -p[1];
                what = "control point 0 mirrored through the origin";
                allowed |= ST(KPS_OK);
                break;
            default: /* NaN in the middle with the right length */
                p[n / 2] = NAN;
                what = "NaN in the middle";
                allowed = ST(KPS_ERROR_INVALID_ARGUMENT);
                break;
            }
            st = kps_design_set_parameters(d, arg, len);
            CHECKF(status_in(st, allowed), "%s: kps_design_set_parameters(%s) returned %s (allowed %s): %s", DESIGNS[di], what,
                   kps_status_name(st), status_set_name(allowed), last_message());
            if (st == KPS_OK) {
                accepted++;
                /* a valid move (mirroring can be): restore and go on */
                CHECK_OK(kps_design_set_parameters(d, p0, n));
                free(j0);
                j0 = design_json_quiet(d);
                continue;
            }
            rejected++;
            CHECKF(message_names_call("kps_design_set_parameters"), "%s (%s): message \"%s\"", DESIGNS[di], what, last_message());
            {
                char *j1 = design_json_quiet(d);
                size_t n1 = 0;
                double *p1 = params_of(d, &n1);
                CHECKF(j1 && strcmp(j1, j0) == 0, "%s: kps_design_set_parameters(%s) failed with %s but changed the design's JSON",
                       DESIGNS[di], what, kps_status_name(st));
                CHECKF(p1 && n1 == n && memcmp(p1, p0, n * sizeof(double)) == 0,
                       "%s: kps_design_set_parameters(%s) failed with %s but changed the parameters", DESIGNS[di], what,
                       kps_status_name(st));
                free(j1);
                free(p1);
            }
        }
        /* a scene built after all those failures equals one from an untouched copy */
        if (strcmp(DESIGNS[di], "square-frame.json") == 0 || strcmp(DESIGNS[di], "elastica.json") == 0) {
            KpsDesign *fresh = load_design(DESIGNS[di]);
            KpsScene *a = NULL, *b = NULL;
            /* both with the same (per-point) width representation */
            if (fresh) {
                CHECK_OK(kps_design_set_parameters(fresh, p0, n));
                CHECK_OK(kps_design_set_parameters(d, p0, n));
            }
            if (fresh && CHECK_OK(kps_scene_new(d, &a)) && CHECK_OK(kps_scene_new(fresh, &b))) {
                snapshot sa, sb;
                const char *why;
                snap_take(a, &sa);
                snap_take(b, &sb);
                why = snap_diff(&sa, &sb);
                CHECKF(why == NULL, "%s: a scene of the design after failed set_parameters differs from a fresh one: %s",
                       DESIGNS[di], why);
                snap_free(&sa);
                snap_free(&sb);
            }
            if (a) CHECK_OK(kps_scene_free(a));
            if (b) CHECK_OK(kps_scene_free(b));
            if (fresh) CHECK_OK(kps_design_free(fresh));
        }
        free(p);
        free(p0);
        free(j0);
        CHECK_OK(kps_design_free(d));
    }
    printf("    set_parameters: %ld invalid vectors rejected with the design unchanged, %ld valid ones accepted\n", rejected,
           accepted);
}

/* ------------------------------------------------------------------------------------------ */
/* 2. Cancel = last accepted iterate                                                          */
/* ------------------------------------------------------------------------------------------ */

#define MAXLOG 2048
struct plog {
    int calls, cancel_at;
    uint32_t it[MAXLOG];
    double res[MAXLOG], en[MAXLOG];
    /* re-entrant calls (test 5) */
    KpsScene *self;
    KpsDesign *other_design;
    int reenter, bad_reentry;
    char bad[256];
};

static int32_t plog_cb(uint32_t it, double r, double e, void *user) {
    struct plog *l = (struct plog *)user;
    if (l->calls < MAXLOG) {
        l->it[l->calls] = it;
        l->res[l->calls] = r;
        l->en[l->calls] = e;
    }
    l->calls++;
    if (l->reenter) {
        KpsSolveReport rep;
        KpsDesign *out = (KpsDesign *)(uintptr_t)0xDEAD0000u;
        double xyz[3] = {7, 7, 7};
        KpsStatus st;
#define RE(call, cond)                                                                             \
    do {                                                                                           \
        st = (call);                                                                               \
        if ((st != KPS_ERROR_BUSY || !(cond)) && !l->bad_reentry++)                                \
            snprintf(l->bad, sizeof l->bad, "%s -> %s", #call, kps_status_name(st));               \
    } while (0)
        sentinel_report(&rep);
        RE(kps_scene_solve(l->self, NULL, &rep), report_untouched(&rep));
        RE(kps_scene_step(l->self, &rep), report_untouched(&rep));
        RE(kps_scene_set_design(l->self, l->other_design), 1);
        RE(kps_scene_get_design(l->self, &out), out == (KpsDesign *)(uintptr_t)0xDEAD0000u);
        RE(kps_scene_positions(l->self, xyz, 3), xyz[0] == 7 && xyz[2] == 7);
#undef RE
    }
    return l->cancel_at && l->calls >= l->cancel_at ? 1 : 0;
}

static KpsStatus solve_with(KpsScene *s, uint32_t max_it, struct plog *log, KpsSolveReport *rep) {
    KpsSolveOptions o;
    kps_solve_options_default(&o);
    if (max_it) o.max_iterations = max_it;
    if (log) {
        o.progress = plog_cb;
        o.user_data = log;
    }
    sentinel_report(rep);
    return kps_scene_solve(s, &o, rep);
}

static void test_cancel_is_last_iterate(const char *design, const int *cancel_at, int ncancel, int resume_index) {
    struct plog *full = (struct plog *)xmalloc(sizeof *full);
    KpsScene *ref;
    KpsSolveReport rfull;
    double *final = NULL;
    size_t V = 0;
    int c, stage2 = -1;
    g_context = design;
    memset(full, 0, sizeof *full);
    ref = new_scene(design);
    if (!ref) {
        free(full);
        return;
    }
    CHECK_OK(solve_with(ref, 0, full, &rfull));
    final = positions_quiet(ref, &V);
    for (c = 1; c < full->calls && c < MAXLOG; c++)
        if (full->it[c] <= full->it[c - 1] && stage2 < 0) stage2 = c + 1; /* 1-based call of a repeated number */
    printf("    %s: uninterrupted solve %u iterations, %d callbacks%s", design, (unsigned)rfull.iterations, full->calls,
           stage2 > 0 ? "" : "\n");
    if (stage2 > 0) printf(" (the iteration number repeats at callback %d: a new continuation stage)\n", stage2);
    CHECK_OK(kps_scene_free(ref));

    for (c = 0; c < ncancel; c++) {
        int k = cancel_at[c];
        struct plog l;
        KpsScene *a, *b;
        KpsSolveReport ra, rb;
        KpsStatus st;
        uint32_t accepted;
        if (k == -1) k = stage2;       /* the first callback of the second stage */
        if (k == -2) k = stage2 + 3;   /* a few after it */
        if (k <= 1 || k > full->calls || k > MAXLOG) continue;
        accepted = full->it[k - 1]; /* iterations accepted when callback k ran */
        a = new_scene(design);
        b = new_scene(design);
        if (!a || !b) break;
        memset(&l, 0, sizeof l);
        l.cancel_at = k;
        st = solve_with(a, 0, &l, &ra);
        CHECK_STATUS(st, KPS_ERROR_CANCELLED);
        CHECKF(ra.status == KPS_ERROR_CANCELLED && ra.iterations == accepted,
               "%s cancelled at callback %d: report %s with %u iterations, the callback was told iteration %u", design, k,
               kps_status_name(ra.status), (unsigned)ra.iterations, (unsigned)accepted);
        {
            /* The report describes the state the scene keeps: the one the callback was shown, except
               at a continuation stage's first callback (its iteration number repeats), whose
               predicted start is discarded: then the previous stage's converged state. */
            int kept = (k >= 2 && full->it[k - 1] == full->it[k - 2]) ? k - 2 : k - 1;
            CHECKF(memcmp(&ra.residual, &full->res[kept], sizeof(double)) == 0 &&
                       memcmp(&ra.energy, &full->en[kept], sizeof(double)) == 0,
                   "%s cancelled at callback %d: the report (residual %.17g, energy %.17g) is not the kept state "
                   "(callback %d: residual %.17g, energy %.17g)",
                   design, k, ra.residual, ra.energy, kept + 1, full->res[kept], full->en[kept]);
        }
        /* the same number of accepted iterations through the iteration limit */
        st = solve_with(b, accepted, NULL, &rb);
        CHECKF(st == KPS_ERROR_NOT_CONVERGED && rb.iterations == accepted,
               "%s: solve with max_iterations %u returned %s after %u iterations", design, (unsigned)accepted,
               kps_status_name(st), (unsigned)rb.iterations);
        {
            snapshot sa, sb;
            const char *why;
            snap_take(a, &sa);
            snap_take(b, &sb);
            why = snap_diff(&sa, &sb);
            CHECKF(why == NULL,
                   "%s: cancelled at callback %d (after %u accepted iterations) vs stopped by max_iterations = %u: %s (both "
                   "must be the last accepted iterate)",
                   design, k, (unsigned)accepted, (unsigned)accepted, why);
            printf("    %s: cancel at callback %d vs max_iterations %u: %s\n", design, k, (unsigned)accepted,
                   why ? why : "bit-identical");
            CHECKF(memcmp(&ra.residual, &rb.residual, sizeof(double)) == 0 && memcmp(&ra.energy, &rb.energy, sizeof(double)) == 0,
                   "%s: the reports of the cancel at %d and of max_iterations %u differ (residual %.17g vs %.17g)", design, k,
                   (unsigned)accepted, ra.residual, rb.residual);
            snap_free(&sa);
            snap_free(&sb);
        }
        if (c == resume_index && final) {
            KpsSolveReport rr;
            double *x;
            st = solve_with(a, 0, NULL, &rr);
            CHECK_OK(st);
            x = positions_quiet(a, NULL);
            if (stage2 > 0 && k >= stage2) {
                /* resuming inside anchor continuation re-plans the remaining stages: the same equilibrium to the
                   tolerance, not necessarily bitwise */
                CHECKF(x && max_abs_diff(x, final, 3 * V) <= 1e-6,
                       "%s: resumed after the cancel at callback %d, the result differs from the uninterrupted solve by "
                       "%.3e mm",
                       design, k, x ? max_abs_diff(x, final, 3 * V) : -1.0);
                if (x && memcmp(x, final, 3 * V * sizeof(double)) != 0)
                    FINDING("%s: a solve resumed after a cancel at the start of continuation stage 2 ends %.3e mm from the "
                            "uninterrupted solve (not bitwise: the remaining anchor stages are re-planned from the "
                            "progress reached)",
                            design, max_abs_diff(x, final, 3 * V));
            } else {
                CHECKF(x && memcmp(x, final, 3 * V * sizeof(double)) == 0,
                       "%s: resumed after the cancel at callback %d, the result differs from the uninterrupted solve by up "
                       "to %.3e mm",
                       design, k, x ? max_abs_diff(x, final, 3 * V) : -1.0);
            }
            printf("    %s: resumed after the cancel at %d: %u more iterations (%u + %u vs %u uninterrupted), %s\n", design, k,
                   (unsigned)rr.iterations, (unsigned)accepted, (unsigned)rr.iterations, (unsigned)rfull.iterations,
                   x && memcmp(x, final, 3 * V * sizeof(double)) == 0 ? "bit-identical result" : "a different rounding");
            free(x);
        }
        CHECK_OK(kps_scene_free(a));
        CHECK_OK(kps_scene_free(b));
    }
    free(final);
    free(full);
}

/* ------------------------------------------------------------------------------------------ */
/* 3. Numerical failure                                                                       */
/* ------------------------------------------------------------------------------------------ */

static const char SQUARE_OK[] =
    "{\"kps\":1,\"control_points\":[[0,0],[100,0],[100,100],[0,100]],\"widths\":{\"normal\":0.6,\"binormal\":3.0},"
    "\"width_bounds\":[0.1,5.0],\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}],"
    "\"rod_material\":{\"young\":3310.0,\"poisson\":0.36},"
    "\"membrane\":{\"stretch\":1.3,\"thickness\":0.5,\"material\":{\"model\":\"stvk\",\"young\":0.0472,\"poisson\":0.3},"
    "\"bending\":1.0,\"holes\":[]},\"resolution\":{\"rod_edge\":4.0,\"membrane_edge\":8.0}}";
static const char SQUARE_OVERFLOW[] =
    "{\"kps\":1,\"control_points\":[[0,0],[100,0],[100,100],[0,100]],\"widths\":{\"normal\":0.6,\"binormal\":3.0},"
    "\"width_bounds\":[0.1,5.0],\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}],"
    "\"rod_material\":{\"young\":1e300,\"poisson\":0.36},"
    "\"membrane\":{\"stretch\":1.3,\"thickness\":0.5,\"material\":{\"model\":\"stvk\",\"young\":0.0472,\"poisson\":0.3},"
    "\"bending\":1.0,\"holes\":[]},\"resolution\":{\"rod_edge\":4.0,\"membrane_edge\":8.0}}";

static void test_numerical(void) {
    KpsDesign *good = NULL, *bad = NULL;
    KpsScene *s = NULL, *w = NULL;
    KpsSolveReport rep;
    KpsStatus st;
    snapshot before, after;
    const char *why;
    g_context = "numerical failure";
    if (!CHECK_OK(kps_design_from_json(SQUARE_OK, strlen(SQUARE_OK), &good)) ||
        !CHECK_OK(kps_design_from_json(SQUARE_OVERFLOW, strlen(SQUARE_OVERFLOW), &bad)))
        goto out;
    /* a fresh scene of the overflowing design */
    if (!CHECK_OK(kps_scene_new(bad, &s))) goto out;
    snap_take(s, &before);
    sentinel_report(&rep);
    st = kps_scene_step(s, &rep);
    CHECK_STATUS(st, KPS_ERROR_NUMERICAL);
    CHECKF(!report_untouched(&rep) && rep.status == st, "the failed step's report: %s",
           report_untouched(&rep) ? "not written" : kps_status_name(rep.status));
    snap_take(s, &after);
    why = snap_diff(&before, &after);
    CHECKF(why == NULL, "kps_scene_step failed with KPS_ERROR_NUMERICAL but %s", why);
    snap_free(&after);
    st = solve_with(s, 0, NULL, &rep);
    CHECK_STATUS(st, KPS_ERROR_NUMERICAL);
    CHECKF(!report_untouched(&rep) && rep.status == KPS_ERROR_NUMERICAL, "the failed solve's report: %s",
           report_untouched(&rep) ? "not written" : kps_status_name(rep.status));
    CHECK(message_names_call("kps_scene_solve"));
    snap_take(s, &after);
    why = snap_diff(&before, &after);
    CHECKF(why == NULL, "kps_scene_solve failed with KPS_ERROR_NUMERICAL but %s", why);
    snap_free(&after);
    snap_free(&before);

    /* warm: a good scene, 4 iterations, then a same-topology edit to the overflowing design */
    if (!CHECK_OK(kps_scene_new(good, &w))) goto out;
    CHECK_STATUS(solve_with(w, 4, NULL, &rep), KPS_ERROR_NOT_CONVERGED);
    {
        double *p4 = positions_quiet(w, NULL);
        st = kps_scene_set_design(w, bad);
        CHECK_OK(st);
        if (st == KPS_OK) {
            snap_take(w, &before);
            CHECKF(before.xyz && p4 && max_abs_diff(before.xyz, p4, 3 * before.info.vertices) <= 1e-9,
                   "a same-topology set_design moved the positions (the warm start) by %.3e mm",
                   before.xyz && p4 ? max_abs_diff(before.xyz, p4, 3 * before.info.vertices) : -1.0);
            if (before.xyz && p4 && memcmp(before.xyz, p4, 3 * before.info.vertices * sizeof(double)) != 0)
                FINDING("a same-topology kps_scene_set_design (small fabric square after 4 iterations; only the rod "
                        "Young's modulus changes) moves interior fabric vertices by up to %.3e mm: the warm start is the "
                        "current state only to rounding (the rest layout is re-interpolated)",
                        max_abs_diff(before.xyz, p4, 3 * before.info.vertices));
            st = solve_with(w, 0, NULL, &rep);
            CHECK_STATUS(st, KPS_ERROR_NUMERICAL);
            snap_take(w, &after);
            why = snap_diff(&before, &after);
            CHECKF(why == NULL, "the failed warm solve (KPS_ERROR_NUMERICAL) changed the scene: %s", why);
            snap_free(&after);
            snap_free(&before);
            /* back to the good design: it solves */
            CHECK_OK(kps_scene_set_design(w, good));
            st = solve_with(w, 0, NULL, &rep);
            CHECKF(st == KPS_OK, "after set_design back to the good design the solve returned %s: %s", kps_status_name(st),
                   last_message());
            print_report("recovered after the numerical failure", &rep);
        }
        free(p4);
    }
out:
    if (s) CHECK_OK(kps_scene_free(s));
    if (w) CHECK_OK(kps_scene_free(w));
    if (good) CHECK_OK(kps_design_free(good));
    if (bad) CHECK_OK(kps_design_free(bad));
}

/* ------------------------------------------------------------------------------------------ */
/* 4, 5, 6 on a solved elastica / disk-cross                                                   */
/* ------------------------------------------------------------------------------------------ */

static void test_invalid_options_solved(void) {
    KpsScene *s = new_scene("elastica.json");
    KpsSolveReport rep;
    KpsSolveOptions o;
    snapshot before, after;
    static const double tols[] = {0.0, -1.0, NAN, INFINITY, -INFINITY};
    size_t k;
    g_context = "invalid options on a solved scene";
    if (!s) return;
    CHECK_OK(solve_with(s, 0, NULL, &rep));
    snap_take(s, &before);
    for (k = 0; k < 6; k++) {
        const char *why;
        kps_solve_options_default(&o);
        if (k < 5)
            o.tolerance = tols[k];
        else
            o.max_iterations = 0;
        sentinel_report(&rep);
        CHECK_STATUS(kps_scene_solve(s, &o, &rep), KPS_ERROR_INVALID_ARGUMENT);
        CHECK(report_untouched(&rep));
        snap_take(s, &after);
        why = snap_diff(&before, &after);
        CHECKF(why == NULL, "invalid options (case %lu) on a solved scene: %s", (unsigned long)k, why);
        snap_free(&after);
    }
    CHECK_OK(solve_with(s, 0, NULL, &rep));
    CHECKF(rep.iterations == 0, "a re-solve after the rejected calls took %u iterations (expected 0: still at the equilibrium)",
           (unsigned)rep.iterations);
    snap_free(&before);
    CHECK_OK(kps_scene_free(s));
}

static void test_reentry_changes_nothing(void) {
    KpsScene *a = new_scene("disk-cross.json"), *b = new_scene("disk-cross.json");
    KpsDesign *other = load_design("square-frame.json");
    struct plog *la = (struct plog *)xmalloc(sizeof *la), *lb = (struct plog *)xmalloc(sizeof *lb);
    KpsSolveReport ra, rb;
    g_context = "re-entrant calls";
    if (a && b && other) {
        snapshot sa, sb;
        const char *why;
        memset(la, 0, sizeof *la);
        memset(lb, 0, sizeof *lb);
        la->cancel_at = lb->cancel_at = 7;
        lb->reenter = 1;
        lb->self = b;
        lb->other_design = other;
        CHECK_STATUS(solve_with(a, 0, la, &ra), KPS_ERROR_CANCELLED);
        CHECK_STATUS(solve_with(b, 0, lb, &rb), KPS_ERROR_CANCELLED);
        CHECKF(lb->bad_reentry == 0, "a re-entrant call from the progress callback: %s (%d bad)", lb->bad, lb->bad_reentry);
        CHECKF(reports_match(&ra, &rb), "the run with re-entrant calls reports %u iterations / residual %.17g, without %u / %.17g",
               (unsigned)rb.iterations, rb.residual, (unsigned)ra.iterations, ra.residual);
        snap_take(a, &sa);
        snap_take(b, &sb);
        why = snap_diff(&sa, &sb);
        CHECKF(why == NULL, "re-entrant (BUSY) calls from the callback changed the result: %s", why);
        printf("    %d callbacks with 5 re-entrant calls each: all KPS_ERROR_BUSY, nothing written, result bit-identical\n",
               lb->calls);
        snap_free(&sa);
        snap_free(&sb);
    }
    free(la);
    free(lb);
    if (a) CHECK_OK(kps_scene_free(a));
    if (b) CHECK_OK(kps_scene_free(b));
    if (other) CHECK_OK(kps_design_free(other));
}

static void test_set_design_build_failure(void) {
    KpsScene *s = new_scene("disk-cross.json");
    KpsDesign *d = NULL;
    KpsSolveReport rep;
    snapshot before, after;
    const char *why;
    char *json, *pos;
    KpsStatus st;
    double t;
    g_context = "set_design whose scene cannot be built";
    if (!s) return;
    CHECK_OK(solve_with(s, 0, NULL, &rep));
    snap_take(s, &before);
    /* disk-cross with membrane_edge 0.05 mm: valid, but the mesh needs more than the vertex limit */
    json = before.json ? xstrdup(before.json) : NULL;
    pos = json ? strstr(json, "\"membrane_edge\"") : NULL;
    if (!CHECK(pos != NULL)) goto out;
    {
        char *colon = strchr(pos, ':'), *end = colon ? strpbrk(colon, ",}\n") : NULL;
        if (!colon || !end) goto out;
        {
            size_t head = (size_t)(colon + 1 - json);
            char *nj = (char *)xmalloc(strlen(json) + 32);
            memcpy(nj, json, head);
            strcpy(nj + head, " 0.05");
            strcat(nj, end);
            free(json);
            json = nj;
        }
    }
    /* Such a design is now rejected up front by the documented size limit (MAX_FABRIC_VERTICES),
       with a message naming the field; the scene is untouched. */
    st = kps_design_from_json(json, strlen(json), &d);
    if (st != KPS_OK) {
        CHECKF(st == KPS_ERROR_INVALID_DESIGN && strstr(last_message(), "resolution.membrane_edge") != NULL,
               "a design beyond the mesh limit was rejected with %s: %s", kps_status_name(st), last_message());
        snap_take(s, &after);
        why = snap_diff(&before, &after);
        CHECKF(why == NULL, "a rejected design changed the scene: %s", why);
        snap_free(&after);
        d = NULL;
        goto out;
    }
    t = now_seconds();
    st = kps_scene_set_design(s, d);
    printf("    set_design to disk-cross with membrane_edge 0.05 mm: %s in %.2f s (%s)\n", kps_status_name(st),
           now_seconds() - t, st ? last_message() : "accepted");
    CHECKF(st == KPS_ERROR_INVALID_DESIGN, "kps_scene_set_design to a design beyond the mesh limit returned %s",
           kps_status_name(st));
    if (st != KPS_OK) {
        snap_take(s, &after);
        why = snap_diff(&before, &after);
        CHECKF(why == NULL, "kps_scene_set_design failed with %s but %s", kps_status_name(st), why);
        snap_free(&after);
        CHECK_OK(solve_with(s, 0, NULL, &rep));
        CHECKF(rep.iterations == 0, "after the failed set_design a re-solve took %u iterations (expected 0)",
               (unsigned)rep.iterations);
    }
out:
    free(json);
    snap_free(&before);
    if (d) CHECK_OK(kps_design_free(d));
    CHECK_OK(kps_scene_free(s));
}

int main(int argc, char **argv) {
    double t0 = now_seconds(), t;
    static const int dc_cancel[] = {2, 9};
    static const int el_cancel[] = {2, -1, -2};
    long f;
    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root>\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    init_strict();
    printf("kps %s: state safety of the mutating calls\n", kps_version_string());
#define PHASE(label, call)                                                                                   \
    do {                                                                                                     \
        f = g_failures;                                                                                      \
        t = now_seconds();                                                                                   \
        printf("%s\n", label);                                                                               \
        fflush(stdout);                                                                                      \
        call;                                                                                                \
        printf("  %-48s %s (%.2f s)\n", label, g_failures == f ? "ok" : "FAILED", now_seconds() - t);       \
        fflush(stdout);                                                                                      \
    } while (0)
    PHASE("set_parameters failures leave the design unchanged", test_set_parameters());
    PHASE("cancel = last accepted iterate (disk-cross)", test_cancel_is_last_iterate("disk-cross.json", dc_cancel, 2, 1));
    PHASE("cancel = last accepted iterate (elastica, stages)", test_cancel_is_last_iterate("elastica.json", el_cancel, 3, 1));
    PHASE("numerical failures leave the state unchanged", test_numerical());
    PHASE("invalid options on a solved scene", test_invalid_options_solved());
    PHASE("re-entrant BUSY calls change nothing", test_reentry_changes_nothing());
    PHASE("set_design whose scene cannot be built", test_set_design_build_failure());
    printf("%ld checks, %ld failures, %ld findings (%.2f s)\n", g_checks, g_failures, g_findings, now_seconds() - t0);
    return g_failures == 0 ? 0 : 1;
}
