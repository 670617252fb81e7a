/*
 * Structure-aware fuzzer of the design loader, through the C ABI only (kps_design_from_json).
 *
 * Usage: fuzz_design <repo-root> <work-dir>
 *
 * Every case starts from a bundled design (designs/<name>.json, parsed into a small DOM), applies 1-6
 * mutations — deleted / duplicated / unknown keys, swapped types, huge, negative, NaN-text and
 * Inf-text numbers, out-of-range indices, degenerate geometry (coincident and near-coincident
 * points, zero-length rods, self-touching loops, slivers, collapsed or flattened layouts), rod and
 * material edits, anchors / holes / splits / initial / width variants, very long arrays and
 * strings, deep nesting, splices from other designs — and, for some cases, byte-level damage
 * (truncation, invalid UTF-8, bad escapes, flips, a BOM, a > 64 MiB document). Then:
 *
 *  - kps_design_from_json returns KPS_OK, KPS_ERROR_PARSE or KPS_ERROR_INVALID_DESIGN; an error
 *    leaves *out untouched and sets a message "kps_design_from_json: <path or line/column>: ...";
 *    PARSE exactly when the text is not JSON (known for truncations, invalid UTF-8, NaN/Inf text,
 *    out-of-range numbers, nesting deeper than serde's 128 levels); an accepted design has no
 *    unknown keys;
 *  - on KPS_OK: kps_design_to_json round-trips (load(to_json(d)) gives the same JSON and bitwise the
 *    same parameters), kps_design_clone gives the same JSON, kps_design_set_parameters with the
 *    design's own parameters is accepted;
 *  - for many accepted designs: kps_scene_new returns KPS_OK or a clean KPS_ERROR_INVALID_DESIGN /
 *    KPS_ERROR_NUMERICAL; a scene's sizes, layout, positions (flat layout before a solve),
 *    triangles (counter-clockwise, in range), rod chains and control-point vertices are
 *    consistent; sometimes one kps_scene_step / a short kps_scene_solve / an export (statuses in
 *    the documented set, finite positions, unchanged positions after a failed step).
 *
 * Never a crash, never a hang: cases run in a child process supervised with per-phase time limits
 * (supervise.h); a hang or crash is reported with the case number and the input saved to
 * <work-dir>/fuzz_design-case-<i>.json. The slowest case of each phase is reported.
 *
 * Environment: KPS_FUZZ_SECONDS (time budget, default 50), KPS_FUZZ_SEED (default 20240605),
 * KPS_FUZZ_CASE=<i> (run only case i; with KPS_FUZZ_INPROCESS=1 in this process, printing it),
 * KPS_FUZZ_CASES=<n> (stop after n cases), KPS_FUZZ_LOAD_LIMIT (seconds a load may take before it
 * counts as a hang, default 5), KPS_FUZZ_TIME_SCALE (multiplies every phase limit: for valgrind),
 * KPS_STRICT=0 (hangs are findings, not failures).
 */
#include "common.h"
#include "supervise.h"
#include "json_dom.h"

#include <dirent.h>
#include <limits.h>
#include <sys/stat.h>

#ifdef __SANITIZE_ADDRESS__
#define KPS_ASAN 1
#endif
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define KPS_ASAN 1
#endif
#endif

/* ------------------------------------------------------------------------------------------ */
/* Corpus                                                                                     */
/* ------------------------------------------------------------------------------------------ */

static size_t g_n;
static char **g_names;
static char **g_texts;
static size_t *g_lens;
static jv **g_doms;
static uint64_t g_seed = 20240605u;
static const char *g_dir = "/tmp";
static int g_verbose = 0;

static int cmp_str(const void *a, const void *b) { return strcmp(*(const char *const *)a, *(const char *const *)b); }

static void load_corpus(void) {
    char *dir = join_path(g_root, "designs");
    DIR *dp = opendir(dir);
    struct dirent *e;
    size_t cap = 0, i;
    if (!dp) {
        fprintf(stderr, "cannot open %s\n", dir);
        exit(2);
    }
    while ((e = readdir(dp)) != NULL) {
        size_t len = strlen(e->d_name);
        if (len > 5 && strcmp(e->d_name + len - 5, ".json") == 0) {
            if (g_n == cap) {
                cap = cap ? 2 * cap : 16;
                g_names = (char **)xrealloc(g_names, cap * sizeof(char *));
            }
            g_names[g_n++] = xstrdup(e->d_name);
        }
    }
    closedir(dp);
    qsort(g_names, g_n, sizeof(char *), cmp_str);
    g_texts = (char **)xmalloc(g_n * sizeof(char *));
    g_lens = (size_t *)xmalloc(g_n * sizeof(size_t));
    g_doms = (jv **)xmalloc(g_n * sizeof(jv *));
    for (i = 0; i < g_n; i++) {
        char *p = join_path(dir, g_names[i]);
        g_texts[i] = read_file(p, &g_lens[i]);
        if (!g_texts[i] || !(g_doms[i] = jv_parse(g_texts[i]))) {
            fprintf(stderr, "cannot read or parse %s\n", p);
            exit(2);
        }
        free(p);
    }
    free(dir);
    if (g_n == 0) {
        fprintf(stderr, "no designs in %s/designs\n", g_root);
        exit(2);
    }
}

static void free_corpus(void) {
    size_t i;
    for (i = 0; i < g_n; i++) {
        free(g_names[i]);
        free(g_texts[i]);
        jv_free(g_doms[i]);
    }
    free(g_names);
    free(g_texts);
    free(g_lens);
    free(g_doms);
}

/* ------------------------------------------------------------------------------------------ */
/* A case                                                                                     */
/* ------------------------------------------------------------------------------------------ */

typedef struct {
    sbuf text;
    char desc[2048];
    int byte_level;   /* bytes changed after serialization: no DOM-based oracle */
    int repairable;   /* ... by flips / insertions / deletions, which may also turn bad text into JSON */
    int must_parse;   /* the bytes are certainly not JSON (truncated, invalid UTF-8, ...) */
    int need_utf8;    /* ... because of invalid UTF-8: the message says so */
    int huge;         /* > 64 MiB */
    jv *dom;          /* final DOM (before byte-level damage) */
} fcase;

static void desc_add(fcase *c, const char *fmt, ...) REL_PRINTF(2, 3);
static void desc_add(fcase *c, const char *fmt, ...) {
    size_t n = strlen(c->desc);
    va_list ap;
    if (n + 4 >= sizeof c->desc) return;
    if (n) {
        strcat(c->desc, "; ");
        n += 2;
    }
    va_start(ap, fmt);
    vsnprintf(c->desc + n, sizeof c->desc - n, fmt, ap);
    va_end(ap);
}

static jv *root_arr(jv *root, const char *key) {
    jv *v = jv_get(root, key);
    return v && v->t == J_ARR ? v : NULL;
}

static size_t count_q(jv *root) {
    jv *cp = root_arr(root, "control_points");
    return cp ? cp->n : 0;
}

/* Coordinates of control point i (NaN when not a pair of numbers). */
static void cp_get(jv *root, size_t i, double *x, double *y) {
    jv *cp = root_arr(root, "control_points");
    jv *p = cp && i < cp->n ? cp->a[i] : NULL;
    *x = *y = NAN;
    if (p && p->t == J_ARR && p->n >= 2) {
        *x = jv_number(p->a[0]);
        *y = jv_number(p->a[1]);
    }
}
static void cp_set(jv *root, size_t i, double x, double y) {
    jv *cp = root_arr(root, "control_points");
    jv *p;
    if (!cp || i >= cp->n) return;
    p = jv_new(J_ARR);
    jv_push(p, jv_numf(x));
    jv_push(p, jv_numf(y));
    jv_replace(cp->a[i], p);
}
static jv *point(double x, double y) {
    jv *p = jv_new(J_ARR);
    jv_push(p, jv_numf(x));
    jv_push(p, jv_numf(y));
    return p;
}

/* A random rod object and its points array. */
static jv *random_rod(rng_t *r, jv *root, jv **pts) {
    jv *rods = root_arr(root, "rods");
    jv *rod;
    *pts = NULL;
    if (!rods || rods->n == 0) return NULL;
    rod = rods->a[rng_below(r, rods->n)];
    if (rod->t != J_OBJ) return NULL;
    *pts = jv_get(rod, "points");
    if (*pts && (*pts)->t != J_ARR) *pts = NULL;
    return rod;
}

static const char *const SPECIAL_NUMBERS[] = {
    "0", "-0", "-0.0", "-1", "1", "2", "0.5", "-0.5", "1e-300", "-1e-300", "4.9e-324", "1e-320", "2.2250738585072014e-308",
    "1e300", "-1e300", "1.7976931348623157e308", "-1.7976931348623157e308", "1e308", "1e309", "-1e309", "1e400",
    "NaN", "nan", "-NaN", "Infinity", "-Infinity", "inf", "+1", ".5", "01", "1.", "1e", "0x10",
    "123456789012345678901234567890", "18446744073709551615", "18446744073709551616", "9223372036854775807",
    "-9223372036854775809", "4294967295", "4294967296", "2147483648", "9007199254740993", "100000", "100001",
    "1e7", "10000000.000001", "-1e7", "1e-9", "1e-12", "3.0e0", "1E2", "0.1", "1e5", "-2", "7"};
#define N_SPECIAL (sizeof SPECIAL_NUMBERS / sizeof SPECIAL_NUMBERS[0])

