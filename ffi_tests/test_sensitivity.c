/*
 * C-ABI harness for sensitivity and design-space modes (docs/DESIGN.md §6): kps_scene_sensitivity,
 * kps_scene_modes, kps_modes_*.
 *
 * Usage: test_sensitivity <repo-root>   (KPS_QUICK=1: a sample of the S columns only)
 *
 * References, all independent of the quantity checked:
 *  - every column of S against a fourth-order central difference of equilibria re-solved through
 *    kps_design_set_parameters + kps_scene_set_design + kps_scene_solve, on the square frame and
 *    on disk-cross (junctions): ≤ 1e-5 relative (the bound);
 *  - modes: u_i = ΔX_i/σ_i orthonormal, ΔX_i = S Δp_i, Δp_i free of in-plane rigid motions of the
 *    control points, constraint vertices do not move (J S P Δp = 0, ≤ 1e-10 relative), a
 *    redundant constraint set works;
 *  - a step t along a mode matches the re-solved equilibrium to first order: the error shrinks
 *    as t² (ratio ≈ 4 per halving).
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include "kps.h"
#include "check.h"

#include <math.h>
#include <stdint.h>

static KpsDesign *design_with(const char *name, const char *constraints) {
    return design_with_field(name, "constraints", constraints);
}

static int solve_tight(KpsScene *s) {
    KpsSolveOptions o;
    KpsSolveReport r;
    kps_solve_options_default(&o);
    o.tolerance = 1e-11; /* the residual's round-off floor is ≈ 2e-12 on these designs */
    return CHECK_OK(kps_scene_solve(s, &o, &r)) && CHECK(r.stable);
}

static double *positions(KpsScene *s, size_t nv) {
    double *x = (double *)xmalloc(3 * nv * sizeof(double));
    CHECK_OK(kps_scene_positions(s, x, 3 * nv));
    return x;
}

static double norm(const double *v, size_t n) {
    double a = 0;
    size_t i;
    for (i = 0; i < n; i++) a += v[i] * v[i];
    return sqrt(a);
}

