/*
 * C-ABI harness for the fabrication output (issue 8 item 4): kps_print_options_default,
 * kps_scene_write_print_paths (G-code, polylines; NULL options = defaults) and the print sheet
 * of kps_scene_write_svg_layout.
 *
 * Usage: test_fabrication <repo-root>   (files are written to the current directory)
 *
 * References: the documented defaults; square-ghost-split (w_n 0.6, layer 0.1 → 6 layers; rod 4
 * is a ghost and must not be printed); every bad option is KPS_ERROR_INVALID_ARGUMENT with a
 * message naming `opts.<field>` and no file written; NULL path / scene, a garbage handle and an
 * unwritable path give NULL_ARGUMENT, INVALID_HANDLE and IO. (The call has no caller buffer, so
 * KPS_ERROR_BUFFER_TOO_SMALL cannot arise.)
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include "kps.h"
#include "check.h"

#include <math.h>
#include <stdint.h>

static int exists(const char *path) {
    FILE *f = fopen(path, "rb");
    if (f) fclose(f);
    return f != NULL;
}

static void defaults(void) {
    KpsPrintOptions o;
    g_context = "kps_print_options_default";
    CHECK_STATUS(kps_print_options_default(NULL), KPS_ERROR_NULL_ARGUMENT);
    if (!CHECK_OK(kps_print_options_default(&o))) return;
    CHECK(o.max_line_width == 0.4 && o.layer_height == 0.1 && o.filament_diameter == 1.75);
    CHECK(o.print_speed == 30.0 && o.travel_speed == 120.0);
    CHECK(o.nozzle_temperature == 210.0 && o.bed_temperature == 60.0);
    CHECK(o.z_offset == 0.0 && o.on_fabric && o.origin_x == 0.0 && o.origin_y == 0.0);
    CHECK(o.z_hop == 1.0 && o.fan_speed == 100.0 && o.home && o.format == KPS_PRINT_GCODE);
}

/* Write with `o` (NULL = defaults) to `path`, expecting `want`; returns the file text on KPS_OK. */
static char *write_paths(KpsScene *s, const KpsPrintOptions *o, const char *path, KpsStatus want) {
    remove(path);
    if (!CHECK_STATUS(kps_scene_write_print_paths(s, o, path), want)) return NULL;
    if (want != KPS_OK) {
        CHECK(!exists(path)); /* nothing written on error */
        return NULL;
    }
    return read_file(path, NULL);
}

static void print_paths(KpsScene *s) {
    KpsPrintOptions o, bad;
    char *t;
    g_context = "kps_scene_write_print_paths: G-code with NULL options";
    t = write_paths(s, NULL, "fab.gcode", KPS_OK);
    if (CHECK(t != NULL)) {
        CHECK(strncmp(t, "; kps ", 6) == 0);
        CHECK(strstr(t, "\nG21\nG90\nM82\n") != NULL);
        CHECK(strstr(t, "\nM109 S210.0\n") != NULL && strstr(t, "\nM190 S60.0\n") != NULL);
        CHECK(strstr(t, "\n; layer 6 z=1.1000000\nG92 E0\n") != NULL); /* 0.5 fabric + 6 × 0.1 */
        CHECK(strstr(t, "\n; layer 7 ") == NULL);
        CHECK(strstr(t, "\n; rod 0 pass 8/8\n") != NULL); /* 3 mm / 0.4 mm → 8 passes */
        CHECK(strstr(t, "\n; rod 4 ") == NULL);          /* the ghost rod is not printed */
        CHECK(strstr(t, "\nM84\n") != NULL);
        free(t);
    }
    g_context = "kps_scene_write_print_paths: polylines";
    CHECK_OK(kps_print_options_default(&o));
    o.format = KPS_PRINT_POLYLINES;
    o.max_line_width = 3.0;
    t = write_paths(s, &o, "fab.txt", KPS_OK);
    if (CHECK(t != NULL)) {
        size_t n = strlen(t);
        CHECK(strncmp(t, "kps-print-paths 1\n", 18) == 0);
        CHECK(n > 4 && strcmp(t + n - 4, "end\n") == 0);
        CHECK(strstr(t, "\nlayers 6\n") != NULL);
        CHECK(strstr(t, " pass=0 passes=1 layer=1 ") != NULL);
        free(t);
    }

    g_context = "kps_scene_write_print_paths: bad options";
    bad = o;
    bad.layer_height = -1.0;
    write_paths(s, &bad, "bad.gcode", KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("opts.layer_height: must be > 0");
    CHECK_MSG("(got -1)");
    bad = o;
    bad.filament_diameter = NAN;
    write_paths(s, &bad, "bad.gcode", KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("opts.filament_diameter");
    bad = o;
    bad.print_speed = 0.0;
    write_paths(s, &bad, "bad.gcode", KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("opts.print_speed");
    bad = o;
    bad.max_line_width = INFINITY;
    write_paths(s, &bad, "bad.gcode", KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("opts.max_line_width");
    bad = o;
    bad.fan_speed = 150.0;
    write_paths(s, &bad, "bad.gcode", KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("opts.fan_speed");
    bad = o;
    bad.format = 7;
    write_paths(s, &bad, "bad.gcode", KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("opts.format");
    bad = o;
    bad.layer_height = 1e-5; /* 60000 layers for 0.6 mm rods: refused, not attempted */
    write_paths(s, &bad, "bad.gcode", KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("opts.layer_height");

    g_context = "kps_scene_write_print_paths: NULL, handles, I/O";
    CHECK_STATUS(kps_scene_write_print_paths(s, &o, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_MSG("path");
    CHECK_STATUS(kps_scene_write_print_paths(NULL, &o, "x.gcode"), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_write_print_paths((KpsScene *)(uintptr_t)0x1234, &o, "x.gcode"),
                 KPS_ERROR_INVALID_HANDLE);
    CHECK_STATUS(kps_scene_write_print_paths(s, NULL, "no-such-dir/sub/p.gcode"), KPS_ERROR_IO);
    CHECK_MSG("no-such-dir");
    remove("fab.gcode");
    remove("fab.txt");
}

static void print_sheet(KpsScene *s) {
    char *t;
    g_context = "kps_scene_write_svg_layout: print sheet";
    remove("fab.svg");
    if (!CHECK_OK(kps_scene_write_svg_layout(s, "fab.svg"))) return;
    t = read_file("fab.svg", NULL);
    if (CHECK(t != NULL)) {
        CHECK(strncmp(t, "<?xml", 5) == 0 && strstr(t, "</svg>") != NULL);
        CHECK(strstr(t, "<path id=\"rod-0\" class=\"rod-outline open\"") != NULL);
        CHECK(strstr(t, "<polyline id=\"rod-4\" class=\"ghost\" data-print=\"no\"") != NULL);
        CHECK(strstr(t, "class=\"registration-mark\"") != NULL);
        CHECK(strstr(t, "id=\"scale-bar\" data-length-mm=\"10\"") != NULL);
        CHECK(strstr(t, "PRINT AT 100 % (1:1 mm)") != NULL);
        free(t);
    }
    remove("fab.svg");
}

int main(int argc, char **argv) {
    KpsDesign *d;
    KpsScene *s = NULL;
    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root>\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    defaults();
    d = design_with_field("square-ghost-split", "anchors", NULL);
    if (d && CHECK_OK(kps_scene_new(d, &s))) {
        print_paths(s);
        print_sheet(s);
        CHECK_OK(kps_scene_free(s));
    }
    kps_design_free(d);
    return check_summary();
}
