/*
 * C-ABI harness for inverse design (docs/DESIGN.md §7): kps_edit_new / set_goal / goal helpers /
 * target / target_parameters / result / free.
 *
 * Usage: test_inverse <repo-root>
 *
 * References:
 *  - a feasible goal — the equilibrium of a known perturbed design, computed by a forward edit
 *    of a second scene — is recovered by target + result in shape to 1e-6 relative to the edit
 *    and in parameters (square frame pinned at one corner, so the frame is physical and shapes
 *    compare directly);
 *  - an infeasible drag of a rim point (kps_edit_goal_translate) gets a first-order target whose
 *    force indicator grows with the drag;
 *  - the result's objective never increases (progress callback), widths stay within bounds,
 *    a cancel leaves the scene exactly as it was;
 *  - argument errors name the field; a freed scene is detected.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include "kps.h"
#include "check.h"

#include <math.h>
#include <stdint.h>

static KpsDesign *design_with(const char *name, const char *anchors) {
    return design_with_field(name, "anchors", anchors);
}

static int solve(KpsScene *s) {
    KpsSolveReport r;
    return CHECK_OK(kps_scene_solve(s, NULL, &r)) && CHECK(r.stable);
}

/* The reference equilibrium: tight, since the comparison is at 1e-6 of the edit. */
static int solve_tight(KpsScene *s) {
    KpsSolveOptions o;
    KpsSolveReport r;
    kps_solve_options_default(&o);
    o.tolerance = 1e-11;
    return CHECK_OK(kps_scene_solve(s, &o, &r)) && CHECK(r.stable);
}

static double *positions(KpsScene *s, size_t nv) {
    double *x = (double *)xmalloc(3 * nv * sizeof(double));
    CHECK_OK(kps_scene_positions(s, x, 3 * nv));
    return x;
}

static double dist(const double *a, const double *b, size_t n) {
    double s = 0;
    size_t i;
    for (i = 0; i < n; i++) s += (a[i] - b[i]) * (a[i] - b[i]);
    return sqrt(s);
}

typedef struct {
    int calls;
    int cancel_at; /* -1: never */
    double last;
    int increased;
} Progress;

static int32_t on_progress(uint32_t iteration, double objective, void *user) {
    Progress *p = (Progress *)user;
    (void)iteration;
    if (p->calls > 0 && objective > p->last) p->increased = 1;
    p->last = objective;
    p->calls++;
    return p->cancel_at >= 0 && p->calls > p->cancel_at;
}

