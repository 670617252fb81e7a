/*
 * C-ABI harness for the forward design tools (issue 8 items 1–2): every design edit
 * (kps_design_set_stretch, _set_rod_ghost, _set_split, _insert_control_point, _split_rod,
 * _remove_control_point, _add_rod, _remove_rod), a remeshing kps_scene_set_design (seeded warm
 * start), and the guidance queries (kps_scene_field, kps_scene_rod_strain,
 * kps_scene_design_report).
 *
 * Usage: test_edit <repo-root>
 *
 * References: a rejected edit leaves kps_design_to_json byte-identical (state safety); edits
 * followed by their inverse (insert/remove a point, add/remove a rod) give the original JSON
 * back; each error names the argument or index; the seeded scene is not flat and re-solves to a
 * stable equilibrium; per-vertex fields have the scene's vertex count, ghost rods have no strain.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include "kps.h"
#include "check.h"

#include <math.h>
#include <stdint.h>

/* The design as JSON (caller frees), NULL on failure. */
static char *json_of(const KpsDesign *d) {
    size_t n = 0;
    char *buf;
    if (!CHECK_OK(kps_design_to_json(d, NULL, 0, &n))) return NULL;
    buf = (char *)xmalloc(n);
    if (!CHECK_OK(kps_design_to_json(d, buf, n, &n))) {
        free(buf);
        return NULL;
    }
    return buf;
}

/* The scene's current design as JSON (caller frees). */
static char *scene_json(const KpsScene *s) {
    KpsDesign *d = NULL;
    char *j;
    if (!CHECK_OK(kps_scene_get_design(s, &d))) return NULL;
    j = json_of(d);
    kps_design_free(d);
    return j;
}

/* Expect `st` with a message containing `frag`, and the design unchanged from `before`. */
static void expect_rejected(const KpsDesign *d, const char *before, KpsStatus got, KpsStatus want,
                            const char *frag) {
    char *after;
    CHECK_STATUS(got, want);
    if (frag) CHECK_MSG(frag);
    after = json_of(d);
    CHECK(after != NULL && strcmp(after, before) == 0);
    free(after);
}

static void rejected_edits(void) {
    KpsDesign *d = design_with_field("square-ghost-split", "anchors", NULL);
    char *before;
    size_t pt = 77;
    size_t rod = 77;
    KpsRodPoint crossing[2] = {{-1, {60.0, 60.0}}, {-1, {200.0, 60.0}}};
    KpsRodPoint bad_index[2] = {{-2, {0, 0}}, {0, {0, 0}}};
    g_context = "rejected edits";
    if (!d) return;
    before = json_of(d);
    if (!before) return;
    CHECK_STATUS(kps_design_set_stretch(NULL, 1.2), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_design_set_stretch((KpsDesign *)(uintptr_t)0x1234, 1.2), KPS_ERROR_INVALID_HANDLE);
    expect_rejected(d, before, kps_design_set_stretch(d, -1.0), KPS_ERROR_INVALID_ARGUMENT, "stretch");
    expect_rejected(d, before, kps_design_set_stretch(d, NAN), KPS_ERROR_INVALID_ARGUMENT, "stretch");
    expect_rejected(d, before, kps_design_set_rod_ghost(d, 9, true), KPS_ERROR_INVALID_ARGUMENT,
                    "rod: 9 does not exist");
    expect_rejected(d, before, kps_design_set_split(d, 9, true), KPS_ERROR_INVALID_ARGUMENT, "control point 9");
    expect_rejected(d, before, kps_design_insert_control_point(d, 0, 1.5, &pt), KPS_ERROR_INVALID_ARGUMENT,
                    "outside");
    expect_rejected(d, before, kps_design_insert_control_point(d, 0, 0.5, NULL), KPS_ERROR_NULL_ARGUMENT,
                    "out_point");
    expect_rejected(d, before, kps_design_split_rod(d, 7, 0.5, &pt), KPS_ERROR_INVALID_ARGUMENT, "rod: 7");
    expect_rejected(d, before, kps_design_remove_control_point(d, 0), KPS_ERROR_INVALID_ARGUMENT, "rod 0");
    expect_rejected(d, before, kps_design_remove_rod(d, 5), KPS_ERROR_INVALID_ARGUMENT, "rod: 5");
    expect_rejected(d, before, kps_design_add_rod(d, crossing, 2, false, &rod), KPS_ERROR_INVALID_DESIGN,
                    "adding rod 5");
    expect_rejected(d, before, kps_design_add_rod(d, bad_index, 2, false, &rod), KPS_ERROR_INVALID_ARGUMENT,
                    "points[0].control_point");
    expect_rejected(d, before, kps_design_add_rod(d, NULL, 2, false, &rod), KPS_ERROR_NULL_ARGUMENT, "points");
    CHECK(pt == 77 && rod == 77); /* out-parameters untouched on failure */
    free(before);
    kps_design_free(d);
}

