/* Deploy a bundled design through the C API: load, mesh, report, write the print layout.
 *   usage: deploy DESIGN.json OUTDIR
 */
#include <kps.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fail(const char *what, KpsStatus st) {
    char msg[1024];
    kps_last_error_message(msg, sizeof msg);
    fprintf(stderr, "%s failed: %s: %s\n", what, kps_status_name(st), msg);
    return 1;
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

    char path[4096];
    snprintf(path, sizeof path, "%s/layout.svg", argv[2]);
    st = kps_scene_write_svg_layout(scene, path);
    if (st != KPS_OK) return fail("kps_scene_write_svg_layout", st);
    printf("  wrote %s\n", path);

    kps_scene_free(scene);
    kps_design_free(design);
    return 0;
}
