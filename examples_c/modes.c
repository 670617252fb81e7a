/*
 * Dominant design-space modes of a design (docs/DESIGN.md §6) through the C API.
 *
 * Usage: modes <design.json> <out-dir> [k]
 *
 * Solves the design to equilibrium, computes its k (default 4) dominant modes with
 * kps_scene_modes and writes, for each mode i:
 *   <out-dir>/mode<i>_plus.obj, mode<i>_minus.obj   the shape x ± a·ΔX_i (a: largest vertex
 *                                                   displacement = 5% of the design diameter)
 * and <out-dir>/modes.png: one panel per mode (x + a·ΔX_i, shaded, coloured by |ΔX_i|).
 * Prints the singular values and the largest parameter changes of each mode.
 *
 * The PNG is written by a small self-contained encoder (stored deflate blocks), so the example
 * needs nothing beyond libkps and libm.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include "kps.h"
#include "render.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

int main(int argc, char **argv) {
    KpsDesign *d = NULL;
    KpsScene *s = NULL;
    KpsModes *m = NULL;
    KpsSceneInfo info;
    KpsSolveOptions o;
    KpsSolveReport r;
    size_t k = 4, nm = 0, nv, nt, np, i, j;
    double *x, *shape, *sig, *dp, lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300}, diam;
    uint32_t *tri;
    const int pw = 360, ph = 300;
    char path[4096];
    if (argc < 3) {
        fprintf(stderr, "usage: %s <design.json> <out-dir> [k]\n", argv[0]);
        return 2;
    }
    if (argc > 3) k = (size_t)strtoul(argv[3], NULL, 10);
    TRY(kps_design_from_file(argv[1], &d));
    TRY(kps_scene_new(d, &s));
    TRY(kps_scene_info(s, &info));
    TRY(kps_solve_options_default(&o));
    TRY(kps_scene_solve(s, &o, &r));
    printf("equilibrium: %u iterations, residual %.2e, stable %d, %.2f s\n", r.iterations, r.residual,
           (int)r.stable, r.seconds);
    TRY(kps_scene_modes(s, k, &m));
    TRY(kps_modes_count(m, &nm));
    nv = info.vertices;
    nt = info.triangles;
    np = info.parameters;
    x = (double *)xmalloc(3 * nv * sizeof(double));
    shape = (double *)xmalloc(3 * nv * sizeof(double));
    sig = (double *)xmalloc(nm * sizeof(double));
    dp = (double *)xmalloc(np * sizeof(double));
    tri = (uint32_t *)xmalloc(3 * nt * sizeof(uint32_t));
    TRY(kps_scene_positions(s, x, 3 * nv));
    if (nt) TRY(kps_scene_triangles(s, tri, 3 * nt));
    TRY(kps_modes_singular_values(m, sig, nm));
    for (i = 0; i < nv; i++)
        for (j = 0; j < 3; j++) {
            lo[j] = fmin(lo[j], x[3 * i + j]);
            hi[j] = fmax(hi[j], x[3 * i + j]);
        }
    diam = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                (hi[2] - lo[2]) * (hi[2] - lo[2]));
    {
        Canvas cv = canvas_new((int)nm, pw, ph);
        double c[3] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
        double scale = 0.8 * pw / diam;
        for (i = 0; i < nm; i++) {
            double smax = 0, a, *y = (double *)xmalloc(3 * nv * sizeof(double)), *mag;
            size_t big[3] = {0, 0, 0}, q;
            TRY(kps_modes_shape(m, i, shape, 3 * nv));
            TRY(kps_modes_parameters(m, i, dp, np));
            mag = (double *)xmalloc(nv * sizeof(double));
            for (j = 0; j < nv; j++) {
                mag[j] = sqrt(shape[3 * j] * shape[3 * j] + shape[3 * j + 1] * shape[3 * j + 1] +
                              shape[3 * j + 2] * shape[3 * j + 2]);
                smax = fmax(smax, mag[j]);
            }
            a = 0.05 * diam / smax;
            for (q = 0; q < 2; q++) {
                double sign = q == 0 ? 1.0 : -1.0;
                for (j = 0; j < 3 * nv; j++) y[j] = x[j] + sign * a * shape[j];
                snprintf(path, sizeof path, "%s/mode%zu_%s.obj", argv[2], i, q == 0 ? "plus" : "minus");
                if (write_obj(path, y, nv, tri, nt, s, info.rods)) return 1;
            }
            /* the three largest parameter changes */
            for (j = 0; j < np; j++) {
                if (fabs(dp[j]) > fabs(dp[big[0]])) {
                    big[2] = big[1];
                    big[1] = big[0];
                    big[0] = j;
                } else if (fabs(dp[j]) > fabs(dp[big[1]])) {
                    big[2] = big[1];
                    big[1] = j;
                } else if (fabs(dp[j]) > fabs(dp[big[2]])) {
                    big[2] = j;
                }
            }
            printf("mode %zu: sigma %.4e, amplitude %.3g; largest parameter changes:", i, sig[i], a);
            for (q = 0; q < 3 && q < np; q++) printf(" p[%zu] %+.3g", big[q], a * dp[big[q]]);
            printf("\n");
            /* panel i: x + a·ΔX, coloured by |ΔX| */
            for (j = 0; j < 3 * nv; j++) y[j] = x[j] + a * shape[j];
            for (j = 0; j < nv; j++) mag[j] /= smax;
            if (render_panel(&cv, (int)i, y, mag, tri, nt, s, info.rods, c, scale)) return 1;
            free(mag);
            free(y);
        }
        snprintf(path, sizeof path, "%s/modes.png", argv[2]);
        if (write_png(path, cv.rgb, cv.w, cv.h)) return 1;
        printf("wrote %s (%zu panels) and mode*_plus/minus.obj\n", path, nm);
        free(cv.rgb);
        free(cv.depth);
    }
    kps_modes_free(m);
    kps_scene_free(s);
    kps_design_free(d);
    free(x);
    free(shape);
    free(sig);
    free(dp);
    free(tri);
    return 0;
}