static void feasible_goal(void) {
    /* Pinned at control point 0: the frame is physical. */
    KpsDesign *d = design_with("square-frame", "[{\"points\": [0]}]"), *d1 = NULL;
    KpsScene *a = NULL, *b = NULL;
    KpsEdit *e = NULL;
    KpsSceneInfo info;
    KpsTargetReport tr;
    KpsResultOptions ro;
    KpsResultReport rr;
    Progress prog = {0, -1, 0.0, 0};
    size_t nv, np, nq, i;
    double *p0, *p1, *x0, *x1, *xs, *x, *pt, *pr, edit, err;
    uint32_t *all;
    double *w;
    g_context = "feasible goal";
    if (!d || !CHECK_OK(kps_scene_new(d, &a)) || !solve(a)) return;
    CHECK_OK(kps_scene_info(a, &info));
    nv = info.vertices;
    np = info.parameters;
    nq = np / 4;
    p0 = (double *)xmalloc(np * sizeof(double));
    p1 = (double *)xmalloc(np * sizeof(double));
    CHECK_OK(kps_design_get_parameters(d, p0, np));
    memcpy(p1, p0, np * sizeof(double));
    p1[4] += 2.0; /* control point 2 by (+2, −1.5) mm, w_n of control point 1 + 0.05 mm */
    p1[5] -= 1.5;
    p1[2 * nq + 1] += 0.05;
    CHECK_OK(kps_design_clone(d, &d1));
    CHECK_OK(kps_design_set_parameters(d1, p1, np));
    CHECK_OK(kps_scene_new(d, &b));
    solve(b);
    CHECK_OK(kps_scene_set_design(b, d1));
    solve_tight(b);
    x0 = positions(a, nv);
    x1 = positions(b, nv);
    edit = dist(x1, x0, 3 * nv);

    CHECK_STATUS(kps_edit_new(a, NULL), KPS_ERROR_NULL_ARGUMENT);
    if (!CHECK_OK(kps_edit_new(a, &e))) return;
    xs = (double *)xmalloc(3 * nv * sizeof(double));
    CHECK_STATUS(kps_edit_target(e, xs, 3 * nv, &tr), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("goal");
    CHECK_STATUS(kps_edit_result(e, NULL, &rr), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("target");
    all = (uint32_t *)xmalloc(nv * sizeof(uint32_t));
    w = (double *)xmalloc(nv * sizeof(double));
    for (i = 0; i < nv; i++) {
        all[i] = (uint32_t)i;
        w[i] = 1.0;
    }
    /* Argument errors name the field and leave the goal unset. */
    all[3] = (uint32_t)nv;
    CHECK_STATUS(kps_edit_set_goal(e, all, x1, w, nv), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("vertices[3]");
    all[3] = 2;
    CHECK_STATUS(kps_edit_set_goal(e, all, x1, w, nv), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("twice");
    all[3] = 3;
    w[7] = 1.5;
    CHECK_STATUS(kps_edit_set_goal(e, all, x1, w, nv), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("weights[7]");
    w[7] = 1.0;
    CHECK_STATUS(kps_edit_set_goal(e, all, NULL, w, nv), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_edit_target(e, xs, 3 * nv, &tr), KPS_ERROR_INVALID_ARGUMENT);

    CHECK_OK(kps_edit_set_goal(e, all, x1, w, nv));
    CHECK_STATUS(kps_edit_target(e, xs, 3 * nv - 1, &tr), KPS_ERROR_BUFFER_TOO_SMALL);
    CHECK_OK(kps_edit_target(e, xs, 3 * nv, &tr));
    /* First order: the target is much closer to the goal than the start is. */
    CHECK(tr.predicted_error < 0.05 * edit);
    CHECK(fabs(tr.predicted_error - dist(xs, x1, 3 * nv)) <= 1e-9 * edit);
    CHECK(tr.force_norm > 0 && tr.force_residual > 0);
    printf("feasible goal: edit %.3e mm, target predicted error %.3e (%.2f ms), force %.3e N / %.2e\n",
           edit, tr.predicted_error, 1e3 * tr.seconds, tr.force_norm, tr.force_residual);
    pt = (double *)xmalloc(np * sizeof(double));
    CHECK_STATUS(kps_edit_target_parameters(e, pt, np - 1), KPS_ERROR_BUFFER_TOO_SMALL);
    CHECK_OK(kps_edit_target_parameters(e, pt, np));

    CHECK_OK(kps_result_options_default(&ro));
    ro.goal_blend = 1.0;
    ro.progress = on_progress;
    ro.user_data = &prog;
    CHECK_OK(kps_edit_result(e, &ro, &rr));
    CHECK(rr.status == KPS_OK && rr.stable && rr.objective < rr.initial_objective);
    CHECK(!prog.increased);
    x = positions(a, nv);
    err = dist(x, x1, 3 * nv);
    printf("result: %u iterations, %u solves, objective %.3e -> %.3e, %.2f s, shape error %.3e (relative %.2e)\n",
           rr.iterations, rr.solves, rr.initial_objective, rr.objective, rr.seconds, err, err / edit);
    CHECK(err <= 1e-6 * edit);
    {
        KpsDesign *res = NULL;
        double lo_hi[2] = {0.1, 5.0}; /* the square frame's width_bounds */
        pr = (double *)xmalloc(np * sizeof(double));
        CHECK_OK(kps_scene_get_design(a, &res));
        CHECK_OK(kps_design_get_parameters(res, pr, np));
        for (i = 0; i < np; i++) {
            if (i >= 2 * nq) CHECK(pr[i] >= lo_hi[0] && pr[i] <= lo_hi[1]);
            CHECK(fabs(pr[i] - p1[i]) <= 1e-4); /* identifiable: pinned frame, 16 parameters */
        }
        kps_design_free(res);
        free(pr);
    }
    CHECK_OK(kps_edit_free(e));
    CHECK_OK(kps_edit_free(NULL));
    kps_scene_free(a);
    kps_scene_free(b);
    kps_design_free(d);
    kps_design_free(d1);
    free(p0);
    free(p1);
    free(x0);
    free(x1);
    free(xs);
    free(x);
    free(pt);
    free(all);
    free(w);
}

static void infeasible_drag_and_cancel(void) {
    KpsDesign *d = design_with("disk-cross", NULL);
    KpsScene *s = NULL;
    KpsEdit *e = NULL;
    KpsSceneInfo info;
    KpsTargetReport tr;
    KpsResultOptions ro;
    KpsResultReport rr;
    Progress prog = {0, 0, 0.0, 0};
    uint32_t v;
    double weight = 1.0, last = 0, last_step = 1.0, first_limited = 0, dz[3] = {0, 0, 0}, *xs, *before, *after;
    const double drags[3] = {2.0, 5.0, 10.0};
    char json0[1 << 16], json1[1 << 16];
    size_t len, nv;
    int k;
    g_context = "infeasible drag";
    if (!d || !CHECK_OK(kps_scene_new(d, &s))) return;
    CHECK_STATUS(kps_edit_new(s, &e), KPS_ERROR_NOT_CONVERGED); /* no equilibrium yet */
    if (!solve(s) || !CHECK_OK(kps_edit_new(s, &e))) return;
    CHECK_OK(kps_scene_info(s, &info));
    nv = info.vertices;
    CHECK_OK(kps_scene_control_point_vertex(s, 0, &v));
    xs = (double *)xmalloc(3 * nv * sizeof(double));
    for (k = 0; k < 3; k++) {
        dz[2] = drags[k];
        CHECK_OK(kps_edit_goal_translate(e, &v, &weight, 1, dz));
        CHECK_OK(kps_edit_target(e, xs, 3 * nv, &tr));
        printf("drag %.0f mm: force %.3e N (residual %.2e), predicted error %.2e mm, step %.3f (limits %u), "
               "%.2f ms\n",
               drags[k], tr.force_norm, tr.force_residual, tr.predicted_error, tr.step_fraction, tr.limits,
               1e3 * tr.seconds);
        /* The force grows with the drag until the target's trust region holds the step on its
           boundary; from then on the force stays there and the step fraction falls. */
        if (tr.limits == 0) {
            CHECK(tr.force_norm > last && tr.step_fraction == 1.0 && first_limited == 0);
        } else {
            if (first_limited == 0) first_limited = tr.force_norm;
            CHECK(fabs(tr.force_norm - first_limited) <= 0.1 * first_limited);
            CHECK(tr.step_fraction < last_step);
            CHECK(tr.limits & KPS_TARGET_LIMIT_TRUST_REGION);
        }
        last = tr.force_norm;
        last_step = tr.step_fraction;
    }
    {
        double axis[3] = {1, 0, 0}, pivot[3] = {0, 0, 0};
        CHECK_OK(kps_edit_goal_rotate(e, &v, &weight, 1, axis, pivot, 0.05));
        CHECK_OK(kps_edit_goal_scale(e, &v, &weight, 1, pivot, 1.02));
        axis[0] = 0;
        CHECK_STATUS(kps_edit_goal_rotate(e, &v, &weight, 1, axis, pivot, 0.05), KPS_ERROR_INVALID_ARGUMENT);
        CHECK_OK(kps_edit_goal_translate(e, &v, &weight, 1, dz));
    }
    /* Cancel at the first callback: the scene is exactly as before. */
    before = positions(s, nv);
    {
        KpsDesign *cur = NULL;
        CHECK_OK(kps_scene_get_design(s, &cur));
        CHECK_OK(kps_design_to_json(cur, json0, sizeof json0, &len));
        kps_design_free(cur);
    }
    CHECK_OK(kps_edit_target(e, xs, 3 * nv, &tr));
    CHECK_OK(kps_result_options_default(&ro));
    ro.progress = on_progress;
    ro.user_data = &prog;
    CHECK_STATUS(kps_edit_result(e, &ro, &rr), KPS_ERROR_CANCELLED);
    CHECK(rr.status == KPS_ERROR_CANCELLED && rr.iterations == 0);
    after = positions(s, nv);
    CHECK(memcmp(before, after, 3 * nv * sizeof(double)) == 0);
    {
        KpsDesign *cur = NULL;
        CHECK_OK(kps_scene_get_design(s, &cur));
        CHECK_OK(kps_design_to_json(cur, json1, sizeof json1, &len));
        kps_design_free(cur);
        CHECK(strcmp(json0, json1) == 0);
    }
    ro.goal_blend = 2.0;
    CHECK_STATUS(kps_edit_result(e, &ro, &rr), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("goal_blend");
    /* A freed scene is detected. */
    kps_scene_free(s);
    CHECK_STATUS(kps_edit_target(e, xs, 3 * nv, &tr), KPS_ERROR_INVALID_HANDLE);
    CHECK_OK(kps_edit_free(e));
    CHECK_STATUS(kps_edit_free(e), KPS_ERROR_INVALID_HANDLE);
    kps_design_free(d);
    free(xs);
    free(before);
    free(after);
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root>\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    feasible_goal();
    infeasible_drag_and_cancel();
    return check_summary();
}
