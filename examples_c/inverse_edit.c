/*
 * Inverse design through the C API (docs/DESIGN.md §7): drag a corner of a design up and let kps
 * find the design that deploys to it.
 *
 * Usage: inverse_edit <design.json> <out-dir> [dz-mm] [control-point]
 *
 * Solves the design and sets a goal over all vertices: those around the control point (default 2,
 * a corner of the square frame) move up by dz (default 10 mm) with soft weights w = 1 − d/r
 * (r = 30% of the layout diameter); every other vertex should stay where it is, with weight 0.2
 * (eq. 7 leaves vertices of weight 0 free, and the minimum-norm parameter change then moves them
 * far). Then the first-order target (eq. 7) and the nonlinear result (eq. 8), with both reports. Writes before.obj, target.obj, after.obj and
 * inverse_edit.png (before | target | result, coloured by the distance from "before").
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include "kps.h"
#include "render.h"

static int fail(const char *what, KpsStatus st) {
    char msg[2048];
    kps_last_error_message(msg, sizeof msg);
    fprintf(stderr, "%s failed: %s: %s\n", what, kps_status_name((int32_t)st), msg);
    return 1;
}

#define TRY(call)                                                                                 \
    do {                                                                                          \
        KpsStatus st_ = (call);                                                                   \
        if (st_ != KPS_OK) return fail(#call, st_);                                               \
    } while (0)

static int32_t on_progress(uint32_t iteration, double objective, void *user) {
    (void)user;
    printf("  SQP iteration %u: objective %.6e mm²\n", iteration, objective);
    return 0;
}

int main(int argc, char **argv) {
    KpsDesign *d = NULL, *result = NULL;
    KpsScene *s = NULL;
    KpsEdit *e = NULL;
    KpsSceneInfo info;
    KpsSolveReport sr;
    KpsTargetReport tr;
    KpsResultOptions ro;
    KpsResultReport rr;
    double dz = 10.0, *x0, *xt, *x1, *xy, *col, diam = 0, r, c[3] = {0, 0, 0}, scale, lo[3], hi[3];
    double move[3] = {0, 0, 0};
    uint32_t cp = 2, corner, *sel, *tri;
    double *w;
    size_t nv, nt, n = 0, i, k;
    char path[4096];
    const int pw = 360, ph = 300;
    if (argc < 3) {
        fprintf(stderr, "usage: %s <design.json> <out-dir> [dz-mm] [control-point]\n", argv[0]);
        return 2;
    }
    if (argc > 3) dz = strtod(argv[3], NULL);
    if (argc > 4) cp = (uint32_t)strtoul(argv[4], NULL, 10);
    move[2] = dz;
    TRY(kps_design_from_file(argv[1], &d));
    TRY(kps_scene_new(d, &s));
    TRY(kps_scene_info(s, &info));
    TRY(kps_scene_solve(s, NULL, &sr));
    printf("equilibrium: %u iterations, %.2f s\n", sr.iterations, sr.seconds);
    nv = info.vertices;
    nt = info.triangles;
    x0 = (double *)xmalloc(3 * nv * sizeof(double));
    xt = (double *)xmalloc(3 * nv * sizeof(double));
    x1 = (double *)xmalloc(3 * nv * sizeof(double));
    xy = (double *)xmalloc(2 * nv * sizeof(double));
    col = (double *)xmalloc(nv * sizeof(double));
    tri = (uint32_t *)xmalloc((3 * nt + 1) * sizeof(uint32_t));
    sel = (uint32_t *)xmalloc(nv * sizeof(uint32_t));
    w = (double *)xmalloc(nv * sizeof(double));
    TRY(kps_scene_positions(s, x0, 3 * nv));
    TRY(kps_scene_layout_positions(s, xy, 2 * nv));
    if (nt) TRY(kps_scene_triangles(s, tri, 3 * nt));
    TRY(kps_scene_control_point_vertex(s, cp, &corner));
    for (k = 0; k < 3; k++) {
        lo[k] = 1e300;
        hi[k] = -1e300;
    }
    for (i = 0; i < nv; i++)
        for (k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], x0[3 * i + k]);
            hi[k] = fmax(hi[k], x0[3 * i + k]);
        }
    diam = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                (hi[2] - lo[2]) * (hi[2] - lo[2]));
    r = 0.3 * diam;
    {
        double *goal = (double *)xmalloc(3 * nv * sizeof(double));
        /* The goal: a soft region around the corner (weights 1 - d/r), lifted. The rest is
           not in the goal; the result keeps it in place with KpsResultOptions.rest_weight. */
        for (i = 0; i < nv; i++) {
            double dx = xy[2 * i] - xy[2 * corner], dy = xy[2 * i + 1] - xy[2 * corner + 1];
            double dd = sqrt(dx * dx + dy * dy);
            if (dd < r) {
                sel[n] = (uint32_t)i;
                w[n] = 1.0 - dd / r;
                for (k = 0; k < 3; k++) goal[3 * n + k] = x0[3 * i + k];
                goal[3 * n + 2] += move[2];
                n++;
            }
        }
        printf("drag: %zu vertices around control point %u (vertex %u) up by %.1f mm\n", n, cp, corner, dz);
        TRY(kps_edit_new(s, &e));
        TRY(kps_edit_set_goal(e, sel, goal, w, n));
        free(goal);
    }
    TRY(kps_edit_target(e, xt, 3 * nv, &tr));
    printf("target (eq. 7): goal distance %.3f -> %.3f mm predicted (%.0f %% closed, step %.2f%s%s), "
           "force %.3e N (residual %.2e), %.2f ms + force %.2f ms\n",
           tr.initial_error, tr.predicted_error, 100 * tr.goal_fraction, tr.step_fraction,
           (tr.limits & KPS_TARGET_LIMIT_TRUST_REGION) ? ", trust region" : "",
           (tr.limits & KPS_TARGET_LIMIT_INVALID_DESIGN) ? ", design validity" : "", tr.force_norm,
           tr.force_residual, 1e3 * tr.seconds, 1e3 * tr.force_seconds);
    {
        size_t np = info.parameters, j;
        double *p0 = (double *)xmalloc(np * sizeof(double)), *p1 = (double *)xmalloc(np * sizeof(double));
        double dq = 0, dw = 0;
        TRY(kps_design_get_parameters(d, p0, np));
        TRY(kps_edit_target_parameters(e, p1, np));
        for (j = 0; j < np; j++) {
            if (j < np / 2) dq = fmax(dq, fabs(p1[j] - p0[j]));
            else dw = fmax(dw, fabs(p1[j] - p0[j]));
        }
        printf("target parameters: largest control-point change %.3f mm, largest width change %.3f mm\n", dq, dw);
        free(p0);
        free(p1);
    }
    memset(&rr, 0, sizeof rr);
    TRY(kps_result_options_default(&ro));
    ro.progress = on_progress;
    ro.rest_weight = 0.04; /* keep the rest where it is, at 0.2² of a fully selected vertex */
    {
        KpsStatus st = kps_edit_result(e, &ro, &rr);
        printf("result (eq. 8): %s — goal distance %.3f -> %.3f mm (%.0f %% closed), %u iterations, "
               "%u equilibrium solves, %.2f s, stable %d\n",
               kps_status_name((int32_t)st), rr.goal_distance_before, rr.goal_distance_after,
               100 * rr.goal_fraction, rr.iterations, rr.solves, rr.seconds, (int)rr.stable);
        if (st != KPS_OK) {
            char msg[512];
            kps_last_error_message(msg, sizeof msg);
            printf("  (%s)\n", msg);
        }
        if (st != KPS_OK && st != KPS_ERROR_NOT_CONVERGED) return fail("kps_edit_result", st);
    }
    TRY(kps_scene_positions(s, x1, 3 * nv));
    {
        /* Height of the corner above the mean height (frame-independent for a lift). */
        double m0 = 0, mt = 0, m1 = 0;
        for (i = 0; i < nv; i++) {
            m0 += x0[3 * i + 2] / (double)nv;
            mt += xt[3 * i + 2] / (double)nv;
            m1 += x1[3 * i + 2] / (double)nv;
        }
        printf("corner height above the mean: before %.3f mm, target %.3f mm, result %.3f mm\n",
               x0[3 * corner + 2] - m0, xt[3 * corner + 2] - mt, x1[3 * corner + 2] - m1);
    }
    snprintf(path, sizeof path, "%s/before.obj", argv[2]);
    if (write_obj(path, x0, nv, tri, nt, s, info.rods)) return 1;
    snprintf(path, sizeof path, "%s/target.obj", argv[2]);
    if (write_obj(path, xt, nv, tri, nt, s, info.rods)) return 1;
    snprintf(path, sizeof path, "%s/after.obj", argv[2]);
    if (write_obj(path, x1, nv, tri, nt, s, info.rods)) return 1;
    {
        Canvas cv = canvas_new(3, pw, ph);
        double *ys[3] = {x0, xt, x1}, dmax = 1e-12;
        int p;
        for (k = 0; k < 3; k++) c[k] = 0.5 * (lo[k] + hi[k]);
        scale = 0.8 * pw / diam;
        for (p = 0; p < 3; p++)
            for (i = 0; i < nv; i++) {
                double a = 0;
                for (k = 0; k < 3; k++) a += (ys[p][3 * i + k] - x0[3 * i + k]) * (ys[p][3 * i + k] - x0[3 * i + k]);
                dmax = fmax(dmax, sqrt(a));
            }
        for (p = 0; p < 3; p++) {
            for (i = 0; i < nv; i++) {
                double a = 0;
                for (k = 0; k < 3; k++) a += (ys[p][3 * i + k] - x0[3 * i + k]) * (ys[p][3 * i + k] - x0[3 * i + k]);
                col[i] = sqrt(a) / dmax;
            }
            if (render_panel(&cv, p, ys[p], col, tri, nt, s, info.rods, c, scale)) return 1;
        }
        snprintf(path, sizeof path, "%s/inverse_edit.png", argv[2]);
        if (write_png(path, cv.rgb, cv.w, cv.h)) return 1;
        free(cv.rgb);
        free(cv.depth);
    }
    printf("wrote %s/{before,target,after}.obj and inverse_edit.png\n", argv[2]);
    TRY(kps_scene_get_design(s, &result));
    kps_design_free(result);
    kps_edit_free(e);
    kps_scene_free(s);
    kps_design_free(d);
    free(x0);
    free(xt);
    free(x1);
    free(xy);
    free(col);
    free(tri);
    free(sel);
    free(w);
    return 0;
}