static jv *random_value(rng_t *r, int avoid_type) {
    for (;;) {
        jv *v;
        switch (rng_below(r, 12)) {
        case 0: v = jv_new(J_NULL); break;
        case 1: v = jv_bool(1); break;
        case 2: v = jv_bool(0); break;
        case 3: v = jv_num(SPECIAL_NUMBERS[rng_below(r, 20)]); break;
        case 4: v = jv_str("up"); break;
        case 5: v = jv_str(""); break;
        case 6: v = jv_new(J_ARR); break;
        case 7: v = jv_new(J_OBJ); break;
        case 8:
            v = jv_new(J_ARR);
            jv_push(v, jv_int(0));
            break;
        case 9:
            v = jv_new(J_OBJ);
            jv_add(v, "x", jv_int(1));
            break;
        case 10:
            v = jv_new(J_ARR);
            jv_push(v, point(0, 0));
            break;
        default: v = jv_str("stvk"); break;
        }
        if (v->t != avoid_type || rng_chance(r, 0.1)) return v;
        jv_free(v);
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Mutators                                                                                   */
/* ------------------------------------------------------------------------------------------ */

static void m_delete_key(rng_t *r, jv *root, fcase *c) {
    jnodes ns = {0};
    size_t k, tries;
    jn_collect(&ns, root, 4096);
    for (tries = 0; tries < 20; tries++) {
        k = rng_below(&*r, ns.n);
        if (ns.items[k].parent && ns.items[k].parent->t == J_OBJ) {
            desc_add(c, "delete %s", ns.items[k].path);
            jv_remove_at(ns.items[k].parent, ns.items[k].idx);
            break;
        }
    }
    free(ns.items);
}

static void m_dup_key(rng_t *r, jv *root, fcase *c) {
    jnodes ns = {0};
    size_t k, tries;
    jn_collect(&ns, root, 4096);
    for (tries = 0; tries < 20; tries++) {
        k = rng_below(r, ns.n);
        if (ns.items[k].v->t == J_OBJ && ns.items[k].v->n > 0) {
            jv *o = ns.items[k].v;
            size_t i = rng_below(r, o->n);
            jv *val = rng_chance(r, 0.5) ? jv_clone(o->a[i]) : random_value(r, -1);
            char key[128];
            snprintf(key, sizeof key, "%s", o->k[i]);
            desc_add(c, "duplicate key %s%s%s", ns.items[k].path, ns.items[k].path[0] ? "." : "", key);
            if (rng_chance(r, 0.5))
                jv_add(o, key, val);
            else {
                jv_grow(o);
                memmove(o->a + 1, o->a, o->n * sizeof(jv *));
                memmove(o->k + 1, o->k, o->n * sizeof(char *));
                o->a[0] = val;
                o->k[0] = xstrdup(key);
                o->n++;
            }
            break;
        }
    }
    free(ns.items);
}

static void m_swap_type(rng_t *r, jv *root, fcase *c) {
    jnodes ns = {0};
    size_t k;
    jn_collect(&ns, root, 4096);
    if (ns.n > 1) {
        k = 1 + rng_below(r, ns.n - 1);
        desc_add(c, "swap type of %s", ns.items[k].path);
        jv_replace(ns.items[k].v, random_value(r, ns.items[k].v->t));
    }
    free(ns.items);
}

static void m_number(rng_t *r, jv *root, fcase *c) {
    jnodes ns = {0};
    size_t k, tries;
    jn_collect(&ns, root, 4096);
    for (tries = 0; tries < 50; tries++) {
        k = rng_below(r, ns.n);
        if (ns.items[k].v->t == J_NUM) {
            const char *t = SPECIAL_NUMBERS[rng_below(r, N_SPECIAL)];
            char buf[64];
            if (rng_chance(r, 0.2)) {
                /* scale the existing value */
                static const double f[] = {-1.0, 1e-9, 1e9, 1.0000000001, 0.9999999999, 1e300, 0.0};
                snprintf(buf, sizeof buf, "%.17g", jv_number(ns.items[k].v) * f[rng_below(r, 7)]);
                t = buf;
            }
            desc_add(c, "%s := %s", ns.items[k].path, t);
            jv_replace(ns.items[k].v, jv_num(t));
            break;
        }
    }
    free(ns.items);
}

static int is_index_path(const char *p) {
    return (strstr(p, ".points[") && (strncmp(p, "rods[", 5) == 0 || strncmp(p, "anchors[", 8) == 0 ||
                                       strncmp(p, "constraints[", 12) == 0)) ||
           strncmp(p, "splits[", 7) == 0 ||
           ((strncmp(p, "anchors[", 8) == 0 || strncmp(p, "constraints[", 12) == 0) && strstr(p, ".rods["));
}

static void m_index(rng_t *r, jv *root, fcase *c) {
    jnodes ns = {0};
    size_t k, m = 0, q = count_q(root);
    size_t *cand;
    jn_collect(&ns, root, 8192);
    cand = (size_t *)xmalloc((ns.n + 1) * sizeof(size_t));
    for (k = 0; k < ns.n; k++)
        if (ns.items[k].v->t == J_NUM && is_index_path(ns.items[k].path)) cand[m++] = k;
    if (m) {
        char buf[64];
        static const char *const fixed[] = {"-1", "4294967296", "4294967297", "18446744073709551615",
                                            "18446744073709551616", "1e20", "0.5", "2.0", "-0", "1e3", "9007199254740993"};
        k = cand[rng_below(r, m)];
        switch (rng_below(r, 4)) {
        case 0: snprintf(buf, sizeof buf, "%lu", (unsigned long)q); break;
        case 1: snprintf(buf, sizeof buf, "%lu", (unsigned long)(q + 1 + rng_below(r, 1000))); break;
        case 2: snprintf(buf, sizeof buf, "%lu", (unsigned long)rng_below(r, q + 1)); break;
        default: snprintf(buf, sizeof buf, "%s", fixed[rng_below(r, sizeof fixed / sizeof fixed[0])]); break;
        }
        desc_add(c, "index %s := %s (%lu control points)", ns.items[k].path, buf, (unsigned long)q);
        jv_replace(ns.items[k].v, jv_num(buf));
    }
    free(cand);
    free(ns.items);
}

static void m_geometry(rng_t *r, jv *root, fcase *c) {
    size_t q = count_q(root), i, j;
    double x, y, x2, y2;
    if (q < 2) return;
    i = rng_below(r, q);
    do j = rng_below(r, q);
    while (j == i);
    switch (rng_below(r, 12)) {
    case 0: /* coincident points */
        cp_get(root, j, &x, &y);
        cp_set(root, i, x, y);
        desc_add(c, "control point %lu := control point %lu (coincident)", (unsigned long)i, (unsigned long)j);
        break;
    case 1: { /* consecutive points of a rod coincide: a zero-length segment */
        jv *pts;
        if (random_rod(r, root, &pts) && pts && pts->n >= 2) {
            size_t k = rng_below(r, pts->n - 1);
            if (jv_is_int(pts->a[k]) && jv_is_int(pts->a[k + 1])) {
                size_t a = (size_t)jv_number(pts->a[k]), b = (size_t)jv_number(pts->a[k + 1]);
                if (a < q && b < q) {
                    cp_get(root, a, &x, &y);
                    cp_set(root, b, x, y);
                    desc_add(c, "zero-length rod segment: control point %lu := control point %lu", (unsigned long)b,
                             (unsigned long)a);
                }
            }
        }
        break;
    }
    case 2: { /* near-coincident */
        double eps = rng_log(r, 1e-13, 1e-5);
        cp_get(root, j, &x, &y);
        cp_set(root, i, x + eps, y - eps);
        desc_add(c, "control point %lu := control point %lu + %.3g (near-coincident)", (unsigned long)i,
                 (unsigned long)j, eps);
        break;
    }
    case 3: { /* sliver: i on the segment between two others, slightly off */
        size_t k;
        double off = rng_chance(r, 0.3) ? 0.0 : rng_log(r, 1e-12, 1e-3);
        do k = rng_below(r, q);
        while (q > 2 && (k == i || k == j));
        cp_get(root, j, &x, &y);
        cp_get(root, k, &x2, &y2);
        cp_set(root, i, 0.5 * (x + x2) + off, 0.5 * (y + y2) - off);
        desc_add(c, "control point %lu := midpoint of %lu and %lu + %.3g (sliver / touching)", (unsigned long)i,
                 (unsigned long)j, (unsigned long)k, off);
        break;
    }
    case 4: { /* scale everything */
        static const double f[] = {1e-9, 1e-6, 1e-3, 1e3, 1e5, 1e6, 2e7, -1.0, 0.0};
        double s = f[rng_below(r, sizeof f / sizeof f[0])];
        for (i = 0; i < q; i++) {
            cp_get(root, i, &x, &y);
            cp_set(root, i, x * s, y * s);
        }
        desc_add(c, "scale all control points by %g", s);
        break;
    }
    case 5: { /* flatten */
        double s = rng_chance(r, 0.5) ? 0.0 : rng_log(r, 1e-12, 1e-3);
        for (i = 0; i < q; i++) {
            cp_get(root, i, &x, &y);
            cp_set(root, i, x, y * s);
        }
        desc_add(c, "flatten: y *= %.3g", s);
        break;
    }
    case 6: { /* far point */
        static const double far[] = {1e7, -1e7, 9.999999e6, 1.0000001e7, 1e6, 5e3};
        double f = far[rng_below(r, 6)];
        cp_set(root, i, f, -f);
        desc_add(c, "control point %lu := (%g, %g)", (unsigned long)i, f, -f);
        break;
    }
    case 7: { /* jitter */
        double s = rng_log(r, 1e-6, 50.0);
        cp_get(root, i, &x, &y);
        cp_set(root, i, x + s * (2 * rng_unit(r) - 1), y + s * (2 * rng_unit(r) - 1));
        desc_add(c, "jitter control point %lu by %.3g", (unsigned long)i, s);
        break;
    }
    case 8: /* swap two points */
        cp_get(root, i, &x, &y);
        cp_get(root, j, &x2, &y2);
        cp_set(root, i, x2, y2);
        cp_set(root, j, x, y);
        desc_add(c, "swap control points %lu and %lu", (unsigned long)i, (unsigned long)j);
        break;
    case 9: /* collapse */
        for (i = 0; i < q; i++) cp_set(root, i, 0.0, 0.0);
        desc_add(c, "collapse all control points to (0, 0)");
        break;
    case 10: { /* a control point with three coordinates or one */
        jv *cp = root_arr(root, "control_points");
        jv *p = jv_new(J_ARR);
        size_t n = rng_below(r, 4), k;
        for (k = 0; k < n; k++) jv_push(p, jv_int((long long)k));
        jv_replace(cp->a[i], p);
        desc_add(c, "control point %lu has %lu coordinates", (unsigned long)i, (unsigned long)n);
        break;
    }
    default: { /* rotate by a tiny / large angle: valid, different rounding */
        double a = rng_unit(r) * 6.283185307179586;
        for (i = 0; i < q; i++) {
            cp_get(root, i, &x, &y);
            cp_set(root, i, cos(a) * x - sin(a) * y, sin(a) * x + cos(a) * y);
        }
        desc_add(c, "rotate the layout by %.6f rad", a);
        break;
    }
    }
}

static jv *rod_obj(const size_t *pts, size_t n, int closed) {
    jv *o = jv_new(J_OBJ), *p = jv_new(J_ARR);
    size_t k;
    for (k = 0; k < n; k++) jv_push(p, jv_int((long long)pts[k]));
    jv_add(o, "points", p);
    if (closed) jv_add(o, "closed", jv_bool(1));
    return o;
}

static void m_rod(rng_t *r, jv *root, fcase *c) {
    jv *rods = root_arr(root, "rods");
    size_t q = count_q(root);
    jv *pts = NULL, *rod;
    if (!rods || q == 0) return;
    rod = random_rod(r, root, &pts);
    switch (rng_below(r, 11)) {
    case 0: {
        size_t i = rng_below(r, q), p[2];
        p[0] = p[1] = i;
        jv_push(rods, rod_obj(p, 2, 0));
        desc_add(c, "add zero-length rod [%lu, %lu]", (unsigned long)i, (unsigned long)i);
        break;
    }
    case 1:
        if (pts && pts->n) {
            size_t k = rng_below(r, pts->n);
            jv_insert_at(pts, k, jv_clone(pts->a[k]));
            desc_add(c, "repeat point %lu of a rod (consecutive duplicate)", (unsigned long)k);
        }
        break;
    case 2:
        if (pts && pts->n >= 3) { /* visit an earlier point again: self-touching */
            size_t k = 1 + rng_below(r, pts->n - 1), e = rng_below(r, k);
            jv_insert_at(pts, k, jv_clone(pts->a[e]));
            desc_add(c, "self-touching rod: insert its point %lu again at position %lu", (unsigned long)e,
                     (unsigned long)k);
        }
        break;
    case 3: {
        size_t n = rng_below(r, 3), p[2] = {0, 1 % q};
        jv_push(rods, rod_obj(p, n, n == 2 && rng_chance(r, 0.5)));
        desc_add(c, "add a rod with %lu points", (unsigned long)n);
        break;
    }
    case 4:
        if (rod) {
            jv_push(rods, jv_clone(rod));
            desc_add(c, "duplicate a rod (overlapping rods)");
        }
        break;
    case 5:
        if (pts) {
            size_t a = 0, b = pts->n ? pts->n - 1 : 0;
            while (a < b) {
                jv *t = pts->a[a];
                pts->a[a++] = pts->a[b];
                pts->a[b--] = t;
            }
            desc_add(c, "reverse a rod");
        }
        break;
    case 6: {
        size_t p[2];
        p[0] = rng_below(r, q);
        p[1] = rng_below(r, q);
        jv_push(rods, rod_obj(p, 2, 0));
        desc_add(c, "add rod [%lu, %lu]", (unsigned long)p[0], (unsigned long)p[1]);
        break;
    }
    case 7:
        if (rod) {
            const char *key = rng_chance(r, 0.5) ? "closed" : "ghost";
            jv *cur = jv_get(rod, key);
            jv_put(rod, key, jv_bool(!(cur && cur->t == J_BOOL && cur->b)));
            desc_add(c, "toggle %s of a rod", key);
        }
        break;
    case 8: {
        size_t k;
        for (k = 0; k < rods->n; k++)
            if (rods->a[k]->t == J_OBJ) jv_put(rods->a[k], "ghost", jv_bool(1));
        desc_add(c, "all rods ghost");
        break;
    }
    case 9:
        if (rods->n) {
            size_t k = rng_below(r, rods->n);
            jv_remove_at(rods, k);
            desc_add(c, "remove rod %lu", (unsigned long)k);
        }
        break;
    default:
        if (pts && pts->n) { /* traverse the rod many times */
            size_t times = 2 + rng_below(r, 200), n0 = pts->n, t, k;
            for (t = 1; t < times; t++)
                for (k = 0; k < n0; k++) jv_push(pts, jv_clone(pts->a[k]));
            desc_add(c, "repeat a rod's point list %lu times (%lu points)", (unsigned long)times,
                     (unsigned long)pts->n);
        }
        break;
    }
}

static void m_long(rng_t *r, jv *root, fcase *c) {
    size_t q = count_q(root);
    switch (rng_below(r, 8)) {
    case 0: { /* many control points */
        static const size_t lens[] = {1000, 20000, 100000, 100001, 150000};
        size_t L = lens[rng_below(r, 5)], k;
        jv *cp = root_arr(root, "control_points");
        if (!cp) return;
        for (k = cp->n; k < L; k++) jv_push(cp, point(1000.0 + (double)k, -1000.0 - 0.5 * (double)k));
        desc_add(c, "%lu control points (extra ones unused)", (unsigned long)L);
        break;
    }
    case 1: { /* a big valid polygon: N points on a circle, one closed rod */
        static const size_t ns[] = {3, 100, 1000, 5000, 20000};
        size_t N = ns[rng_below(r, 5)], k;
        double R = rng_chance(r, 0.5) ? 60.0 : 0.05 * (double)N;
        jv *cp = jv_new(J_ARR), *rods = jv_new(J_ARR), *rod = jv_new(J_OBJ), *pts = jv_new(J_ARR);
        jv *w = jv_get(root, "widths");
        for (k = 0; k < N; k++) {
            double a = 6.283185307179586 * (double)k / (double)N;
            jv_push(cp, point(R * cos(a), R * sin(a)));
            jv_push(pts, jv_int((long long)k));
        }
        jv_add(rod, "points", pts);
        jv_add(rod, "closed", jv_bool(1));
        jv_push(rods, rod);
        jv_put(root, "control_points", cp);
        jv_put(root, "rods", rods);
        jv_put(root, "splits", jv_new(J_ARR));
        jv_put(root, "anchors", jv_new(J_ARR));
        jv_put(root, "constraints", jv_new(J_ARR));
        if (w && w->t == J_OBJ) {
            jv_put(w, "normal", jv_num("0.6"));
            jv_put(w, "binormal", jv_num("3.0"));
        }
        {
            jv *init = jv_get(root, "initial");
            if (init && init->t == J_OBJ) jv_put(root, "initial", jv_new(J_OBJ));
        }
        desc_add(c, "circle of %lu control points, radius %g, one closed rod", (unsigned long)N, R);
        break;
    }
    case 2: { /* many holes */
        jv *m = jv_get(root, "membrane"), *holes;
        size_t L = rng_chance(r, 0.5) ? 1000 : 20000, k;
        if (!m || m->t != J_OBJ) return;
        holes = jv_new(J_ARR);
        for (k = 0; k < L; k++) jv_push(holes, point(1e4 + (double)k, 1e4));
        jv_put(m, "holes", holes);
        desc_add(c, "%lu holes (outside the fabric)", (unsigned long)L);
        break;
    }
    case 3: { /* widths array of a wrong / huge length */
        jv *w = jv_get(root, "widths"), *arr;
        size_t L = rng_chance(r, 0.5) ? q + 1 : 100000 + rng_below(r, 2), k;
        if (!w || w->t != J_OBJ) return;
        arr = jv_new(J_ARR);
        for (k = 0; k < L; k++) jv_push(arr, jv_num("0.6"));
        jv_put(w, rng_chance(r, 0.5) ? "normal" : "binormal", arr);
        desc_add(c, "widths array of length %lu (%lu control points)", (unsigned long)L, (unsigned long)q);
        break;
    }
    case 4: { /* long name */
        size_t L = rng_chance(r, 0.5) ? 100000 : 5000000;
        char *s = (char *)xmalloc(L + 1);
        memset(s, 'n', L);
        s[L] = '\0';
        jv_put(root, "name", jv_str(s));
        free(s);
        desc_add(c, "name of %lu characters", (unsigned long)L);
        break;
    }
    case 5: { /* many anchors */
        jv *an = jv_new(J_ARR);
        size_t L = 1000 + rng_below(r, 20000), k;
        for (k = 0; k < L; k++) {
            jv *a = jv_new(J_OBJ), *p = jv_new(J_ARR);
            jv_push(p, jv_int((long long)rng_below(r, q ? q : 1)));
            jv_add(a, "points", p);
            jv_push(an, a);
        }
        jv_put(root, "anchors", an);
        desc_add(c, "%lu point anchors", (unsigned long)L);
        break;
    }
    case 6: { /* many rods between neighbouring control points */
        jv *rods = root_arr(root, "rods");
        size_t L = 100 + rng_below(r, 100000), k;
        if (!rods || q < 2) return;
        for (k = 0; k < L; k++) {
            size_t p[2];
            p[0] = k % q;
            p[1] = (k + 1) % q;
            jv_push(rods, rod_obj(p, 2, 0));
        }
        desc_add(c, "%lu extra rods along consecutive control points", (unsigned long)L);
        break;
    }
    default: { /* long splits list */
        jv *sp = jv_new(J_ARR);
        size_t L = 1000 + rng_below(r, 100000), k;
        for (k = 0; k < L; k++) jv_push(sp, jv_int((long long)rng_below(r, q ? q : 1)));
        jv_put(root, "splits", sp);
        desc_add(c, "%lu splits", (unsigned long)L);
        break;
    }
    }
}

static void m_deep(rng_t *r, jv *root, fcase *c) {
    static const size_t depths[] = {2, 64, 126, 127, 128, 129, 130, 1000, 100000, 1000000};
    size_t d = depths[rng_below(r, sizeof depths / sizeof depths[0])], k;
    int obj = rng_chance(r, 0.3);
    sbuf b = {0};
    jnodes ns = {0};
    for (k = 0; k < d; k++) sb_puts(&b, obj ? "{\"a\":" : "[");
    sb_puts(&b, "1");
    for (k = 0; k < d; k++) sb_puts(&b, obj ? "}" : "]");
    jn_collect(&ns, root, 4096);
    if (ns.n > 1) {
        k = 1 + rng_below(r, ns.n - 1);
        desc_add(c, "%s := %lu levels of %s nesting", ns.items[k].path, (unsigned long)d, obj ? "object" : "array");
        jv_replace(ns.items[k].v, jv_raw(b.p, b.n));
        /* depth of the node itself adds to the nesting; RAW marks "deep" for the oracle */
    }
    free(ns.items);
    free(b.p);
}

static void m_unknown_key(rng_t *r, jv *root, fcase *c) {
    static const char *const keys[] = {"foo", "Kps", "rods ", "", "closedd", "points", "young", "z", "\\u006b\\u0070\\u0073",
                                       "kps2", "ghost", "offset", "membrane_edge", "comment", "$schema"};
    jnodes ns = {0};
    size_t k, tries;
    jn_collect(&ns, root, 4096);
    for (tries = 0; tries < 30; tries++) {
        k = rng_below(r, ns.n);
        if (ns.items[k].v->t == J_OBJ) {
            const char *key = keys[rng_below(r, sizeof keys / sizeof keys[0])];
            desc_add(c, "add key \"%s\" to %s", key, ns.items[k].path[0] ? ns.items[k].path : "the root");
            jv_add(ns.items[k].v, key, random_value(r, -1));
            break;
        }
    }
    free(ns.items);
}

static void m_resolution(rng_t *r, jv *root, fcase *c) {
    jv *res = jv_get(root, "resolution");
    const char *key = rng_chance(r, 0.5) ? "rod_edge" : "membrane_edge";
    double v;
    if (!res || res->t != J_OBJ) return;
    if (rng_chance(r, 0.15)) {
        size_t i;
        for (i = 0; i < res->n; i++)
            if (strcmp(res->k[i], key) == 0) {
                jv_remove_at(res, i);
                break;
            }
        desc_add(c, "delete resolution.%s", key);
        return;
    }
    v = rng_chance(r, 0.8) ? rng_log(r, 0.3, 200.0) : rng_log(r, 1e-4, 1e4);
    jv_put(res, key, jv_numf(v));
    desc_add(c, "resolution.%s := %.6g", key, v);
}

static void m_splice(rng_t *r, jv *root, fcase *c) {
    jnodes a = {0}, b = {0};
    size_t d = rng_below(r, g_n), i, j;
    jn_collect(&a, root, 4096);
    jn_collect(&b, g_doms[d], 4096);
    if (a.n > 1 && b.n > 1) {
        i = 1 + rng_below(r, a.n - 1);
        /* prefer a node with the same path */
        j = 1 + rng_below(r, b.n - 1);
        {
            size_t k;
            if (rng_chance(r, 0.7))
                for (k = 1; k < b.n; k++)
                    if (strcmp(b.items[k].path, a.items[i].path) == 0) {
                        j = k;
                        break;
                    }
        }
        desc_add(c, "%s := %s of %s", a.items[i].path, b.items[j].path, g_names[d]);
        jv_replace(a.items[i].v, jv_clone(b.items[j].v));
    }
    free(a.items);
    free(b.items);
}

static void m_empty(rng_t *r, jv *root, fcase *c) {
    jnodes ns = {0};
    size_t k, tries;
    jn_collect(&ns, root, 4096);
    for (tries = 0; tries < 30; tries++) {
        k = rng_below(r, ns.n);
        if ((ns.items[k].v->t == J_ARR || ns.items[k].v->t == J_OBJ) && ns.items[k].v->n > 0) {
            desc_add(c, "empty %s", ns.items[k].path[0] ? ns.items[k].path : "the root");
            jv_replace(ns.items[k].v, jv_new(ns.items[k].v->t));
            break;
        }
    }
    free(ns.items);
}

static void m_material(rng_t *r, jv *root, fcase *c) {
    jv *m = jv_get(root, "membrane"), *mat;
    if (!m || m->t != J_OBJ) {
        if (rng_chance(r, 0.5)) {
            jv *rm = jv_get(root, "rod_material");
            if (rm && rm->t == J_OBJ) {
                static const char *const pv[] = {"0.5", "0.4999999", "-1", "-0.9999", "1", "0"};
                const char *v = pv[rng_below(r, 6)];
                jv_put(rm, "poisson", jv_num(v));
                desc_add(c, "rod_material.poisson := %s", v);
            }
        }
        return;
    }
    switch (rng_below(r, 7)) {
    case 0: {
        double t = rng_log(r, 1e-9, 1e3);
        mat = jv_new(J_OBJ);
        jv_add(mat, "model", jv_str("tension"));
        jv_add(mat, "tension", jv_numf(t));
        jv_put(m, "material", mat);
        desc_add(c, "membrane.material := tension %.3g", t);
        break;
    }
    case 1: {
        jv *y = jv_new(J_ARR);
        size_t n = rng_chance(r, 0.7) ? 2 : rng_below(r, 4);
        size_t k;
        for (k = 0; k < n; k++) jv_push(y, jv_numf(rng_log(r, 1e-3, 1.0)));
        mat = jv_new(J_OBJ);
        jv_add(mat, "model", jv_str("stvk"));
        jv_add(mat, "young", y);
        jv_add(mat, "poisson", jv_numf(rng_unit(r) * 0.6 - 0.05));
        if (rng_chance(r, 0.8)) jv_add(mat, "shear", jv_numf(rng_log(r, 1e-4, 1.0)));
        if (rng_chance(r, 0.8)) jv_add(mat, "direction", jv_numf(rng_unit(r) * 720.0 - 360.0));
        jv_put(m, "material", mat);
        desc_add(c, "membrane.material := orthotropic stvk with %lu young values", (unsigned long)n);
        break;
    }
    case 2: {
        static const char *const models[] = {"neo-hookean", "", "STVK", "tension ", "stvk"};
        mat = jv_get(m, "material");
        if (mat && mat->t == J_OBJ) {
            const char *mo = models[rng_below(r, 5)];
            jv_put(mat, "model", jv_str(mo));
            desc_add(c, "membrane.material.model := \"%s\"", mo);
        }
        break;
    }
    case 3: {
        static const char *const st[] = {"0", "1e-9", "1", "0.5", "1e9", "1.3", "100"};
        const char *v = st[rng_below(r, 7)];
        jv_put(m, "stretch", jv_num(v));
        desc_add(c, "membrane.stretch := %s", v);
        break;
    }
    case 4: {
        static const char *const th[] = {"0", "1e-9", "1e3", "1e9"};
        const char *v = th[rng_below(r, 4)];
        jv_put(m, "thickness", jv_num(v));
        desc_add(c, "membrane.thickness := %s", v);
        break;
    }
    case 5: {
        static const char *const be[] = {"0", "-1", "1e9", "1e-9", "0.0"};
        const char *v = be[rng_below(r, 5)];
        jv_put(m, "bending", jv_num(v));
        desc_add(c, "membrane.bending := %s", v);
        break;
    }
    default:
        jv_put(root, "membrane", jv_new(J_NULL));
        desc_add(c, "membrane := null (rod-only)");
        break;
    }
}

static jv *selection(rng_t *r, jv *root, int with_offset) {
    jv *o = jv_new(J_OBJ);
    size_t q = count_q(root), k;
    jv *rods = root_arr(root, "rods");
    switch (rng_below(r, 5)) {
    case 0: {
        jv *p = jv_new(J_ARR);
        size_t n = rng_below(r, 4);
        for (k = 0; k < n; k++) jv_push(p, jv_int((long long)rng_below(r, q ? q + 1 : 1)));
        jv_add(o, "points", p);
        break;
    }
    case 1: {
        jv *p = jv_new(J_ARR);
        jv_push(p, jv_int((long long)rng_below(r, rods && rods->n ? rods->n + 1 : 1)));
        jv_add(o, "rods", p);
        break;
    }
    case 2: { /* a region polygon: triangle, degenerate, bow-tie or huge */
        jv *reg = jv_new(J_ARR);
        double x, y;
        cp_get(root, rng_below(r, q ? q : 1), &x, &y);
        if (!isfinite(x)) x = y = 0.0;
        switch (rng_below(r, 4)) {
        case 0:
            jv_push(reg, point(x - 5, y - 5));
            jv_push(reg, point(x + 5, y - 5));
            jv_push(reg, point(x, y + 5));
            break;
        case 1:
            jv_push(reg, point(x - 5, y));
            jv_push(reg, point(x, y));
            jv_push(reg, point(x + 5, y));
            break;
        case 2:
            jv_push(reg, point(x - 5, y - 5));
            jv_push(reg, point(x + 5, y + 5));
            jv_push(reg, point(x + 5, y - 5));
            jv_push(reg, point(x - 5, y + 5));
            break;
        default:
            jv_push(reg, point(-1e6, -1e6));
            jv_push(reg, point(1e6, -1e6));
            jv_push(reg, point(0, 1e6));
            break;
        }
        jv_add(o, "region", reg);
        break;
    }
    case 3: /* nothing selected, or two selectors */
        if (rng_chance(r, 0.5)) {
            jv *p = jv_new(J_ARR);
            jv_push(p, jv_int(0));
            jv_add(o, "points", p);
            p = jv_new(J_ARR);
            jv_push(p, jv_int(0));
            jv_add(o, "rods", p);
        }
        break;
    default: {
        jv *p = jv_new(J_ARR);
        jv_push(p, jv_int(0));
        jv_add(o, "points", p);
        break;
    }
    }
    if (with_offset && rng_chance(r, 0.7)) {
        jv *off = jv_new(J_ARR);
        size_t n = rng_chance(r, 0.85) ? 3 : rng_below(r, 5);
        static const double big[] = {0.0, 1.0, 30.0, -30.0, 1e3, 1e6, 1e300};
        for (k = 0; k < n; k++) jv_push(off, jv_numf(big[rng_below(r, 7)] * (rng_chance(r, 0.5) ? 1 : rng_unit(r))));
        jv_add(o, "offset", off);
    }
    return o;
}

static void m_anchor(rng_t *r, jv *root, fcase *c) {
    int constraint = rng_chance(r, 0.35);
    const char *key = constraint ? "constraints" : "anchors";
    jv *arr = root_arr(root, key);
    if (!arr) {
        arr = jv_new(J_ARR);
        jv_put(root, key, arr);
    }
    jv_push(arr, selection(r, root, !constraint));
    desc_add(c, "add a %s entry", key);
}

static void m_holes(rng_t *r, jv *root, fcase *c) {
    jv *m = jv_get(root, "membrane"), *holes;
    double x, y;
    size_t q = count_q(root);
    if (!m || m->t != J_OBJ) return;
    holes = jv_get(m, "holes");
    if (!holes || holes->t != J_ARR) {
        holes = jv_new(J_ARR);
        jv_put(m, "holes", holes);
    }
    cp_get(root, rng_below(r, q ? q : 1), &x, &y);
    if (!isfinite(x)) x = y = 0.0;
    switch (rng_below(r, 4)) {
    case 0: jv_push(holes, point(x, y)); desc_add(c, "hole seed exactly on a control point"); break;
    case 1: jv_push(holes, point(0, 0)); desc_add(c, "hole seed at the origin"); break;
    case 2: jv_push(holes, point(1e6, 1e6)); desc_add(c, "hole seed outside"); break;
    default: jv_push(holes, point(0.5 * x, 0.5 * y)); desc_add(c, "hole seed halfway to a control point"); break;
    }
}

static void m_initial(rng_t *r, jv *root, fcase *c) {
    jv *init = jv_new(J_OBJ);
    size_t q = count_q(root), k, n;
    switch (rng_below(r, 4)) {
    case 0: {
        static const char *const b[] = {"up", "down", "sideways", "UP", ""};
        const char *v = b[rng_below(r, 5)];
        jv_add(init, "buckle", jv_str(v));
        desc_add(c, "initial.buckle := \"%s\"", v);
        break;
    }
    case 1: {
        jv *z = jv_new(J_ARR);
        n = rng_chance(r, 0.7) ? q : q + rng_below(r, 3) - 1;
        for (k = 0; k < n; k++) jv_push(z, jv_numf(rng_unit(r) * 10.0 - 5.0));
        jv_add(init, "z", z);
        desc_add(c, "initial.z: %lu values (%lu control points)", (unsigned long)n, (unsigned long)q);
        break;
    }
    case 2: {
        jv *z = jv_new(J_ARR);
        for (k = 0; k < q; k++) jv_push(z, jv_num(k == 0 ? SPECIAL_NUMBERS[rng_below(r, N_SPECIAL)] : "0"));
        jv_add(init, "z", z);
        jv_add(init, "buckle", jv_str("down"));
        desc_add(c, "initial: z with a special first value and buckle");
        break;
    }
    default:
        desc_add(c, "initial := {}");
        break;
    }
    jv_put(root, "initial", init);
}

static void m_widths(rng_t *r, jv *root, fcase *c) {
    jv *w = jv_get(root, "widths"), *wb = jv_get(root, "width_bounds");
    size_t q = count_q(root), k;
    double lo = 0.1, hi = 5.0;
    if (wb && wb->t == J_ARR && wb->n == 2) {
        lo = jv_number(wb->a[0]);
        hi = jv_number(wb->a[1]);
    }
    if (!w || w->t != J_OBJ) return;
    switch (rng_below(r, 5)) {
    case 0: { /* per-point, within bounds */
        jv *arr = jv_new(J_ARR);
        for (k = 0; k < q; k++) jv_push(arr, jv_numf(lo + (hi - lo) * rng_unit(r)));
        jv_put(w, rng_chance(r, 0.5) ? "normal" : "binormal", arr);
        desc_add(c, "per-point widths within the bounds");
        break;
    }
    case 1: { /* exactly at / just outside the bounds */
        static const double f[] = {1.0, 1.0 + 1e-15, 1.0 - 1e-15, 1.0 + 1e-9, 1.0 - 1e-9};
        int at_hi = rng_chance(r, 0.5);
        double v = (at_hi ? hi : lo) * f[rng_below(r, 5)];
        jv_put(w, rng_chance(r, 0.5) ? "normal" : "binormal", jv_numf(v));
        desc_add(c, "a width := %.17g (bounds [%g, %g])", v, lo, hi);
        break;
    }
    case 2:
        jv_put(root, "width_bounds", rng_chance(r, 0.5) ? (wb = jv_new(J_ARR), jv_push(wb, jv_numf(hi)), jv_push(wb, jv_numf(lo)), wb)
                                                        : (wb = jv_new(J_ARR), jv_push(wb, jv_numf(lo)), wb));
        desc_add(c, "width_bounds inverted or of length 1");
        break;
    case 3:
        jv_put(w, "normal", jv_num("0"));
        desc_add(c, "widths.normal := 0");
        break;
    default: {
        double v = rng_log(r, 1e-9, 1e9);
        jv_put(w, "binormal", jv_numf(v));
        desc_add(c, "widths.binormal := %.3g", v);
        break;
    }
    }
}

static void m_splits(rng_t *r, jv *root, fcase *c) {
    jv *sp = root_arr(root, "splits");
    size_t q = count_q(root), k, n = 1 + rng_below(r, 3);
    if (!sp) {
        sp = jv_new(J_ARR);
        jv_put(root, "splits", sp);
    }
    for (k = 0; k < n; k++) {
        size_t i = rng_chance(r, 0.9) ? rng_below(r, q ? q : 1) : q;
        jv_push(sp, jv_int((long long)i));
        if (rng_chance(r, 0.2)) jv_push(sp, jv_int((long long)i)); /* duplicate */
    }
    desc_add(c, "add %lu splits", (unsigned long)n);
}

typedef void (*mutator)(rng_t *, jv *, fcase *);
static const struct {
    mutator f;
    int weight;
} MUTATORS[] = {
    {m_delete_key, 10}, {m_dup_key, 6},  {m_swap_type, 10}, {m_number, 14}, {m_index, 10}, {m_geometry, 16},
    {m_rod, 12},        {m_long, 3},     {m_deep, 3},       {m_unknown_key, 5}, {m_resolution, 4}, {m_splice, 6},
    {m_empty, 4},       {m_material, 6}, {m_anchor, 6},     {m_holes, 4},   {m_initial, 4}, {m_widths, 6},
    {m_splits, 4},
};
#define N_MUTATORS (sizeof MUTATORS / sizeof MUTATORS[0])

/* ---- byte-level damage ---- */
static void b_damage(rng_t *r, fcase *c) {
    sbuf *b = &c->text;
    size_t n = b->n, pos = rng_below(r, n + 1);
    c->byte_level = 1;
    switch (rng_below(r, 10)) {
    case 0: { /* truncate */
        size_t cut = rng_below(r, n);
        b->n = cut;
        b->p[cut] = '\0';
        c->must_parse = 1;
        desc_add(c, "truncate to %lu of %lu bytes", (unsigned long)cut, (unsigned long)n);
        break;
    }
    case 1: { /* invalid UTF-8 */
        static const char *const seqs[] = {"\xff", "\xc0\x80", "\xed\xa0\x80", "\xf4\x90\x80\x80", "\x80",
                                           "\xe2\x82", "\xfe\xfe", "\xc3\x28", "\xf0\x28\x8c\x28"};
        size_t k = rng_below(r, sizeof seqs / sizeof seqs[0]);
        const char *s = seqs[k];
        size_t sl = strlen(s);
        sb_reserve(b, sl);
        memmove(b->p + pos + sl, b->p + pos, n - pos + 1);
        memcpy(b->p + pos, s, sl);
        b->n += sl;
        c->must_parse = 1;
        c->need_utf8 = 1;
        desc_add(c, "insert invalid UTF-8 sequence #%lu at byte %lu", (unsigned long)k, (unsigned long)pos);
        break;
    }
    case 2: { /* bit flips */
        c->repairable = 1;
        size_t k, m = 1 + rng_below(r, 8);
        for (k = 0; k < m && n; k++) b->p[rng_below(r, n)] ^= (char)(1u << rng_below(r, 8));
        desc_add(c, "flip %lu bits", (unsigned long)m);
        break;
    }
    case 3: { /* insert a structural character or NUL */
        c->repairable = 1;
        static const char chars[] = ",:[]{}\"\\0123456789eE+-. \t\n";
        char ch = rng_chance(r, 0.1) ? '\0' : chars[rng_below(r, sizeof chars - 1)];
        sb_reserve(b, 1);
        memmove(b->p + pos + 1, b->p + pos, n - pos + 1);
        b->p[pos] = ch;
        b->n += 1;
        desc_add(c, "insert byte 0x%02x at %lu", (unsigned)(unsigned char)ch, (unsigned long)pos);
        break;
    }
    case 4: { /* delete a range */
        c->repairable = 1;
        size_t m = 1 + rng_below(r, 16);
        if (pos + m > n) m = n - pos;
        memmove(b->p + pos, b->p + pos + m, n - pos - m + 1);
        b->n -= m;
        desc_add(c, "delete %lu bytes at %lu", (unsigned long)m, (unsigned long)pos);
        break;
    }
    case 5: { /* bad escapes in the name string */
        static const char *const esc[] = {"\\ud800", "\\udc00\\ud800", "\\u0000", "\\x41", "\\uZZZZ", "\x01", "\\",
                                          "\\u00e9", "\\/", "\t"};
        const char *s = esc[rng_below(r, sizeof esc / sizeof esc[0])];
        char *q = strstr(b->p, "\"name\"");
        size_t sl = strlen(s), at;
        if (!q) break;
        q = strchr(q + 6, '"');
        if (!q) break;
        at = (size_t)(q - b->p) + 1;
        sb_reserve(b, sl);
        memmove(b->p + at + sl, b->p + at, n - at + 1);
        memcpy(b->p + at, s, sl);
        b->n += sl;
        desc_add(c, "name starts with escape/raw \"%s\"", s[0] == '\x01' ? "\\x01" : s[0] == '\t' ? "\\t(raw)" : s);
        break;
    }
    case 6: /* BOM */
        c->must_parse = 1; /* serde_json does not skip a byte order mark */
        sb_reserve(b, 3);
        memmove(b->p + 3, b->p, n + 1);
        memcpy(b->p, "\xef\xbb\xbf", 3);
        b->n += 3;
        desc_add(c, "UTF-8 byte order mark");
        break;
    case 7: /* trailing garbage */
        sb_puts(b, rng_chance(r, 0.5) ? " }" : "\n{}");
        c->must_parse = 1;
        desc_add(c, "trailing garbage");
        break;
    case 8: /* leading/trailing whitespace only: still valid */
        {
            sbuf t = {0};
            sb_puts(&t, " \n\t\r ");
            sb_add(&t, b->p, b->n);
            sb_puts(&t, "\n\n");
            free(b->p);
            *b = t;
            desc_add(c, "surrounding whitespace");
        }
        break;
    default: /* empty or whitespace-only document */
        b->n = 0;
        if (rng_chance(r, 0.5)) sb_puts(b, "   ");
        b->p[b->n] = '\0';
        c->must_parse = 1;
        desc_add(c, "empty document");
        break;
    }
}

/* Valid JSON number text (RFC 8259). */
static int json_number_ok(const char *s) {
    const char *p = s;
    if (*p == '-') p++;
    if (*p == '0')
        p++;
    else if (*p >= '1' && *p <= '9')
        while (*p >= '0' && *p <= '9') p++;
    else
        return 0;
    if (*p == '.') {
        p++;
        if (!(*p >= '0' && *p <= '9')) return 0;
        while (*p >= '0' && *p <= '9') p++;
    }
    if (*p == 'e' || *p == 'E') {
        p++;
        if (*p == '+' || *p == '-') p++;
        if (!(*p >= '0' && *p <= '9')) return 0;
        while (*p >= '0' && *p <= '9') p++;
    }
    return *p == '\0';
}

/* Walk the DOM: is it certainly not JSON for serde_json (bad number text, f64 overflow, nesting
   deeper than 128), and does it nest at all deeper than that? */
static void dom_syntax(const jv *v, int depth, int *bad, int *deep, int *uncertain) {
    size_t i;
    if (v->t == J_NUM) {
        if (!json_number_ok(v->s))
            *bad = 1;
        else if (!isfinite(strtod(v->s, NULL)))
            *bad = 1; /* serde_json: number out of range */
    } else if (v->t == J_RAW) {
        /* deep nesting: the containers above the node + the RAW levels */
        size_t d = 0, k;
        for (k = 0; k < v->slen && v->s[k] != '1'; k++)
            if (v->s[k] == '[' || v->s[k] == '{') d++;
        if ((size_t)depth + d > 128) *deep = 1;
        if ((size_t)depth + d >= 126 && (size_t)depth + d <= 130) *uncertain = 1;
    } else if (v->t == J_ARR || v->t == J_OBJ) {
        for (i = 0; i < v->n; i++) dom_syntax(v->a[i], depth + 1, bad, deep, uncertain);
    }
}

/* Unknown or duplicate keys of an accepted design (schema of docs/DESIGN.md §3). Returns the path of the
   first unknown key in `unknown` (empty if none) and whether any object has a duplicate key. */
static int key_in(const char *k, const char *const *list) {
    for (; *list; list++)
        if (strcmp(k, *list) == 0) return 1;
    return 0;
}
/* A key's text with the simple escapes decoded (\uXXXX below 0x80, \\, \", \/). */
static void key_text(const char *k, char *out, size_t cap) {
    size_t n = 0;
    while (*k && n + 1 < cap) {
        if (k[0] == '\\' && k[1] == 'u' && isxdigit((unsigned char)k[2]) && isxdigit((unsigned char)k[3]) &&
            isxdigit((unsigned char)k[4]) && isxdigit((unsigned char)k[5])) {
            char hex[5] = {k[2], k[3], k[4], k[5], 0};
            long c = strtol(hex, NULL, 16);
            out[n++] = c > 0 && c < 0x80 ? (char)c : '?';
            k += 6;
        } else if (k[0] == '\\' && k[1]) {
            out[n++] = k[1];
            k += 2;
        } else {
            out[n++] = *k++;
        }
    }
    out[n] = '\0';
}

static void schema_walk(const jv *v, const char *ctx, char *unknown, size_t cap, int *dup) {
    static const char *const ROOT[] = {"kps", "name", "control_points", "widths", "width_bounds", "rods", "splits",
                                       "rod_material", "membrane", "resolution", "anchors", "constraints", "initial",
                                       NULL};
    static const char *const WIDTHS[] = {"normal", "binormal", NULL};
    static const char *const ROD[] = {"points", "closed", "ghost", NULL};
    static const char *const MAT[] = {"young", "poisson", NULL};
    static const char *const MEM[] = {"stretch", "thickness", "material", "bending", "holes", NULL};
    static const char *const FAB[] = {"model", "young", "poisson", "shear", "direction", "tension", NULL};
    static const char *const RES[] = {"rod_edge", "membrane_edge", NULL};
    static const char *const ANC[] = {"points", "rods", "region", "offset", NULL};
    static const char *const CON[] = {"points", "rods", "region", NULL};
    static const char *const INI[] = {"buckle", "z", NULL};
    const char *const *list = NULL;
    size_t i, j;
    if (v->t == J_OBJ) {
        if (strcmp(ctx, "") == 0) list = ROOT;
        else if (strcmp(ctx, "widths") == 0) list = WIDTHS;
        else if (strcmp(ctx, "rods[]") == 0) list = ROD;
        else if (strcmp(ctx, "rod_material") == 0) list = MAT;
        else if (strcmp(ctx, "membrane") == 0) list = MEM;
        else if (strcmp(ctx, "membrane.material") == 0) list = FAB;
        else if (strcmp(ctx, "resolution") == 0) list = RES;
        else if (strcmp(ctx, "anchors[]") == 0) list = ANC;
        else if (strcmp(ctx, "constraints[]") == 0) list = CON;
        else if (strcmp(ctx, "initial") == 0) list = INI;
        for (i = 0; i < v->n; i++) {
            char sub[128], ki[96], kj[96];
            key_text(v->k[i], ki, sizeof ki);
            for (j = 0; j < i; j++) {
                key_text(v->k[j], kj, sizeof kj);
                if (strcmp(ki, kj) == 0) *dup = 1;
            }
            if (list && !key_in(ki, list) && !unknown[0]) snprintf(unknown, cap, "%s%s%s", ctx, ctx[0] ? "." : "", ki);
            snprintf(sub, sizeof sub, "%s%s%s", ctx, ctx[0] ? "." : "", ki);
            schema_walk(v->a[i], sub, unknown, cap, dup);
        }
    } else if (v->t == J_ARR) {
        char sub[128];
        snprintf(sub, sizeof sub, "%s[]", ctx);
        for (i = 0; i < v->n; i++) schema_walk(v->a[i], sub, unknown, cap, dup);
    }
}

/* Regression inputs, run first as cases -N_REGRESSION .. -1 (library bugs found by this fuzzer). */
#define N_REGRESSION 3
static size_t design_index(const char *name) {
    size_t k;
    for (k = 0; k < g_n; k++)
        if (strcmp(g_names[k], name) == 0) return k;
    return 0;
}
static void gen_regression(long i, fcase *c) {
    jv *res;
    size_t k, q;
    c->dom = jv_clone(g_doms[design_index("square-frame.json")]);
    res = jv_get(c->dom, "resolution");
    q = count_q(c->dom);
    snprintf(c->desc, sizeof c->desc, "regression %ld: square-frame.json", i);
    switch (i) {
    case -3: /* the message must name resolution.rod_edge, not "layout bounding box cannot be meshed: TooLarge" */
        jv_put(res, "rod_edge", jv_num("1e300"));
        desc_add(c, "resolution.rod_edge := 1e300");
        break;
    case -2: /* 240 000 rod samples: the domain check is quadratic in them (minutes) */
        jv_put(res, "rod_edge", jv_num("0.002"));
        desc_add(c, "resolution.rod_edge := 0.002");
        break;
    default: /* the same through a large layout (120 m square, rod_edge 2 mm) */
        for (k = 0; k < q; k++) {
            double x, y;
            cp_get(c->dom, k, &x, &y);
            cp_set(c->dom, k, 1000.0 * x, 1000.0 * y);
        }
        desc_add(c, "scale all control points by 1000");
        break;
    }
    jv_write(c->dom, &c->text, 0);
}

/* Generate case i (deterministic in (seed, i)). */
static void gen_case(long i, fcase *c) {
    rng_t r;
    size_t d, k, nm;
    memset(c, 0, sizeof *c);
    if (i < 0) {
        gen_regression(i, c);
        return;
    }
    rng_seed(&r, g_seed, (uint64_t)i);
    d = rng_below(&r, g_n);
    c->dom = jv_clone(g_doms[d]);
    snprintf(c->desc, sizeof c->desc, "%s", g_names[d]);
    if (!rng_chance(&r, 0.02)) {
        int total = 0;
        for (k = 0; k < N_MUTATORS; k++) total += MUTATORS[k].weight;
        nm = 1;
        while (nm < 6 && rng_chance(&r, 0.45)) nm++;
        for (k = 0; k < nm; k++) {
            int pick = (int)rng_below(&r, (size_t)total), m = 0;
            while (pick >= MUTATORS[m].weight) pick -= MUTATORS[m++].weight;
            MUTATORS[m].f(&r, c->dom, c);
        }
    } else {
        desc_add(c, "unmutated");
    }
    jv_write(c->dom, &c->text, rng_chance(&r, 0.5));
    if (rng_chance(&r, 0.18)) b_damage(&r, c);
    if (rng_chance(&r, 0.0004)) { /* beyond the documented 64 MiB limit */
        size_t pad = (64u << 20) + 1 + rng_below(&r, 1000);
        sbuf t = {0};
        sb_reserve(&t, pad + c->text.n);
        memset(t.p, ' ', pad);
        t.n = pad;
        sb_add(&t, c->text.p, c->text.n);
        free(c->text.p);
        c->text = t;
        c->huge = 1;
        desc_add(c, "%lu bytes of leading whitespace (beyond 64 MiB)", (unsigned long)pad);
    }
    if (!c->text.p) sb_reserve(&c->text, 1);
}

static void free_case(fcase *c) {
    free(c->text.p);
    jv_free(c->dom);
    c->text.p = NULL;
    c->dom = NULL;
}

static void describe_case(long i, const char *dir, char *out, size_t cap) {
    fcase c;
    gen_case(i, &c);
    if (dir) {
        char name[128], *path;
        snprintf(name, sizeof name, "fuzz_design-case-%ld.json", i);
        path = join_path(dir, name);
        if (write_file(path, c.text.p, c.text.n))
            snprintf(out, cap, "%s; %lu bytes saved to %s", c.desc, (unsigned long)c.text.n, path);
        else
            snprintf(out, cap, "%s; %lu bytes (could not save to %s)", c.desc, (unsigned long)c.text.n, path);
        free(path);
    } else {
        snprintf(out, cap, "%s; %lu bytes", c.desc, (unsigned long)c.text.n);
    }
    free_case(&c);
}

/* ------------------------------------------------------------------------------------------ */
/* Checks of one case                                                                         */
/* ------------------------------------------------------------------------------------------ */

enum {
    C_CASES,
    C_OK,
    C_PARSE,
    C_INVALID,
    C_OTHER,
    C_BYTE,
    C_ROUNDTRIP,
    C_SCENE_TRY,
    C_SCENE_OK,
    C_SCENE_ERR,
    C_SCENE_HEAVY,
    C_STEP,
    C_STEP_OK,
    C_SOLVE,
    C_EXPORT,
    C_DUP_ACCEPTED,
    C_NO_PATH,
    C_MUST_PARSE,
    C_DEEP,
    C_HUGE,
    C_SETPARAM,
    C_EMPTY_SCENE,
    C_SLOW_SCENE
};
static const char *const COUNTER_NAMES[SUP_NCOUNT] = {
    "cases",
    "loaded (KPS_OK)",
    "KPS_ERROR_PARSE",
    "KPS_ERROR_INVALID_DESIGN",
    "other status (failure)",
    "cases with byte-level damage",
    "round trips checked",
    "kps_scene_new attempted",
    "scenes built",
    "kps_scene_new clean errors",
    "heavy designs not meshed (size estimate)",
    "kps_scene_step calls",
    "kps_scene_step KPS_OK",
    "short kps_scene_solve calls",
    "exports (SVG/OBJ/PLY)",
    "accepted with a duplicate key (finding)",
    "error messages without a JSON path (library bug)",
    "inputs certainly not JSON",
    "deep-nesting inputs",
    "inputs beyond 64 MiB",
    "set_parameters(own parameters) checks",
    "empty scenes (all rods ghost, no fabric)",
    "kps_scene_new slower than 5 s (finding)",
};
static const char *const PHASE_NAMES[SUP_NPHASE] = {"generate", "load", "round trip", "scene_new", "scene use", ""};

static long g_no_path_printed = 0;

/* "path: reason": the first token is a JSON path of known keys (rods[3].points[2], ...). */
static int message_has_path(const char *m) {
    static const char *const ROOT[] = {"kps", "name", "control_points", "widths", "width_bounds", "rods", "splits",
                                       "rod_material", "membrane", "resolution", "anchors", "constraints", "initial",
                                       "json", NULL};
    const char *p = m, *e;
    char first[64];
    size_t n;
    if (strncmp(p, "kps_design_from_json: ", 22) == 0) p += 22;
    if (strstr(p, ": unknown key")) return 1; /* "<key>: unknown key (allowed here: ...)" */
    e = p;
    while (*e && *e != ':' && *e != ' ' && *e != '.' && *e != '[') e++;
    n = (size_t)(e - p);
    if (n == 0 || n >= sizeof first) return 0;
    memcpy(first, p, n);
    first[n] = '\0';
    if (!key_in(first, ROOT)) return 0;
    return 1;
}

/* Counter-clockwise triangles in range; rod chains, control-point vertices. */
static void check_scene(KpsScene *s, KpsDesign *d, rng_t *r, const char *desc) {
    KpsSceneInfo info;
    size_t V, T, n = 0, k, q;
    double *xy = NULL, *xyz = NULL, *p = NULL;
    uint32_t *tri = NULL;
    size_t bad_tri = 0, bad_pos = 0, bad_cp = 0, bad_rod = 0;
    double scale = 1.0;
    memset(&info, 0, sizeof info);
    if (!CHECK_OK(kps_scene_info(s, &info))) return;
    V = info.vertices;
    T = info.triangles;
    CHECK_OK(kps_design_parameter_count(d, &n));
    q = n / 4;
    if (V == 0) sup_counters[C_EMPTY_SCENE]++; /* every rod a ghost and no fabric: nothing to simulate */
    CHECKF(info.parameters == n && V >= info.rod_vertices && info.dofs >= 3 * V && (V > 0 || T == 0),
           "kps_scene_info of [%s]: vertices %lu, rod vertices %lu, dofs %lu, parameters %lu (design %lu)", desc,
           (unsigned long)V, (unsigned long)info.rod_vertices, (unsigned long)info.dofs, (unsigned long)info.parameters,
           (unsigned long)n);
    xy = (double *)xmalloc((2 * V + 1) * sizeof(double));
    xyz = (double *)xmalloc((3 * V + 1) * sizeof(double));
    tri = (uint32_t *)xmalloc((3 * T + 1) * sizeof(uint32_t));
    p = (double *)xmalloc((n + 1) * sizeof(double));
    if (!CHECK_OK(kps_scene_layout_positions(s, xy, 2 * V)) || !CHECK_OK(kps_scene_positions(s, xyz, 3 * V)) ||
        !CHECK_OK(kps_scene_triangles(s, tri, 3 * T)) || !CHECK_OK(kps_design_get_parameters(d, p, n)))
        goto out;
    for (k = 0; k < 2 * q; k++)
        if (fabs(p[k]) > scale) scale = fabs(p[k]);
    {
        /* before a solve: the flat layout (z = 0 unless initial.z) */
        char *j = design_json_quiet(d);
        int has_z = j && strstr(j, "\"z\"") != NULL;
        free(j);
        for (k = 0; k < V; k++) {
            if (!isfinite(xy[2 * k]) || !isfinite(xy[2 * k + 1]) || !isfinite(xyz[3 * k + 2]) ||
                xyz[3 * k] != xy[2 * k] || xyz[3 * k + 1] != xy[2 * k + 1] || (!has_z && xyz[3 * k + 2] != 0.0))
                bad_pos++;
        }
    }
    for (k = 0; k < T; k++) {
        uint32_t a = tri[3 * k], b = tri[3 * k + 1], cc = tri[3 * k + 2];
        if (a >= V || b >= V || cc >= V || a == b || b == cc || a == cc) {
            bad_tri++;
            continue;
        }
        {
            double ar = (xy[2 * b] - xy[2 * a]) * (xy[2 * cc + 1] - xy[2 * a + 1]) -
                        (xy[2 * cc] - xy[2 * a]) * (xy[2 * b + 1] - xy[2 * a + 1]);
            if (!(ar > 0.0)) bad_tri++;
        }
    }
    for (k = 0; k < q; k++) {
        uint32_t v = 0xA5A5A5A5u;
        KpsStatus st = kps_scene_control_point_vertex(s, k, &v);
        if (st == KPS_OK) {
            if (v >= V || fabs(xy[2 * v] - p[2 * k]) > 1e-9 * scale || fabs(xy[2 * v + 1] - p[2 * k + 1]) > 1e-9 * scale)
                bad_cp++;
        } else if (st != KPS_ERROR_INVALID_ARGUMENT || v != 0xA5A5A5A5u) {
            bad_cp++;
        }
    }
    {
        uint32_t v = 0xA5A5A5A5u;
        CHECK_STATUS(kps_scene_control_point_vertex(s, q, &v), KPS_ERROR_INVALID_ARGUMENT);
    }
    for (k = 0; k < info.rods; k++) {
        size_t cnt = 0, i;
        uint32_t *idx;
        if (kps_scene_rod_vertices(s, k, NULL, 0, &cnt) != KPS_OK || cnt > V) {
            bad_rod++;
            continue;
        }
        idx = (uint32_t *)xmalloc((cnt + 1) * sizeof(uint32_t));
        if (kps_scene_rod_vertices(s, k, idx, cnt, &cnt) != KPS_OK) bad_rod++;
        for (i = 0; i < cnt; i++)
            if (idx[i] >= V) bad_rod++;
        free(idx);
    }
    {
        size_t cnt = 7;
        CHECK_STATUS(kps_scene_rod_vertices(s, info.rods, NULL, 0, &cnt), KPS_ERROR_INVALID_ARGUMENT);
    }
    CHECKF(bad_pos == 0, "[%s]: %lu vertices whose positions are not the flat layout before a solve (or not finite)", desc,
           (unsigned long)bad_pos);
    CHECKF(bad_tri == 0, "[%s]: %lu of %lu triangles out of range, repeated or not counter-clockwise in the layout", desc,
           (unsigned long)bad_tri, (unsigned long)T);
    CHECKF(bad_cp == 0, "[%s]: %lu control points whose vertex is out of range or not at the control point", desc,
           (unsigned long)bad_cp);
    CHECKF(bad_rod == 0, "[%s]: %lu bad rod chain answers", desc, (unsigned long)bad_rod);
    /* the scene's design is the design */
    {
        char *a = scene_design_json(s), *b = design_json_quiet(d);
        CHECKF(a && b && strcmp(a, b) == 0, "[%s]: kps_scene_get_design differs from the design it was built from", desc);
        free(a);
        free(b);
    }

    /* one step, rarely a short solve, rarely an export */
    if (V < 12000 && rng_chance(r, 0.25)) {
        KpsSolveReport rep;
        KpsStatus st;
        sup_phase(4);
        sentinel_report(&rep);
        sup_counters[C_STEP]++;
        st = kps_scene_step(s, &rep);
        CHECKF(status_in(st, ST(KPS_OK) | ST(KPS_ERROR_NUMERICAL) | ST(KPS_ERROR_NOT_CONVERGED)),
               "kps_scene_step on [%s] returned %s: %s", desc, kps_status_name(st), last_message());
        CHECKF(!report_untouched(&rep) && rep.status == st, "kps_scene_step on [%s]: report %s, status %s", desc,
               report_untouched(&rep) ? "not written" : kps_status_name(rep.status), kps_status_name(st));
        {
            double *after = positions_quiet(s, NULL);
            size_t bad = 0;
            if (after) {
                if (st == KPS_OK) {
                    sup_counters[C_STEP_OK]++;
                    for (k = 0; k < 3 * V; k++)
                        if (!isfinite(after[k])) bad++;
                    CHECKF(bad == 0, "kps_scene_step on [%s] returned KPS_OK with %lu non-finite coordinates", desc,
                           (unsigned long)bad);
                } else {
                    CHECKF(memcmp(after, xyz, 3 * V * sizeof(double)) == 0,
                           "kps_scene_step on [%s] failed (%s) but moved the positions by up to %.3e mm (a failed step "
                           "must leave the last accepted iterate)",
                           desc, kps_status_name(st), max_abs_diff(after, xyz, 3 * V));
                }
            }
            free(after);
        }
        if (V < 4000 && rng_chance(r, 0.2)) {
            KpsSolveOptions o;
            sup_counters[C_SOLVE]++;
            kps_solve_options_default(&o);
            o.max_iterations = 15;
            st = kps_scene_solve(s, &o, &rep);
            CHECKF(status_in(st, ST(KPS_OK) | ST(KPS_ERROR_NUMERICAL) | ST(KPS_ERROR_NOT_CONVERGED)),
                   "kps_scene_solve(15 iterations) on [%s] returned %s: %s", desc, kps_status_name(st), last_message());
            {
                double *after = positions_quiet(s, NULL);
                size_t bad = 0;
                for (k = 0; after && k < 3 * V; k++)
                    if (!isfinite(after[k])) bad++;
                CHECKF(after && bad == 0, "kps_scene_solve on [%s] left %lu non-finite coordinates", desc,
                       (unsigned long)bad);
                free(after);
            }
        }
    }
    if (rng_chance(r, 0.04)) {
        char name[64], *path;
        int which = (int)rng_below(r, 3);
        KpsStatus st;
        snprintf(name, sizeof name, "fuzz_design-export-%d.%s", (int)getpid(), which == 0 ? "svg" : which == 1 ? "obj" : "ply");
        path = join_path(g_dir, name);
        sup_counters[C_EXPORT]++;
        st = which == 0 ? kps_scene_write_svg_layout(s, path) : which == 1 ? kps_scene_write_obj(s, path) : kps_scene_write_ply(s, path);
        CHECKF(st == KPS_OK, "export %s of [%s] returned %s: %s", name, desc, kps_status_name(st), last_message());
        remove(path);
        free(path);
    }
out:
    free(xy);
    free(xyz);
    free(tri);
    free(p);
}

/* Rough size of the scene of an accepted design (from its canonical JSON): fabric vertices from
   the bounding-box area and membrane_edge, rod samples from the control-polygon length. */
static void estimate_size(const char *json, double *fabric, double *rod) {
    jv *d = jv_parse(json);
    jv *cp, *res, *rods;
    double minx = INFINITY, maxx = -INFINITY, miny = INFINITY, maxy = -INFINITY, me = 1.0, re = 1.0, len = 0.0;
    size_t i, k;
    *fabric = *rod = 1e18;
    if (!d) return;
    cp = root_arr(d, "control_points");
    res = jv_get(d, "resolution");
    rods = root_arr(d, "rods");
    if (cp && res && rods) {
        for (i = 0; i < cp->n; i++) {
            double x, y;
            cp_get(d, i, &x, &y);
            if (x < minx) minx = x;
            if (x > maxx) maxx = x;
            if (y < miny) miny = y;
            if (y > maxy) maxy = y;
        }
        me = jv_number(jv_get(res, "membrane_edge"));
        re = jv_number(jv_get(res, "rod_edge"));
        for (i = 0; i < rods->n; i++) {
            jv *pts = jv_get(rods->a[i], "points");
            for (k = 0; pts && k + 1 < pts->n; k++) {
                double x1, y1, x2, y2;
                cp_get(d, (size_t)jv_number(pts->a[k]), &x1, &y1);
                cp_get(d, (size_t)jv_number(pts->a[k + 1]), &x2, &y2);
                len += hypot(x2 - x1, y2 - y1) + re; /* ≥ 1 sample per segment */
            }
        }
        *fabric = jv_get(d, "membrane") && jv_get(d, "membrane")->t == J_OBJ
                      ? 2.0 * (maxx - minx) * (maxy - miny) / (me * me) + len / re
                      : 0.0;
        *rod = len / re;
    }
    jv_free(d);
}

static void run_case(long i) {
    fcase c;
    KpsDesign *d = (KpsDesign *)(uintptr_t)0xDEAD0000u;
    KpsStatus st;
    rng_t r;
    sup_case_begin(i);
    g_context = "fuzz_design";
    gen_case(i, &c);
    rng_seed(&r, g_seed ^ 0x5555u, (uint64_t)i);
    sup_counters[C_CASES]++;
    if (c.byte_level) sup_counters[C_BYTE]++;
    if (c.huge) sup_counters[C_HUGE]++;
    if (g_verbose) {
        printf("case %ld: %s (%lu bytes)\n", i, c.desc, (unsigned long)c.text.n);
        if (c.text.n < 20000) printf("%s\n", c.text.p);
        fflush(stdout);
    }
    {
        int bad = 0, deep = 0, uncertain = 0;
        dom_syntax(c.dom, 0, &bad, &deep, &uncertain);
        if ((bad || deep) && !c.repairable) c.must_parse = 1;
        if (deep) sup_counters[C_DEEP]++;
        if (uncertain && !bad && !c.byte_level) c.byte_level = 2; /* serde's exact limit: no oracle */
    }
    if (c.must_parse) sup_counters[C_MUST_PARSE]++;

    sup_phase(1);
    st = kps_design_from_json(c.text.p, c.text.n, &d);
    if (st == KPS_OK) {
        sup_counters[C_OK]++;
    } else if (st == KPS_ERROR_PARSE) {
        sup_counters[C_PARSE]++;
    } else if (st == KPS_ERROR_INVALID_DESIGN) {
        sup_counters[C_INVALID]++;
    } else {
        sup_counters[C_OTHER]++;
    }
    CHECKF(status_in(st, ST(KPS_OK) | ST(KPS_ERROR_PARSE) | ST(KPS_ERROR_INVALID_DESIGN)),
           "kps_design_from_json returned %s for case %ld [%s]: %s", kps_status_name(st), i, c.desc, last_message());
    if (c.must_parse)
        CHECKF(st == KPS_ERROR_PARSE, "case %ld [%s] is not JSON but kps_design_from_json returned %s (%s)", i, c.desc,
               kps_status_name(st), st == KPS_OK ? "accepted" : last_message());
    if (!c.byte_level && !c.must_parse && !c.huge)
        CHECKF(st != KPS_ERROR_PARSE,
               "case %ld [%s] is well-formed JSON but kps_design_from_json returned KPS_ERROR_PARSE: %s", i, c.desc,
               last_message());
    if (st != KPS_OK) {
        const char *m = last_message();
        CHECKF(d == (KpsDesign *)(uintptr_t)0xDEAD0000u, "kps_design_from_json wrote *out_design on failure (case %ld)", i);
        CHECKF(message_names_call("kps_design_from_json"),
               "case %ld [%s]: the error message does not name the call and a reason: \"%s\"", i, c.desc, m);
        if (st == KPS_ERROR_PARSE && !c.huge)
            CHECKF(strstr(m, "line") || strstr(m, "UTF-8"),
                   "case %ld [%s]: a parse error message without line/column or UTF-8: \"%s\"", i, c.desc, m);
        if (c.need_utf8 && st == KPS_ERROR_PARSE)
            CHECKF(strstr(m, "UTF-8") != NULL, "case %ld [%s]: invalid UTF-8 reported as \"%s\"", i, c.desc, m);
        if (c.huge) CHECKF(strstr(m, "limit") != NULL, "case %ld: a > 64 MiB document rejected with \"%s\"", i, m);
        if (st == KPS_ERROR_INVALID_DESIGN && !message_has_path(m)) {
            sup_counters[C_NO_PATH]++;
            if (g_no_path_printed++ < 5)
                KNOWN_BUG(message_has_path(m),
                          "case %ld [%s]: kps_design_from_json returned KPS_ERROR_INVALID_DESIGN with a message that names "
                          "no JSON path: \"%s\" (docs/DESIGN.md §3: every error names the JSON path and the reason)",
                          i, c.desc, m);
        }
        goto done;
    }

    /* accepted: no unknown keys; duplicates are worth knowing about */
    if (!c.byte_level && c.dom) {
        char unknown[160] = "";
        int dup = 0;
        schema_walk(c.dom, "", unknown, sizeof unknown, &dup);
        CHECKF(unknown[0] == '\0', "case %ld [%s]: accepted a design with the unknown key \"%s\"", i, c.desc, unknown);
        if (dup) sup_counters[C_DUP_ACCEPTED]++;
        CHECKF(!dup, "case %ld [%s]: accepted a design with a duplicate key", i, c.desc);
    }

    /* round trip */
    sup_phase(2);
    {
        char *j1 = design_json_quiet(d), *j2 = NULL;
        KpsDesign *d2 = NULL, *dc = NULL;
        size_t n1 = 0, n2 = 0;
        sup_counters[C_ROUNDTRIP]++;
        if (!CHECKF(j1 != NULL, "kps_design_to_json failed for accepted case %ld [%s]: %s", i, c.desc, last_message()))
            goto free_design;
        st = kps_design_from_json(j1, strlen(j1), &d2);
        if (CHECKF(st == KPS_OK, "case %ld [%s]: reloading kps_design_to_json output failed with %s: %s", i, c.desc,
                   kps_status_name(st), last_message())) {
            j2 = design_json_quiet(d2);
            CHECKF(j2 && strcmp(j1, j2) == 0, "case %ld [%s]: to_json(from_json(to_json(d))) differs from to_json(d)", i,
                   c.desc);
            if (kps_design_parameter_count(d, &n1) == KPS_OK && kps_design_parameter_count(d2, &n2) == KPS_OK &&
                CHECKF(n1 == n2, "case %ld: %lu parameters after the round trip, %lu before", i, (unsigned long)n2,
                       (unsigned long)n1)) {
                double *p1 = (double *)xmalloc((n1 + 1) * sizeof(double)), *p2 = (double *)xmalloc((n1 + 1) * sizeof(double));
                if (CHECK_OK(kps_design_get_parameters(d, p1, n1)) && CHECK_OK(kps_design_get_parameters(d2, p2, n1))) {
                    size_t k = first_diff(p1, p2, n1);
                    CHECKF(k == n1, "case %ld [%s]: parameter %lu changed in the round trip: %.17g -> %.17g", i, c.desc,
                           (unsigned long)k, p1[k < n1 ? k : 0], p2[k < n1 ? k : 0]);
                    /* its own parameters are valid */
                    sup_counters[C_SETPARAM]++;
                    st = kps_design_set_parameters(d2, p1, n1);
                    CHECKF(st == KPS_OK,
                           "case %ld [%s]: kps_design_set_parameters with the design's own parameters returned %s: %s",
                           i, c.desc, kps_status_name(st), last_message());
                }
                free(p1);
                free(p2);
            }
        }
        if (CHECK_OK(kps_design_clone(d, &dc))) {
            char *jc = design_json_quiet(dc);
            CHECKF(jc && strcmp(jc, j1) == 0, "case %ld: the clone's JSON differs", i);
            free(jc);
            CHECK_OK(kps_design_free(dc));
        }
        if (d2) CHECK_OK(kps_design_free(d2));

        /* scene */
        if (rng_chance(&r, 0.6)) {
            double fab, rod;
            estimate_size(j1, &fab, &rod);
            if ((fab > 3e5 || rod > 1e5) && !rng_chance(&r, 0.03)) {
                sup_counters[C_SCENE_HEAVY]++;
            } else {
                KpsScene *s = (KpsScene *)(uintptr_t)0xBEEF0000u;
                sup_phase(3);
                sup_counters[C_SCENE_TRY]++;
                {
                    double t_new = now_seconds();
                    st = kps_scene_new(d, &s);
                    t_new = now_seconds() - t_new;
                    if (t_new > 5.0) {
                        sup_counters[C_SLOW_SCENE]++;
                        FINDING("case %ld [%s]: kps_scene_new took %.1f s and returned %s%s%s", i, c.desc, t_new,
                                kps_status_name(st), st ? ": " : "", st ? last_message() : "");
                    }
                }
                CHECKF(status_in(st, ST(KPS_OK) | ST(KPS_ERROR_INVALID_DESIGN) | ST(KPS_ERROR_NUMERICAL)),
                       "kps_scene_new on accepted case %ld [%s] returned %s: %s", i, c.desc, kps_status_name(st),
                       last_message());
                if (st == KPS_OK) {
                    sup_counters[C_SCENE_OK]++;
                    sup_phase(4);
                    check_scene(s, d, &r, c.desc);
                    CHECK_OK(kps_scene_free(s));
                } else {
                    sup_counters[C_SCENE_ERR]++;
                    CHECKF(s == (KpsScene *)(uintptr_t)0xBEEF0000u, "kps_scene_new wrote *out_scene on failure");
                    CHECKF(message_names_call("kps_scene_new"), "case %ld: kps_scene_new error message \"%s\"", i,
                           last_message());
                    if (g_verbose) printf("  scene_new: %s\n", last_message());
                }
            }
        }
    free_design:
        free(j1);
        free(j2);
    }
    CHECK_OK(kps_design_free(d));
done:
    if (g_verbose) printf("  -> %s %s\n", kps_status_name(st), st ? last_message() : "");
    free_case(&c);
    sup_case_end();
}

static void run_range(long first, long last, double deadline) {
    long i;
    for (i = first; i < last; i++) {
        if (now_seconds() >= deadline && i >= 0) break; /* the regression inputs always run */
        run_case(i);
    }
}

int main(int argc, char **argv) {
    struct sup_spec spec;
    double budget;
    long first = 0, last = LONG_MAX, one;
    int rc;
    if (argc < 3) {
        fprintf(stderr, "usage: %s <repo-root> <work-dir>\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    g_dir = argv[2];
    mkdir(g_dir, 0755);
    init_strict();
    g_seed = (uint64_t)env_long("KPS_FUZZ_SEED", 20240605L);
    budget = env_double("KPS_FUZZ_SECONDS", 50.0);
    g_verbose = (int)env_long("KPS_FUZZ_VERBOSE", 0);
    /* the regression inputs first (not under valgrind: they are slow by nature until fixed) */
    first = env_double("KPS_FUZZ_TIME_SCALE", 1.0) > 1.0 || env_long("KPS_FUZZ_NO_REGRESSION", 0) ? 0 : -N_REGRESSION;
    one = env_long("KPS_FUZZ_CASE", -1000000);
    if (one >= -N_REGRESSION) {
        first = one;
        last = one + 1;
        budget = 1e9;
    }
    if (env_long("KPS_FUZZ_CASES", -1) > 0) last = first + env_long("KPS_FUZZ_CASES", -1);
    load_corpus();
    memset(&spec, 0, sizeof spec);
    spec.name = "fuzz_design";
    spec.counter_names = COUNTER_NAMES;
    spec.phase_names = PHASE_NAMES;
    {
        double scale = env_double("KPS_FUZZ_TIME_SCALE", 1.0);
        int k;
        spec.phase_limit[0] = 20.0;
        spec.phase_limit[1] = env_double("KPS_FUZZ_LOAD_LIMIT", 5.0);
        spec.phase_limit[2] = 2.0 * spec.phase_limit[1];
        spec.phase_limit[3] = 20.0;
        spec.phase_limit[4] = 30.0;
        spec.phase_limit[5] = 30.0;
        for (k = 0; k < SUP_NPHASE; k++) spec.phase_limit[k] *= scale;
    }
    spec.run = run_range;
    spec.describe = describe_case;
    printf("fuzz_design: seed %llu, budget %.0f s, %lu seed designs, load limit %.1f s%s\n", (unsigned long long)g_seed,
           budget, (unsigned long)g_n, spec.phase_limit[1],
#ifdef KPS_ASAN
           ", AddressSanitizer"
#else
           ""
#endif
    );
    fflush(stdout);
    rc = sup_main(&spec, first, last, budget, g_dir);
    free_corpus();
    return rc;
}