static void edits_and_inverses(void) {
    KpsDesign *d = design_with_field("disk-cross", "anchors", NULL);
    char *orig, *j;
    size_t pt = 0;
    size_t n = 0, rod = 0;
    KpsRodPoint pts[2] = {{16, {0, 0}}, {-1, {30.0, 30.0}}};
    g_context = "edits and their inverses";
    if (!d) return;
    orig = json_of(d);
    if (!orig) return;
    /* insert a control point on the boundary and remove it again */
    if (CHECK_OK(kps_design_insert_control_point(d, 0, 2.5, &pt))) {
        CHECK(pt == 17);
        CHECK_OK(kps_design_parameter_count(d, &n));
        CHECK(n == 4 * 18);
        CHECK_OK(kps_design_remove_control_point(d, pt));
        j = json_of(d);
        CHECK(j && strcmp(j, orig) == 0);
        free(j);
    }
    /* add a rod through an existing and a new point, remove it */
    if (CHECK_OK(kps_design_add_rod(d, pts, 2, false, &rod))) {
        CHECK(rod == 3);
        CHECK_OK(kps_design_remove_rod(d, rod));
        j = json_of(d);
        CHECK(j && strcmp(j, orig) == 0);
        free(j);
    }
    /* ghost and back, split and back */
    CHECK_OK(kps_design_set_rod_ghost(d, 1, true));
    j = json_of(d);
    CHECK(j && strstr(j, "\"ghost\": true") != NULL);
    free(j);
    CHECK_OK(kps_design_set_rod_ghost(d, 1, false));
    CHECK_OK(kps_design_set_split(d, 16, true));
    CHECK_OK(kps_design_set_split(d, 16, true)); /* already split: no error, no change */
    CHECK_OK(kps_design_set_split(d, 16, false));
    j = json_of(d);
    CHECK(j && strcmp(j, orig) == 0);
    free(j);
    /* split at a spline parameter: a new pinned point */
    if (CHECK_OK(kps_design_split_rod(d, 0, 0.25, &pt))) {
        CHECK(pt == 17);
        j = json_of(d);
        CHECK(j && strstr(j, "\"splits\": [\n    17\n  ]") != NULL);
        free(j);
    }
    CHECK_OK(kps_design_set_stretch(d, 1.35));
    j = json_of(d);
    CHECK(j && strstr(j, "\"stretch\": 1.35") != NULL);
    free(j);
    free(orig);
    kps_design_free(d);
}

