/* Deploy a bundled design through the C API: load, mesh, solve for static equilibrium,
 * report stability, write the deployed shape (OBJ, PLY), the print layout (SVG) and a preview
 * picture (deployed.png: the shape coloured by height, labelled with the design, its size and
 * the solve).
 *   usage: deploy DESIGN.json OUTDIR
 */
#include <kps.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render.h"

/* The preview: one oblique view of the deployed shape (triangles shaded and coloured by height,
   rods dark), two label lines at the top. lo/hi: the shape's bounding box. */
static int write_preview(KpsScene *scene, const KpsSceneInfo *info, const double *xyz, const double *lo,
                         const double *hi, const char *design_path, const KpsSolveReport *rep, KpsStatus st,
                         const char *path) {
    const int pw = 720, ph = 540, px = 3;
    size_t nv = info->vertices, nt = info->triangles, i;
    uint32_t *tri = (uint32_t *)xmalloc((3 * nt + 1) * sizeof(uint32_t));
    double *col = (double *)xmalloc((nv + 1) * sizeof(double)), c[3], diam = 0;
    const char *name = strrchr(design_path, '/');
    char line[256];
    Canvas cv = canvas_new(1, pw, ph);
    int k, bad = 0;
    name = name ? name + 1 : design_path;
    if (nt && kps_scene_triangles(scene, tri, 3 * nt) != KPS_OK) bad = 1;
    for (k = 0; k < 3; k++) {
        c[k] = 0.5 * (lo[k] + hi[k]);
        diam += (hi[k] - lo[k]) * (hi[k] - lo[k]);
    }
    diam = sqrt(diam);
    for (i = 0; i < nv; i++) col[i] = hi[2] > lo[2] ? (xyz[3 * i + 2] - lo[2]) / (hi[2] - lo[2]) : 0.5;
    if (!bad) bad = render_panel(&cv, 0, xyz, col, tri, nt, scene, info->rods, c, 0.75 * pw / fmax(diam, 1e-9));
    if (!bad) {
        snprintf(line, sizeof line, "%s: %zu vertices, %zu rods", name, nv, info->rods);
        draw_text(&cv, 12, 12, px, line);
        snprintf(line, sizeof line, "%s, %u iterations, %.2f s, height %.1f mm%s", kps_status_name(st),
                 rep->iterations, rep->seconds, hi[2] - lo[2], rep->stable ? ", stable" : ", not stable");
        draw_text(&cv, 12, 12 + 7 * px, px, line);
        bad = write_png(path, cv.rgb, cv.w, cv.h);
    }
    free(cv.rgb);
    free(cv.depth);
    free(col);
    free(tri);
    return bad;
}

static int fail(const char *what, KpsStatus st) {
    char msg[1024];
    kps_last_error_message(msg, sizeof msg);
    fprintf(stderr, "%s failed: %s: %s\n", what, kps_status_name(st), msg);
    return 1;
}

/* Progress with the phase and a fraction-done estimate (never decreasing: a host's bar). A line
   per 10 % and per change of phase; non-zero would cancel. */
static int32_t progress(const KpsProgress *p, void *user_data) {
    static const char *const phase[] = {"coarse mesh", "support stage", "final mesh"};
    int *last = (int *)user_data;
    int tenth = (int)(10.0 * p->fraction);
    int key = (int)(p->phase * 1000 + p->level * 100) + tenth;
    if (key != *last) {
        *last = key;
        fprintf(stderr, "    %3.0f %%  %s %u/%u, stage %u/%u, iteration %u: residual %.3e\n", 100.0 * p->fraction,
                p->phase < 3 ? phase[p->phase] : "?", p->level, p->levels, p->stage, p->stages, p->iteration,
                p->residual);
    }
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s DESIGN.json OUTDIR\n", argv[0]);
        return 2;
    }
    if (kps_version() != KPS_VERSION_MAJOR * 10000 + KPS_VERSION_MINOR * 100 + KPS_VERSION_PATCH) {
        fprintf(stderr, "header/library version mismatch: %s\n", kps_version_string());
        return 1;
    }
    KpsDesign *design = NULL;
    KpsStatus st = kps_design_from_file(argv[1], &design);
    if (st != KPS_OK) return fail("kps_design_from_file", st);

    KpsScene *scene = NULL;
    st = kps_scene_new(design, &scene);
    if (st != KPS_OK) return fail("kps_scene_new", st);

    KpsSceneInfo info;
    st = kps_scene_info(scene, &info);
    if (st != KPS_OK) return fail("kps_scene_info", st);
    printf("kps %s: %s\n", kps_version_string(), argv[1]);
    printf("  vertices %zu (rod %zu), triangles %zu, rods %zu, junctions %zu, dofs %zu, parameters %zu\n",
           info.vertices, info.rod_vertices, info.triangles, info.rods, info.junctions, info.dofs,
           info.parameters);

    KpsSolveOptions opts;
    kps_solve_options_default(&opts);
    int last_key = -1;
    opts.progress_info = progress;
    opts.user_data = &last_key;
    KpsSolveReport rep;
    st = kps_scene_solve(scene, &opts, &rep);
    printf("  solve: %s after %u Newton iterations in %.3f s: residual %.2e, energy %.6g N mm, %s\n",
           kps_status_name(st), rep.iterations, rep.seconds, rep.residual, rep.energy,
           rep.stable ? "stable" : "NOT stable");
    if (st != KPS_OK) {
        char msg[1024];
        kps_last_error_message(msg, sizeof msg);
        printf("  (%s)\n", msg);
    }

    double *xyz = (double *)malloc(3 * info.vertices * sizeof(double));
    if (xyz && kps_scene_positions(scene, xyz, 3 * info.vertices) == KPS_OK) {
        /* Positions are in the output frame (kps_scene_positions): the shape sits over its
           layout, upright, so its extents along x, y, z are its footprint and height. */
        double lo[3], hi[3];
        for (int k = 0; k < 3; k++) lo[k] = hi[k] = xyz[k];
        for (size_t i = 0; i < info.vertices; i++)
            for (int k = 0; k < 3; k++) {
                if (xyz[3 * i + k] < lo[k]) lo[k] = xyz[3 * i + k];
                if (xyz[3 * i + k] > hi[k]) hi[k] = xyz[3 * i + k];
            }
        printf("  deployed size: footprint %.3f x %.3f mm, height %.3f mm (z from %.3f to %.3f)\n",
               hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], lo[2], hi[2]);
        char path[4096];
        snprintf(path, sizeof path, "%s/deployed.png", argv[2]);
        if (write_preview(scene, &info, xyz, lo, hi, argv[1], &rep, st, path)) return 1; /* says why on stderr */
        printf("  wrote %s\n", path);
    }
    free(xyz);

    const char *files[3] = {"deployed.obj", "deployed.ply", "layout.svg"};
    for (int k = 0; k < 3; k++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", argv[2], files[k]);
        KpsStatus w = k == 0 ? kps_scene_write_obj(scene, path)
                    : k == 1 ? kps_scene_write_ply(scene, path)
                             : kps_scene_write_svg_layout(scene, path);
        if (w != KPS_OK) return fail(files[k], w);
        printf("  wrote %s\n", path);
    }

    kps_scene_free(scene);
    kps_design_free(design);
    return st == KPS_OK ? 0 : 1;
}