/* Every column (or a sample) of S against re-solved equilibria. */
static void check_columns(const char *name, int quick) {
    KpsDesign *d = design_with(name, NULL);
    KpsScene *a = NULL, *b = NULL;
    KpsSceneInfo info;
    size_t nv, np, j, i;
    double *S, *p0, *p, *xs[4], worst = 0;
    const double mult[4] = {2.0, 1.0, -1.0, -2.0};
    int m;
    g_context = name;
    if (!d || !CHECK_OK(kps_scene_new(d, &a)) || !CHECK_OK(kps_scene_info(a, &info))) return;
    nv = info.vertices;
    np = info.parameters;
    S = (double *)xmalloc(3 * nv * np * sizeof(double));
    /* Before any solve there is no equilibrium. */
    CHECK_STATUS(kps_scene_sensitivity(a, S, 3 * nv, np), KPS_ERROR_NOT_CONVERGED);
    CHECK_MSG("solve");
    if (!solve_tight(a)) return;
    CHECK_STATUS(kps_scene_sensitivity(a, S, 3 * nv + 1, np), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("rows");
    CHECK_STATUS(kps_scene_sensitivity(a, NULL, 3 * nv, np), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_sensitivity(NULL, S, 3 * nv, np), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_sensitivity((KpsScene *)(uintptr_t)0xBAD0, S, 3 * nv, np),
                 KPS_ERROR_INVALID_HANDLE);
    {
        double *x0 = positions(a, nv), *x1;
        if (!CHECK_OK(kps_scene_sensitivity(a, S, 3 * nv, np))) return;
        x1 = positions(a, nv);
        CHECK(memcmp(x0, x1, 3 * nv * sizeof(double)) == 0); /* a query changes nothing */
        free(x0);
        free(x1);
    }
    p0 = (double *)xmalloc(np * sizeof(double));
    p = (double *)xmalloc(np * sizeof(double));
    CHECK_OK(kps_design_get_parameters(d, p0, np));
    CHECK_OK(kps_scene_new(d, &b));
    solve_tight(b);
    for (j = 0; j < np; j++) {
        /* Warm re-solves to residual 1e-11 reproduce positions only to ≈ 2e-8 mm on the soft
           square frame, which at h = 1e-3 mm left errors up to 1.3e-5; h = 1e-2 mm with the
           fourth-order stencil keeps the truncation (∝ h⁴) and that noise (∝ 1/h) below 1e-6. */
        double h = 1e-2, rel, *fd;
        if (quick && j % 7 != 0) continue;
        for (m = 0; m < 4; m++) {
            KpsDesign *dc = NULL;
            memcpy(p, p0, np * sizeof(double));
            p[j] += mult[m] * h;
            CHECK_OK(kps_design_clone(d, &dc));
            CHECK_OK(kps_design_set_parameters(dc, p, np));
            CHECK_OK(kps_scene_set_design(b, dc));
            kps_design_free(dc);
            solve_tight(b);
            xs[m] = positions(b, nv);
        }
        fd = (double *)xmalloc(3 * nv * sizeof(double));
        for (i = 0; i < 3 * nv; i++)
            fd[i] = (-xs[0][i] + 8 * xs[1][i] - 8 * xs[2][i] + xs[3][i]) / (12 * h) - S[i + 3 * nv * j];
        rel = norm(fd, 3 * nv);
        for (i = 0; i < 3 * nv; i++) fd[i] = S[i + 3 * nv * j];
        rel /= norm(fd, 3 * nv) > 0 ? norm(fd, 3 * nv) : 1.0;
        if (rel > worst) worst = rel;
        if (!CHECK(rel <= 1e-5)) fprintf(stderr, "    %s: column %zu relative error %.3e\n", name, j, rel);
        for (m = 0; m < 4; m++) free(xs[m]);
        free(fd);
    }
    printf("%s: S (%zu × %zu) against re-solved equilibria, worst column error %.2e\n", name,
           3 * nv, np, worst);
    kps_scene_free(a);
    kps_scene_free(b);
    kps_design_free(d);
    free(S);
    free(p0);
    free(p);
}

/* Modes of the square frame with control points 0 and 2 constrained (given twice: redundant). */
static void check_modes(void) {
    KpsDesign *d = design_with("square-frame", "[{\"points\": [0, 2]}, {\"points\": [2]}]");
    KpsScene *s = NULL, *b = NULL;
    KpsModes *modes = NULL;
    KpsSceneInfo info;
    size_t nv, np, nq, k, i, j, r;
    double *S, *sig, *shape, *dp, *q, *x0, *u;
    uint32_t cv[2];
    g_context = "modes";
    if (!d || !CHECK_OK(kps_scene_new(d, &s)) || !CHECK_OK(kps_scene_info(s, &info))) return;
    nv = info.vertices;
    np = info.parameters;
    nq = np / 4;
    CHECK_STATUS(kps_scene_modes(s, 4, &modes), KPS_ERROR_NOT_CONVERGED);
    if (!solve_tight(s)) return;
    CHECK_STATUS(kps_scene_modes(s, 0, &modes), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_STATUS(kps_scene_modes(s, 4, NULL), KPS_ERROR_NULL_ARGUMENT);
    if (!CHECK_OK(kps_scene_modes(s, 6, &modes))) return;
    CHECK_OK(kps_modes_count(modes, &k));
    CHECK(k >= 1 && k <= 6);
    sig = (double *)xmalloc(k * sizeof(double));
    CHECK_STATUS(kps_modes_singular_values(modes, sig, k - 1), KPS_ERROR_BUFFER_TOO_SMALL);
    CHECK_OK(kps_modes_singular_values(modes, sig, k));
    for (i = 0; i < k; i++) CHECK(sig[i] > 0 && (i == 0 || sig[i] <= sig[i - 1]));
    S = (double *)xmalloc(3 * nv * np * sizeof(double));
    CHECK_OK(kps_scene_sensitivity(s, S, 3 * nv, np));
    shape = (double *)xmalloc(3 * nv * k * sizeof(double));
    dp = (double *)xmalloc(np * k * sizeof(double));
    q = (double *)xmalloc(np * sizeof(double));
    CHECK_OK(kps_design_get_parameters(d, q, np));
    CHECK_OK(kps_scene_control_point_vertex(s, 0, &cv[0]));
    CHECK_OK(kps_scene_control_point_vertex(s, 2, &cv[1]));
    CHECK_STATUS(kps_modes_shape(modes, k, shape, 3 * nv), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_STATUS(kps_modes_shape(modes, 0, shape, 3 * nv - 1), KPS_ERROR_BUFFER_TOO_SMALL);
    for (i = 0; i < k; i++) {
        double *xi = shape + 3 * nv * i, *pi = dp + np * i, err = 0, cx = 0, cy = 0, rig[3] = {0, 0, 0};
        CHECK_OK(kps_modes_shape(modes, i, xi, 3 * nv));
        CHECK_OK(kps_modes_parameters(modes, i, pi, np));
        /* ΔX = S Δp */
        for (r = 0; r < 3 * nv; r++) {
            double a = 0;
            for (j = 0; j < np; j++) a += S[r + 3 * nv * j] * pi[j];
            err += (a - xi[r]) * (a - xi[r]);
        }
        CHECK(sqrt(err) <= 1e-10 * norm(xi, 3 * nv));
        /* No rigid motion of q: Σ Δq = 0 and Σ (q − c) × Δq = 0. */
        for (j = 0; j < nq; j++) {
            cx += q[2 * j] / (double)nq;
            cy += q[2 * j + 1] / (double)nq;
        }
        for (j = 0; j < nq; j++) {
            rig[0] += pi[2 * j];
            rig[1] += pi[2 * j + 1];
            rig[2] += (q[2 * j] - cx) * pi[2 * j + 1] - (q[2 * j + 1] - cy) * pi[2 * j];
        }
        CHECK(fabs(rig[0]) <= 1e-10 * norm(pi, 2 * nq) * sqrt((double)nq));
        CHECK(fabs(rig[1]) <= 1e-10 * norm(pi, 2 * nq) * sqrt((double)nq));
        CHECK(fabs(rig[2]) <= 1e-10 * norm(pi, 2 * nq) * 200.0 * sqrt((double)nq));
        /* Constraint vertices stay: J S P Δp = 0. */
        for (j = 0; j < 2; j++)
            CHECK(norm(xi + 3 * cv[j], 3) <= 1e-10 * norm(xi, 3 * nv));
    }
    /* u_i = ΔX_i / σ_i orthonormal. */
    u = (double *)xmalloc(3 * nv * sizeof(double));
    for (i = 0; i < k; i++)
        for (j = 0; j <= i; j++) {
            double dot = 0;
            for (r = 0; r < 3 * nv; r++) dot += shape[3 * nv * i + r] * shape[3 * nv * j + r];
            dot /= sig[i] * sig[j];
            CHECK(fabs(dot - (i == j ? 1.0 : 0.0)) <= 1e-8);
        }
    printf("modes: %zu modes, σ₀ = %.4e, σ_%zu = %.4e\n", k, sig[0], k - 1, sig[k - 1]);

    /* A step t along mode 0 vs the re-solved equilibrium: error = O(t²). */
    x0 = positions(s, nv);
    CHECK_OK(kps_scene_new(d, &b));
    solve_tight(b);
    {
        double t0, e[3], *p = (double *)xmalloc(np * sizeof(double));
        double smax = 0;
        int l;
        for (r = 0; r < 3 * nv; r++) smax = fabs(shape[r]) > smax ? fabs(shape[r]) : smax;
        t0 = 2.0 / smax; /* a 2 mm largest first-order displacement */
        for (l = 0; l < 3; l++) {
            double t = t0 / (double)(1 << l), *x, acc = 0;
            KpsDesign *dc = NULL;
            for (j = 0; j < np; j++) p[j] = q[j] + t * dp[j];
            CHECK_OK(kps_design_clone(d, &dc));
            CHECK_OK(kps_design_set_parameters(dc, p, np));
            CHECK_OK(kps_scene_set_design(b, dc));
            kps_design_free(dc);
            solve_tight(b);
            x = positions(b, nv);
            for (r = 0; r < 3 * nv; r++) {
                double dlt = x[r] - x0[r] - t * shape[r];
                acc += dlt * dlt;
            }
            e[l] = sqrt(acc);
            free(x);
        }
        printf("mode 0 step: errors %.3e %.3e %.3e (ratios %.2f %.2f; first-order step %.3e)\n",
               e[0], e[1], e[2], e[0] / e[1], e[1] / e[2], t0 * norm(shape, 3 * nv));
        /* Second order: the ratio tends to 4; 3 … 5 allows the O(t³) term at these steps. */
        CHECK(e[0] / e[1] > 3.0 && e[0] / e[1] < 5.0);
        CHECK(e[1] / e[2] > 3.0 && e[1] / e[2] < 5.0);
        CHECK(e[0] < 0.1 * t0 * norm(shape, 3 * nv));
        free(p);
    }
    CHECK_OK(kps_modes_free(modes));
    CHECK_STATUS(kps_modes_count(modes, &k), KPS_ERROR_INVALID_HANDLE);
    CHECK_OK(kps_modes_free(NULL));
    kps_scene_free(s);
    kps_scene_free(b);
    kps_design_free(d);
    free(S);
    free(sig);
    free(shape);
    free(dp);
    free(q);
    free(x0);
    free(u);
}

int main(int argc, char **argv) {
    const char *quick = getenv("KPS_QUICK");
    int q = quick && strcmp(quick, "0") != 0;
    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root>\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    check_columns("square-frame", q);
    check_columns("disk-cross", q);
    check_modes();
    return check_summary();
}