static void remesh_and_guidance(void) {
    KpsDesign *d = design_with_field("square-ghost-split", "anchors", NULL);
    KpsScene *s = NULL;
    KpsSolveOptions o;
    KpsSolveReport r;
    KpsSceneInfo info;
    KpsRodStrain rs;
    double *f, zmax = 0.0;
    size_t i, len = 0;
    char *rep;
    int any_compressed = 0;
    g_context = "remeshing edit and guidance";
    if (!d || !CHECK_OK(kps_scene_new(d, &s))) {
        kps_design_free(d);
        return;
    }
    CHECK_OK(kps_solve_options_default(&o));
    CHECK_OK(kps_scene_solve(s, &o, &r));
    CHECK(r.stable);
    /* a split at corner 0 changes the topology: new mesh, seeded with the deployed shape */
    CHECK_OK(kps_design_set_split(d, 0, true));
    CHECK_OK(kps_scene_set_design(s, d));
    CHECK_OK(kps_scene_info(s, &info));
    f = (double *)xmalloc(3 * info.vertices * sizeof(double));
    CHECK_OK(kps_scene_positions(s, f, 3 * info.vertices));
    for (i = 0; i < info.vertices; i++) zmax = fmax(zmax, fabs(f[3 * i + 2]));
    CHECK(zmax > 1.0); /* not the flat layout */
    CHECK_OK(kps_scene_solve(s, &o, &r));
    CHECK(r.stable);
    printf("seeded re-solve after a split: %u iterations (max |z| of the seed %.1f mm)\n", r.iterations, zmax);
    /* per-vertex fields */
    CHECK_STATUS(kps_scene_field(s, KPS_FIELD_ROD_STRAIN, f, info.vertices - 1), KPS_ERROR_BUFFER_TOO_SMALL);
    CHECK_STATUS(kps_scene_field(s, 9, f, info.vertices), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("field");
    if (CHECK_OK(kps_scene_field(s, KPS_FIELD_ROD_STRAIN, f, info.vertices)))
        for (i = 0; i < info.vertices; i++) any_compressed |= f[i] < 0.0;
    CHECK(any_compressed);
    if (CHECK_OK(kps_scene_field(s, KPS_FIELD_FABRIC_MIN_STRETCH, f, info.vertices))) {
        int finite = 0;
        for (i = 0; i < info.vertices; i++) finite += isfinite(f[i]) && f[i] > 0.0;
        CHECK(finite == (int)info.vertices); /* every vertex of this design touches fabric */
    }
    CHECK_OK(kps_scene_field(s, KPS_FIELD_FABRIC_MAX_STRETCH, f, info.vertices));
    free(f);
    /* per rod */
    if (CHECK_OK(kps_scene_rod_strain(s, 0, &rs))) CHECK(rs.min <= rs.mean && rs.mean <= rs.max && rs.mean < 0.0);
    CHECK_STATUS(kps_scene_rod_strain(s, 4, &rs), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("ghost");
    CHECK_STATUS(kps_scene_rod_strain(s, 5, &rs), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_STATUS(kps_scene_rod_strain(s, 0, NULL), KPS_ERROR_NULL_ARGUMENT);
    /* design report (snprintf convention) */
    if (CHECK_OK(kps_scene_design_report(s, NULL, 0, &len))) {
        char small[4];
        CHECK(len > 10);
        CHECK_STATUS(kps_scene_design_report(s, small, sizeof small, &len), KPS_ERROR_BUFFER_TOO_SMALL);
        rep = (char *)xmalloc(len);
        if (CHECK_OK(kps_scene_design_report(s, rep, len, &len))) {
            CHECK(strlen(rep) + 1 == len);
            CHECK(strstr(rep, "\"most_compressed_rods\"") != NULL);
            CHECK(strstr(rep, "\"sagging_regions\"") != NULL);
            CHECK(strstr(rep, "\"ghost_rod\"") != NULL);
        }
        free(rep);
    }
    CHECK_OK(kps_scene_free(s));
    kps_design_free(d);
}

/* kps_scene_compensate_stretch: errors before a solve, then a design at the new stretch whose
   predicted change is below the uncompensated one; the scene itself is unchanged. */
static void compensation(void) {
    KpsDesign *d = design_with_field("disk-cross", "anchors", NULL), *c = (KpsDesign *)(uintptr_t)0xDEAD;
    KpsScene *s = NULL;
    KpsStretchReport rep;
    KpsSolveReport r;
    char *before, *after, *cj;
    g_context = "kps_scene_compensate_stretch";
    if (!d || !CHECK_OK(kps_scene_new(d, &s))) {
        kps_design_free(d);
        return;
    }
    CHECK_STATUS(kps_scene_compensate_stretch(s, 1.36, &c, &rep), KPS_ERROR_NOT_CONVERGED);
    CHECK(c == (KpsDesign *)(uintptr_t)0xDEAD);
    CHECK_OK(kps_scene_solve(s, NULL, &r));
    CHECK_STATUS(kps_scene_compensate_stretch(s, -1.0, &c, &rep), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("stretch");
    CHECK_STATUS(kps_scene_compensate_stretch(s, 1.36, NULL, &rep), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_compensate_stretch(NULL, 1.36, &c, &rep), KPS_ERROR_NULL_ARGUMENT);
    before = scene_json(s);
    if (CHECK_OK(kps_scene_compensate_stretch(s, 1.36, &c, &rep))) {
        CHECK(rep.predicted_compensated < rep.predicted_uncompensated);
        CHECK(rep.max_relative_width_change > 0.0);
        /* re-solved inside the call: never worse than the stretch alone, and the report's own
           status agrees with the return value */
        CHECK(rep.status == KPS_OK);
        CHECK(rep.solves >= 2);
        CHECK(rep.resolved_compensated <= rep.resolved_uncompensated);
        cj = json_of(c);
        CHECK(cj && strstr(cj, "\"stretch\": 1.36") != NULL);
        free(cj);
        printf("stretch 1.3 -> 1.36: change %.3f mm uncompensated, %.3f mm compensated predicted; "
               "%.3f / %.3f mm re-solved (%u steps, %u solves)\n",
               rep.predicted_uncompensated, rep.predicted_compensated, rep.resolved_uncompensated,
               rep.resolved_compensated, rep.iterations, rep.solves);
        kps_design_free(c);
    }
    after = scene_json(s);
    CHECK(before && after && strcmp(before, after) == 0);
    free(before);
    free(after);
    CHECK_OK(kps_scene_free(s));
    kps_design_free(d);
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root>\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    rejected_edits();
    edits_and_inverses();
    remesh_and_guidance();
    compensation();
    return check_summary();
}
