/*
 * API-sequence fuzzer of the kps C ABI.
 *
 * Usage: fuzz_api <repo-root> <work-dir>
 *
 * Every case is a random sequence of 15-60 calls over a small pool of design and scene handles
 * (small designs: a fabric square, a two-rod rod-only design, the anchored elastica, a tension film
 * with a lifted rod), with every handle argument drawn from: a live handle, a freed one, a live
 * handle of the other type, NULL, or garbage (small integers, stack and heap addresses, random
 * words); buffers that are too short, exactly right or longer, NULL with and without a length;
 * wrong parameter counts and NaN / Inf / huge parameters; solve options with invalid tolerances or
 * iteration limits, progress callbacks that cancel, call back into the library on the same scene
 * (all of which must be KPS_ERROR_BUSY with nothing written) or free it.
 *
 * The fuzzer keeps a model of which handles are live and predicts, for every call, the set of
 * statuses it may return (the documented set, narrowed by the arguments: a NULL handle is
 * KPS_ERROR_NULL_ARGUMENT, a freed / foreign / garbage one KPS_ERROR_INVALID_HANDLE, a short buffer
 * KPS_ERROR_BUFFER_TOO_SMALL, ...). It checks that the status is in that set and never
 * KPS_ERROR_PANIC; that a failing call sets a message "<function>: <reason>"; that out-parameters
 * and buffers are untouched on failure and nothing is written past a buffer's end; that the sizes,
 * designs and positions of live handles are consistent with the model; and that a failed or
 * rejected set_parameters / set_design / solve / step leaves the observable state unchanged
 * (solver failures: only via accepted iterates, positions stay finite).
 *
 * Cases run under the fork supervisor (supervise.h): a hang or crash is reported with the case
 * number; KPS_FUZZ_CASE=<i> KPS_FUZZ_INPROCESS=1 KPS_FUZZ_VERBOSE=1 replays one case printing
 * every call. Environment: KPS_FUZZ_SECONDS (default 35), KPS_FUZZ_SEED (default 20240606),
 * KPS_FUZZ_CASES (stop after n cases), KPS_FUZZ_TIME_SCALE (multiplies the 30 s per-case limit and, when
 * above 1, leaves out full default-option solves: for valgrind).
 */
#include "common.h"
#include "supervise.h"

#include <limits.h>
#include <sys/stat.h>

/* ------------------------------------------------------------------------------------------ */
/* Designs                                                                                    */
/* ------------------------------------------------------------------------------------------ */

#define MAT "\"rod_material\":{\"young\":3310.0,\"poisson\":0.36},"
static const char SMALL_SQUARE[] =
    "{\"kps\":1,\"name\":\"small-square\",\"control_points\":[[0,0],[100,0],[100,100],[0,100]],"
    "\"widths\":{\"normal\":0.6,\"binormal\":3.0},\"width_bounds\":[0.1,5.0],"
    "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," MAT
    "\"membrane\":{\"stretch\":1.3,\"thickness\":0.5,\"material\":{\"model\":\"stvk\",\"young\":0.0472,"
    "\"poisson\":0.3},\"bending\":1.0,\"holes\":[]},\"resolution\":{\"rod_edge\":4.0,\"membrane_edge\":8.0}}";
static const char SMALL_RODS[] =
    "{\"kps\":1,\"name\":\"two-rods\",\"control_points\":[[0,0],[60,0],[60,40],[0,40]],"
    "\"widths\":{\"normal\":0.6,\"binormal\":[3.0,3.0,2.0,2.0]},\"width_bounds\":[0.1,5.0],"
    "\"rods\":[{\"points\":[0,1]},{\"points\":[2,3],\"ghost\":false}]," MAT "\"resolution\":{\"rod_edge\":3.0}}";
static const char SMALL_FILM[] =
    "{\"kps\":1,\"name\":\"film\",\"control_points\":[[0,0],[80,0],[80,80],[0,80]],"
    "\"widths\":{\"normal\":0.6,\"binormal\":3.0},\"width_bounds\":[0.1,5.0],"
    "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," MAT
    "\"membrane\":{\"stretch\":1.0,\"thickness\":0.5,\"material\":{\"model\":\"tension\",\"tension\":0.01},"
    "\"bending\":0.0,\"holes\":[]},\"resolution\":{\"rod_edge\":5.0,\"membrane_edge\":10.0},"
    "\"anchors\":[{\"points\":[0,1]},{\"points\":[2],\"offset\":[0,0,8]}]}";
static const char SMALL_CROSS[] =
    "{\"kps\":1,\"name\":\"cross\",\"control_points\":[[0,0],[50,0],[50,50],[0,50],[25,25]],"
    "\"widths\":{\"normal\":0.6,\"binormal\":3.0},\"width_bounds\":[0.1,5.0],"
    "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true},{\"points\":[0,4,2]}],\"splits\":[4]," MAT
    "\"membrane\":{\"stretch\":1.2,\"thickness\":0.5,\"material\":{\"model\":\"stvk\",\"young\":[0.05,0.03],"
    "\"poisson\":0.3,\"shear\":0.01,\"direction\":30},\"bending\":1.0,\"holes\":[]},"
    "\"resolution\":{\"rod_edge\":4.0,\"membrane_edge\":8.0},\"initial\":{\"buckle\":\"down\"}}";

static const char *TEXTS[5];
static size_t TEXT_LENS[5];
#define N_TEXTS 5

static uint64_t g_seed = 20240606u;
static const char *g_dir = "/tmp";
static int g_verbose = 0;
static double g_time_scale = 1.0; /* KPS_FUZZ_TIME_SCALE: > 1 under valgrind (no full solves, longer limits) */
static char *g_elastica_path;
static char *g_missing_path;
static char *g_bad_file_path;

/* ------------------------------------------------------------------------------------------ */
/* Model                                                                                      */
/* ------------------------------------------------------------------------------------------ */

#define ND 6
#define NS 4
#define NFREED 512

typedef struct {
    KpsDesign *h;
    size_t nparams;
} dslot;
typedef struct {
    KpsScene *h;
    KpsSceneInfo info;
    char *json; /* the scene's design (kps_scene_get_design), canonical JSON */
    size_t q;
} sslot;

static dslot D[ND];
static sslot S[NS];
static void *g_freed[NFREED];
static size_t g_nfreed = 0;
static int g_stack_junk[8];
static unsigned char *g_heap_junk;

enum { H_LIVE, H_NULL, H_BAD };
typedef struct {
    void *p;
    int kind;
    int slot;
    const char *what;
} harg;

static void remember_freed(void *p) { g_freed[g_nfreed++ % NFREED] = p; }

static int n_live_d(void) {
    int i, n = 0;
    for (i = 0; i < ND; i++) n += D[i].h != NULL;
    return n;
}
static int n_live_s(void) {
    int i, n = 0;
    for (i = 0; i < NS; i++) n += S[i].h != NULL;
    return n;
}

static harg garbage(rng_t *r) {
    harg h;
    h.kind = H_BAD;
    h.slot = -1;
    switch (rng_below(r, 9)) {
    case 0: h.p = (void *)(uintptr_t)0x1234; h.what = "0x1234"; break;
    case 1: h.p = (void *)(uintptr_t)1; h.what = "0x1"; break;
    case 2: h.p = (void *)(uintptr_t)~(uintptr_t)15; h.what = "-16"; break;
    case 3: h.p = (void *)g_stack_junk; h.what = "a static address"; break;
    case 4: h.p = (void *)g_heap_junk; h.what = "a heap address"; break;
    case 5: h.p = (void *)(uintptr_t)((uint64_t)1 << 40); h.what = "an id never issued"; break;
    case 6: h.p = (void *)(uintptr_t)(rng_next(r) & ~(uint64_t)15); h.what = "a random word"; break;
    case 7: h.p = (void *)(uintptr_t)0xDEAD0000u; h.what = "0xdead0000"; break;
    default:
        if (g_nfreed) {
            h.p = g_freed[rng_below(r, g_nfreed < NFREED ? g_nfreed : NFREED)];
            h.what = "a freed handle";
        } else {
            h.p = (void *)(uintptr_t)0x4321;
            h.what = "0x4321";
        }
        break;
    }
    return h;
}

static harg pick_design(rng_t *r) {
    harg h;
    double u = rng_unit(r);
    if (u < 0.72 && n_live_d()) {
        int i;
        do i = (int)rng_below(r, ND);
        while (!D[i].h);
        h.p = D[i].h;
        h.kind = H_LIVE;
        h.slot = i;
        h.what = "live design";
        return h;
    }
    if (u < 0.80) {
        h.p = NULL;
        h.kind = H_NULL;
        h.slot = -1;
        h.what = "NULL";
        return h;
    }
    if (u < 0.88 && n_live_s()) { /* a scene is not a design */
        int i;
        do i = (int)rng_below(r, NS);
        while (!S[i].h);
        h.p = S[i].h;
        h.kind = H_BAD;
        h.slot = -1;
        h.what = "a live scene";
        return h;
    }
    return garbage(r);
}

static harg pick_scene(rng_t *r) {
    harg h;
    double u = rng_unit(r);
    if (u < 0.72 && n_live_s()) {
        int i;
        do i = (int)rng_below(r, NS);
        while (!S[i].h);
        h.p = S[i].h;
        h.kind = H_LIVE;
        h.slot = i;
        h.what = "live scene";
        return h;
    }
    if (u < 0.80) {
        h.p = NULL;
        h.kind = H_NULL;
        h.slot = -1;
        h.what = "NULL";
        return h;
    }
    if (u < 0.88 && n_live_d()) {
        int i;
        do i = (int)rng_below(r, ND);
        while (!D[i].h);
        h.p = D[i].h;
        h.kind = H_BAD;
        h.slot = -1;
        h.what = "a live design";
        return h;
    }
    return garbage(r);
}

static unsigned handle_errors(harg h) {
    return h.kind == H_NULL ? ST(KPS_ERROR_NULL_ARGUMENT) : h.kind == H_BAD ? ST(KPS_ERROR_INVALID_HANDLE) : 0u;
}

/* ------------------------------------------------------------------------------------------ */
/* Call checking                                                                              */
/* ------------------------------------------------------------------------------------------ */

enum {
    C_CASES,
    C_CALLS,
    C_OK,
    C_ERR,
    C_CALLBACK_CALLS,
    C_BUSY_CHECKED,
    C_CANCELLED,
    C_SOLVES,
    C_FREE_IN_CALLBACK,
    C_STATE_CHECKS,
    C_FN0 /* per-function call counts follow */
};

static const char *const FN_NAMES[] = {
    "kps_design_from_json",      "kps_design_from_file",       "kps_design_to_json",
    "kps_design_free",           "kps_design_clone",           "kps_design_parameter_count",
    "kps_design_get_parameters", "kps_design_set_parameters",  "kps_scene_new",
    "kps_scene_free",            "kps_scene_info",             "kps_scene_get_design",
    "kps_scene_layout_positions", "kps_scene_positions",       "kps_scene_triangles",
    "kps_scene_control_point_vertex", "kps_scene_rod_vertices", "kps_scene_write_svg_layout",
    "kps_scene_write_obj",       "kps_scene_write_ply",        "kps_solve_options_default",
    "kps_scene_solve",           "kps_scene_step",             "kps_scene_set_design",
    "kps_status_name/kps_last_error_message/kps_version",
    "kps_design_set_stretch/_set_rod_ghost/_set_split/_insert_control_point/_split_rod/_remove_control_point/"
    "_add_rod/_remove_rod",
    "kps_scene_field/_rod_strain/_design_report/_compensate_stretch",
};
#define N_FN (int)(sizeof FN_NAMES / sizeof FN_NAMES[0])

static const char *COUNTER_NAMES[SUP_NCOUNT];
static const char *const PHASE_NAMES[SUP_NPHASE] = {"case", "", "", "", "", ""};

static long g_case = -1;
static int g_step = 0;

/* Check the status of a call against the predicted set; on failure the message names the call. */
static int check_call(const char *fn, KpsStatus st, unsigned allowed, const char *args) {
    int ok = 1;
    sup_counters[C_CALLS]++;
    if (st == KPS_OK)
        sup_counters[C_OK]++;
    else
        sup_counters[C_ERR]++;
    if (g_verbose) {
        printf("  [%d] %s(%s) -> %s%s%s\n", g_step, fn, args, kps_status_name(st), st ? ": " : "", st ? last_message() : "");
        fflush(stdout);
    }
    if (!CHECKF(status_in(st, allowed) && st != KPS_ERROR_PANIC,
                "case %ld step %d: %s(%s) returned %s (%d); allowed: %s; message: %s", g_case, g_step, fn, args,
                kps_status_name(st), (int)st, status_set_name(allowed), last_message()))
        ok = 0;
    if (st != KPS_OK)
        if (!CHECKF(message_names_call(fn), "case %ld step %d: %s(%s) failed with %s but the message is \"%s\"", g_case,
                    g_step, fn, args, kps_status_name(st), last_message()))
            ok = 0;
    return ok;
}

/* Guarded buffers: elements + a guard zone, all bytes 0xA7 initially. */
#define GUARD_BYTES 64
typedef struct {
    unsigned char *p;
    size_t bytes;
} gbuf;
static void *gb_alloc(gbuf *g, size_t elems, size_t esize) {
    g->bytes = elems * esize;
    g->p = (unsigned char *)xmalloc(g->bytes + GUARD_BYTES);
    memset(g->p, 0xA7, g->bytes + GUARD_BYTES);
    return g->p;
}
static int gb_guard_ok(const gbuf *g) {
    size_t i;
    for (i = 0; i < GUARD_BYTES; i++)
        if (g->p[g->bytes + i] != 0xA7) return 0;
    return 1;
}
static int gb_untouched(const gbuf *g) {
    size_t i;
    for (i = 0; i < g->bytes; i++)
        if (g->p[i] != 0xA7) return 0;
    return 1;
}

/* A length around `need`. */
static size_t pick_len(rng_t *r, size_t need) {
    switch (rng_below(r, 8)) {
    case 0: return 0;
    case 1: return need ? need - 1 : 0;
    case 2: return need + 1 + rng_below(r, 9);
    case 3: return need > 3 ? rng_below(r, need) : need;
    default: return need;
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Pool management                                                                            */
/* ------------------------------------------------------------------------------------------ */

static int free_dslot(void) {
    int i;
    for (i = 0; i < ND; i++)
        if (!D[i].h) return i;
    return -1;
}
static int free_sslot(void) {
    int i;
    for (i = 0; i < NS; i++)
        if (!S[i].h) return i;
    return -1;
}

static void adopt_design(KpsDesign *d) {
    int i = free_dslot();
    size_t n = 0;
    CHECK_OK(kps_design_parameter_count(d, &n));
    if (i < 0) {
        CHECK_OK(kps_design_free(d));
        remember_freed(d);
        return;
    }
    D[i].h = d;
    D[i].nparams = n;
}

static void refresh_scene(int i) {
    free(S[i].json);
    S[i].json = scene_design_json(S[i].h);
    CHECK(S[i].json != NULL);
    memset(&S[i].info, 0, sizeof S[i].info);
    CHECK_OK(kps_scene_info(S[i].h, &S[i].info));
    S[i].q = S[i].info.parameters / 4;
}

static void adopt_scene(KpsScene *s) {
    int i = free_sslot();
    if (i < 0) {
        CHECK_OK(kps_scene_free(s));
        remember_freed(s);
        return;
    }
    S[i].h = s;
    S[i].json = NULL;
    refresh_scene(i);
}

static void drop_design_slot(int i) {
    remember_freed(D[i].h);
    D[i].h = NULL;
}
static void drop_scene_slot(int i) {
    remember_freed(S[i].h);
    S[i].h = NULL;
    free(S[i].json);
    S[i].json = NULL;
}

/* The observable state of a scene: info, positions, design JSON. */
typedef struct {
    KpsSceneInfo info;
    double *xyz;
    char *json;
} sstate;
static void state_take(int i, sstate *st) {
    memset(st, 0, sizeof *st);
    kps_scene_info(S[i].h, &st->info);
    st->xyz = positions_quiet(S[i].h, NULL);
    st->json = scene_design_json(S[i].h);
}
static int state_same(int i, const sstate *a) {
    sstate b;
    int same;
    state_take(i, &b);
    same = info_equal(&a->info, &b.info) && a->xyz && b.xyz &&
           memcmp(a->xyz, b.xyz, 3 * a->info.vertices * sizeof(double)) == 0 && a->json && b.json &&
           strcmp(a->json, b.json) == 0;
    free(b.xyz);
    free(b.json);
    return same;
}
static void state_free(sstate *st) {
    free(st->xyz);
    free(st->json);
}
static int all_finite_positions(int i) {
    double *x = positions_quiet(S[i].h, NULL);
    size_t k, ok = x != NULL;
    for (k = 0; x && k < 3 * S[i].info.vertices; k++)
        if (!isfinite(x[k])) ok = 0;
    free(x);
    return (int)ok;
}

/* ------------------------------------------------------------------------------------------ */
/* Progress callbacks                                                                         */
/* ------------------------------------------------------------------------------------------ */

enum { CB_COUNT, CB_CANCEL, CB_REENTER, CB_FREE_SELF };
struct cbctx {
    int kind;
    int cancel_at;   /* 1-based */
    int32_t cancel_value;
    int calls;
    int returned_nonzero;
    KpsScene *self;
    KpsScene *other; /* another live scene or NULL */
    KpsDesign *design; /* a live design or NULL */
    int freed_self;    /* kps_scene_free(self) returned KPS_OK inside the callback */
    KpsStatus free_status;
    int bad_reentry;
    char bad_what[256];
    int nonfinite;
};

static int32_t progress(uint32_t iteration, double residual, double energy, void *user) {
    struct cbctx *c = (struct cbctx *)user;
    (void)iteration;
    c->calls++;
    sup_counters[C_CALLBACK_CALLS]++;
    if (!isfinite(residual) || !isfinite(energy) || residual < 0) c->nonfinite++;
    if (c->kind == CB_REENTER) {
        KpsSceneInfo info;
        double xyz[6];
        KpsSolveReport rep;
        KpsDesign *out = (KpsDesign *)(uintptr_t)0xDEAD0000u;
        KpsStatus st;
        char path[64];
        memset(&info, 0x5A, sizeof info);
#define REENTRY(call, cond)                                                                        \
    do {                                                                                           \
        st = (call);                                                                               \
        sup_counters[C_BUSY_CHECKED]++;                                                            \
        if ((st != KPS_ERROR_BUSY || !(cond)) && !c->bad_reentry++)                                \
            snprintf(c->bad_what, sizeof c->bad_what, "%s -> %s%s", #call, kps_status_name(st),    \
                     (cond) ? "" : " (and wrote an out-parameter)");                               \
    } while (0)
        REENTRY(kps_scene_info(c->self, &info), info.vertices == (size_t)0x5A5A5A5A5A5A5A5Aull);
        REENTRY(kps_scene_positions(c->self, xyz, 6), 1);
        sentinel_report(&rep);
        REENTRY(kps_scene_solve(c->self, NULL, &rep), report_untouched(&rep));
        REENTRY(kps_scene_step(c->self, &rep), report_untouched(&rep));
        REENTRY(kps_scene_get_design(c->self, &out), out == (KpsDesign *)(uintptr_t)0xDEAD0000u);
        if (c->design) REENTRY(kps_scene_set_design(c->self, c->design), 1);
        snprintf(path, sizeof path, "/nonexistent-kps-dir/x.obj");
        REENTRY(kps_scene_write_obj(c->self, path), 1);
#undef REENTRY
        if (c->other) {
            st = kps_scene_info(c->other, &info);
            if (st != KPS_OK && !c->bad_reentry++)
                snprintf(c->bad_what, sizeof c->bad_what, "kps_scene_info(another scene) -> %s", kps_status_name(st));
        }
    }
    if (c->kind == CB_FREE_SELF && c->calls == c->cancel_at) {
        c->free_status = kps_scene_free(c->self);
        if (c->free_status == KPS_OK) c->freed_self = 1;
        return 0;
    }
    if ((c->kind == CB_CANCEL || c->kind == CB_REENTER) && c->calls >= c->cancel_at) {
        c->returned_nonzero = 1;
        return c->cancel_value;
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* The calls                                                                                  */
/* ------------------------------------------------------------------------------------------ */

#define ARGS(...) snprintf(args, sizeof args, __VA_ARGS__)
#define COUNT_FN(k) sup_counters[C_FN0 + (k)]++

static void call_from_json(rng_t *r) {
    char args[256];
    KpsDesign *out = (KpsDesign *)(uintptr_t)0xDEAD0000u;
    KpsDesign **outp = rng_chance(r, 0.05) ? NULL : &out;
    size_t t = rng_below(r, N_TEXTS), len = TEXT_LENS[t];
    const char *json = TEXTS[t];
    char *copy = NULL;
    unsigned allowed = ST(KPS_OK);
    KpsStatus st;
    COUNT_FN(0);
    switch (rng_below(r, 8)) {
    case 0: /* truncated: cut at least one byte of the document itself (cutting only trailing
               whitespace leaves valid JSON) */
        {
            size_t end = len;
            while (end > 0 && (TEXTS[t][end - 1] == ' ' || TEXTS[t][end - 1] == '\n' ||
                               TEXTS[t][end - 1] == '\r' || TEXTS[t][end - 1] == '\t'))
                end--;
            len = end ? rng_below(r, end) : 0;
        }
        allowed = ST(KPS_ERROR_PARSE);
        ARGS("text %lu truncated to %lu", (unsigned long)t, (unsigned long)len);
        break;
    case 1: { /* damaged bytes */
        size_t k, m = 1 + rng_below(r, 4);
        copy = (char *)xmalloc(len + 1);
        memcpy(copy, json, len + 1);
        for (k = 0; k < m; k++) copy[rng_below(r, len)] = (char)rng_below(r, 256);
        json = copy;
        allowed = ST(KPS_OK) | ST(KPS_ERROR_PARSE) | ST(KPS_ERROR_INVALID_DESIGN);
        ARGS("text %lu with %lu random bytes", (unsigned long)t, (unsigned long)m);
        break;
    }
    case 2:
        json = NULL;
        len = rng_chance(r, 0.5) ? 0 : 17;
        allowed = len ? ST(KPS_ERROR_NULL_ARGUMENT) : ST(KPS_ERROR_NULL_ARGUMENT) | ST(KPS_ERROR_PARSE);
        ARGS("NULL, %lu", (unsigned long)len);
        break;
    case 3:
        len = 0;
        allowed = ST(KPS_ERROR_PARSE);
        ARGS("text %lu, length 0", (unsigned long)t);
        break;
    default:
        ARGS("text %lu (%lu bytes)", (unsigned long)t, (unsigned long)len);
        break;
    }
    if (!outp) allowed = ST(KPS_ERROR_NULL_ARGUMENT);
    if (!outp) strncat(args, ", out NULL", sizeof args - strlen(args) - 1);
    st = kps_design_from_json(json, len, outp);
    check_call("kps_design_from_json", st, allowed, args);
    if (st == KPS_OK && outp)
        adopt_design(out);
    else
        CHECKF(out == (KpsDesign *)(uintptr_t)0xDEAD0000u, "case %ld step %d: from_json wrote *out on failure", g_case,
               g_step);
    free(copy);
}

static void call_from_file(rng_t *r) {
    char args[512];
    KpsDesign *out = (KpsDesign *)(uintptr_t)0xDEAD0000u;
    const char *path;
    unsigned allowed;
    KpsStatus st;
    COUNT_FN(1);
    switch (rng_below(r, 5)) {
    case 0: path = g_missing_path; allowed = ST(KPS_ERROR_IO); break;
    case 1: path = g_dir; allowed = ST(KPS_ERROR_IO); break;
    case 2: path = NULL; allowed = ST(KPS_ERROR_NULL_ARGUMENT); break;
    case 3: path = g_bad_file_path; allowed = ST(KPS_ERROR_PARSE); break;
    default: path = g_elastica_path; allowed = ST(KPS_OK); break;
    }
    ARGS("%s", path ? path : "NULL");
    st = kps_design_from_file(path, &out);
    check_call("kps_design_from_file", st, allowed, args);
    if (st == KPS_OK)
        adopt_design(out);
    else
        CHECKF(out == (KpsDesign *)(uintptr_t)0xDEAD0000u, "case %ld: from_file wrote *out on failure", g_case);
}

static void call_to_json(rng_t *r) {
    char args[256];
    harg h = pick_design(r);
    size_t need = 0, len = (size_t)0x5A5A5A5A5A5A5A5Aull, cap;
    int use_buf = rng_chance(r, 0.7), use_len = rng_chance(r, 0.85);
    gbuf g = {0};
    unsigned allowed = handle_errors(h);
    KpsStatus st;
    COUNT_FN(2);
    if (h.kind == H_LIVE) CHECK_OK(kps_design_to_json(h.p, NULL, 0, &need));
    cap = use_buf ? pick_len(r, need) : (rng_chance(r, 0.8) ? 0 : 5);
    if (use_buf) gb_alloc(&g, cap, 1);
    if (!use_buf && cap != 0) allowed |= ST(KPS_ERROR_NULL_ARGUMENT);
    if (!use_buf && !use_len) allowed |= ST(KPS_ERROR_NULL_ARGUMENT);
    if (!allowed) allowed = use_buf && cap < need ? ST(KPS_ERROR_BUFFER_TOO_SMALL) : ST(KPS_OK);
    ARGS("%s, %s, cap %lu (needed %lu), %s", h.what, use_buf ? "buf" : "NULL", (unsigned long)cap, (unsigned long)need,
         use_len ? "&len" : "NULL");
    st = kps_design_to_json(h.p, use_buf ? (char *)g.p : NULL, cap, use_len ? &len : NULL);
    check_call("kps_design_to_json", st, allowed, args);
    if (use_buf) CHECKF(gb_guard_ok(&g), "case %ld step %d: kps_design_to_json(%s) wrote past cap", g_case, g_step, args);
    if (st == KPS_OK) {
        if (use_len) CHECKF(len == need, "case %ld step %d: to_json reported length %lu, the size query %lu", g_case, g_step,
                            (unsigned long)len, (unsigned long)need);
        if (use_buf) CHECKF(need > 0 && g.p[need - 1] == '\0' && strlen((char *)g.p) + 1 == need,
                            "case %ld step %d: to_json text is not NUL-terminated at len - 1", g_case, g_step);
    } else if (st == KPS_ERROR_BUFFER_TOO_SMALL) {
        if (use_len) CHECKF(len == need, "case %ld step %d: BUFFER_TOO_SMALL reported length %lu, needed %lu", g_case, g_step,
                            (unsigned long)len, (unsigned long)need);
        CHECKF(gb_untouched(&g), "case %ld step %d: to_json wrote into a too-short buffer", g_case, g_step);
    } else {
        if (use_len) CHECKF(len == (size_t)0x5A5A5A5A5A5A5A5Aull, "case %ld step %d: to_json wrote *len on %s", g_case, g_step,
                            kps_status_name(st));
        if (use_buf) CHECKF(gb_untouched(&g), "case %ld step %d: to_json wrote the buffer on %s", g_case, g_step,
                            kps_status_name(st));
    }
    free(g.p);
}

static void call_design_free(rng_t *r) {
    char args[128];
    harg h = pick_design(r);
    unsigned allowed = h.kind == H_NULL ? ST(KPS_OK) : h.kind == H_BAD ? ST(KPS_ERROR_INVALID_HANDLE) : ST(KPS_OK);
    KpsStatus st;
    COUNT_FN(3);
    ARGS("%s", h.what);
    st = kps_design_free((KpsDesign *)h.p);
    check_call("kps_design_free", st, allowed, args);
    if (h.kind == H_LIVE && st == KPS_OK) {
        drop_design_slot(h.slot);
        /* now it is invalid */
        {
            size_t n = 7;
            st = kps_design_parameter_count((KpsDesign *)h.p, &n);
            check_call("kps_design_parameter_count", st, ST(KPS_ERROR_INVALID_HANDLE), "just freed");
            CHECK(n == 7);
        }
    }
}

static void call_clone(rng_t *r) {
    char args[128];
    harg h = pick_design(r);
    KpsDesign *out = (KpsDesign *)(uintptr_t)0xDEAD0000u;
    int null_out = rng_chance(r, 0.1);
    unsigned allowed = handle_errors(h) | (null_out ? ST(KPS_ERROR_NULL_ARGUMENT) : 0u);
    KpsStatus st;
    COUNT_FN(4);
    if (!allowed) allowed = ST(KPS_OK);
    ARGS("%s, %s", h.what, null_out ? "NULL" : "&out");
    st = kps_design_clone(h.p, null_out ? NULL : &out);
    check_call("kps_design_clone", st, allowed, args);
    if (st == KPS_OK && !null_out) {
        char *a = design_json_quiet(h.p), *b = design_json_quiet(out);
        CHECKF(a && b && strcmp(a, b) == 0, "case %ld step %d: the clone's JSON differs", g_case, g_step);
        free(a);
        free(b);
        adopt_design(out);
    } else {
        CHECKF(out == (KpsDesign *)(uintptr_t)0xDEAD0000u, "case %ld step %d: clone wrote *out on failure", g_case, g_step);
    }
}

static void call_param_count(rng_t *r) {
    char args[128];
    harg h = pick_design(r);
    size_t n = 77;
    int null_out = rng_chance(r, 0.1);
    unsigned allowed = handle_errors(h) | (null_out ? ST(KPS_ERROR_NULL_ARGUMENT) : 0u);
    KpsStatus st;
    COUNT_FN(5);
    if (!allowed) allowed = ST(KPS_OK);
    ARGS("%s, %s", h.what, null_out ? "NULL" : "&n");
    st = kps_design_parameter_count(h.p, null_out ? NULL : &n);
    check_call("kps_design_parameter_count", st, allowed, args);
    if (st == KPS_OK && !null_out)
        CHECKF(n == D[h.slot].nparams, "case %ld step %d: parameter count %lu, model %lu", g_case, g_step, (unsigned long)n,
               (unsigned long)D[h.slot].nparams);
    else if (!null_out)
        CHECK(n == 77);
}

static void call_get_params(rng_t *r) {
    char args[128];
    harg h = pick_design(r);
    size_t need = h.kind == H_LIVE ? D[h.slot].nparams : 8, n = pick_len(r, need);
    int null_buf = rng_chance(r, 0.08);
    gbuf g = {0};
    unsigned allowed = handle_errors(h) | (null_buf ? ST(KPS_ERROR_NULL_ARGUMENT) : 0u);
    KpsStatus st;
    COUNT_FN(6);
    if (!null_buf) gb_alloc(&g, n, sizeof(double));
    if (!allowed) allowed = n < need ? ST(KPS_ERROR_BUFFER_TOO_SMALL) : ST(KPS_OK);
    ARGS("%s, %s, n %lu (count %lu)", h.what, null_buf ? "NULL" : "buf", (unsigned long)n, (unsigned long)need);
    st = kps_design_get_parameters(h.p, null_buf ? NULL : (double *)g.p, n);
    check_call("kps_design_get_parameters", st, allowed, args);
    if (!null_buf) {
        CHECKF(gb_guard_ok(&g), "case %ld step %d: get_parameters(%s) wrote past n", g_case, g_step, args);
        if (st != KPS_OK)
            CHECKF(gb_untouched(&g), "case %ld step %d: get_parameters wrote into the buffer on %s", g_case, g_step,
                   kps_status_name(st));
        else {
            size_t k, bad = 0;
            double *p = (double *)g.p;
            for (k = 0; k < need; k++)
                if (!isfinite(p[k])) bad++;
            CHECKF(bad == 0, "case %ld step %d: %lu non-finite parameters", g_case, g_step, (unsigned long)bad);
            /* elements beyond the count are untouched */
            for (k = need * sizeof(double); k < g.bytes; k++)
                if (g.p[k] != 0xA7) bad++;
            CHECKF(bad == 0, "case %ld step %d: get_parameters wrote beyond the parameter count", g_case, g_step);
        }
    }
    free(g.p);
}

static void call_set_params(rng_t *r) {
    char args[256];
    harg h = pick_design(r);
    size_t need = h.kind == H_LIVE ? D[h.slot].nparams : 8, n = need, k;
    double *p = (double *)xmalloc((need + 16) * sizeof(double));
    int null_p = 0, nonfinite = 0, wrong_n = 0;
    unsigned allowed = handle_errors(h);
    char *before = h.kind == H_LIVE ? design_json_quiet(h.p) : NULL;
    const char *how = "own parameters";
    KpsStatus st;
    COUNT_FN(7);
    for (k = 0; k < need + 16; k++) p[k] = 1.0;
    if (h.kind == H_LIVE) CHECK_OK(kps_design_get_parameters(h.p, p, need));
    switch (rng_below(r, 10)) {
    case 0:
        n = pick_len(r, need);
        wrong_n = n != need;
        how = "a length around the count";
        break;
    case 1: {
        static const double bad[] = {NAN, INFINITY, -INFINITY};
        p[need ? rng_below(r, need) : 0] = bad[rng_below(r, 3)];
        nonfinite = need > 0;
        how = "a non-finite value";
        break;
    }
    case 2:
        null_p = 1;
        n = rng_chance(r, 0.5) ? 0 : need;
        how = "NULL";
        break;
    case 3: /* a control point moves a little */
        if (need >= 4) {
            size_t i = rng_below(r, need / 2);
            p[i] += (rng_unit(r) - 0.5) * rng_log(r, 1e-6, 20.0);
        }
        how = "a small move";
        break;
    case 4: /* widths */
        if (need >= 4) {
            size_t i = need / 2 + rng_below(r, need / 2);
            static const double w[] = {0.0, -1.0, 0.1, 5.0, 5.0000001, 0.0999999, 2.0, 1e300};
            p[i] = w[rng_below(r, 8)];
        }
        how = "a width";
        break;
    case 5: /* huge coordinate */
        if (need >= 2) p[rng_below(r, need / 2)] = rng_chance(r, 0.5) ? 1e300 : -2e7;
        how = "a huge coordinate";
        break;
    case 6: /* two control points coincide */
        if (need >= 4) {
            size_t q = need / 4, a = rng_below(r, q), b = rng_below(r, q);
            p[2 * a] = p[2 * b];
            p[2 * a + 1] = p[2 * b + 1];
        }
        how = "coincident control points";
        break;
    default: break;
    }
    if (null_p) allowed |= n ? ST(KPS_ERROR_NULL_ARGUMENT) : ST(KPS_ERROR_INVALID_ARGUMENT) | ST(KPS_ERROR_NULL_ARGUMENT);
    if (!allowed) {
        if (wrong_n || nonfinite)
            allowed = ST(KPS_ERROR_INVALID_ARGUMENT);
        else if (strcmp(how, "own parameters") == 0)
            allowed = ST(KPS_OK);
        else
            allowed = ST(KPS_OK) | ST(KPS_ERROR_INVALID_DESIGN) | ST(KPS_ERROR_INVALID_ARGUMENT);
    } else if (h.kind != H_NULL && (wrong_n || nonfinite)) {
        allowed |= ST(KPS_ERROR_INVALID_ARGUMENT);
    }
    ARGS("%s, %s, n %lu (count %lu)", h.what, how, (unsigned long)n, (unsigned long)need);
    st = kps_design_set_parameters(h.p, null_p ? NULL : p, n);
    check_call("kps_design_set_parameters", st, allowed, args);
    if (h.kind == H_LIVE && st != KPS_OK) {
        char *after = design_json_quiet(h.p);
        sup_counters[C_STATE_CHECKS]++;
        CHECKF(before && after && strcmp(before, after) == 0,
               "case %ld step %d: kps_design_set_parameters(%s) failed with %s but changed the design's JSON", g_case,
               g_step, args, kps_status_name(st));
        free(after);
    }
    if (h.kind == H_LIVE && st == KPS_OK) {
        size_t n2 = 0;
        double *q = (double *)xmalloc((need + 1) * sizeof(double));
        CHECK_OK(kps_design_parameter_count(h.p, &n2));
        CHECK(n2 == need);
        if (CHECK_OK(kps_design_get_parameters(h.p, q, need)))
            CHECKF(memcmp(p, q, need * sizeof(double)) == 0, "case %ld step %d: set then get parameters differ", g_case,
                   g_step);
        free(q);
    }
    free(before);
    free(p);
}

static void call_scene_new(rng_t *r) {
    char args[128];
    harg h = pick_design(r);
    KpsScene *out = (KpsScene *)(uintptr_t)0xBEEF0000u;
    int null_out = rng_chance(r, 0.05);
    unsigned allowed = handle_errors(h) | (null_out ? ST(KPS_ERROR_NULL_ARGUMENT) : 0u);
    KpsStatus st;
    COUNT_FN(8);
    if (!allowed) allowed = ST(KPS_OK) | ST(KPS_ERROR_INVALID_DESIGN) | ST(KPS_ERROR_NUMERICAL);
    ARGS("%s, %s", h.what, null_out ? "NULL" : "&out");
    st = kps_scene_new(h.p, null_out ? NULL : &out);
    check_call("kps_scene_new", st, allowed, args);
    if (st == KPS_OK && !null_out) {
        int i = free_sslot();
        adopt_scene(out);
        if (i >= 0 && S[i].h == out) {
            char *dj = design_json_quiet(h.p);
            CHECKF(dj && S[i].json && strcmp(dj, S[i].json) == 0,
                   "case %ld step %d: the new scene's design differs from the design", g_case, g_step);
            free(dj);
        }
    } else {
        CHECKF(out == (KpsScene *)(uintptr_t)0xBEEF0000u, "case %ld step %d: scene_new wrote *out on failure", g_case,
               g_step);
    }
}

static void call_scene_free(rng_t *r) {
    char args[128];
    harg h = pick_scene(r);
    unsigned allowed = h.kind == H_BAD ? ST(KPS_ERROR_INVALID_HANDLE) : ST(KPS_OK);
    KpsStatus st;
    COUNT_FN(9);
    ARGS("%s", h.what);
    st = kps_scene_free((KpsScene *)h.p);
    check_call("kps_scene_free", st, allowed, args);
    if (h.kind == H_LIVE && st == KPS_OK) {
        KpsSceneInfo info;
        drop_scene_slot(h.slot);
        memset(&info, 0x5A, sizeof info);
        st = kps_scene_info(h.p, &info);
        check_call("kps_scene_info", st, ST(KPS_ERROR_INVALID_HANDLE), "just freed");
    }
}

static void call_info(rng_t *r) {
    char args[128];
    harg h = pick_scene(r);
    KpsSceneInfo info;
    int null_out = rng_chance(r, 0.08);
    unsigned allowed = handle_errors(h) | (null_out ? ST(KPS_ERROR_NULL_ARGUMENT) : 0u);
    KpsStatus st;
    COUNT_FN(10);
    if (!allowed) allowed = ST(KPS_OK);
    memset(&info, 0x5A, sizeof info);
    ARGS("%s, %s", h.what, null_out ? "NULL" : "&info");
    st = kps_scene_info(h.p, null_out ? NULL : &info);
    check_call("kps_scene_info", st, allowed, args);
    if (st == KPS_OK && !null_out)
        CHECKF(info_equal(&info, &S[h.slot].info), "case %ld step %d: kps_scene_info differs from the model (vertices %lu vs %lu)",
               g_case, g_step, (unsigned long)info.vertices, (unsigned long)S[h.slot].info.vertices);
    else if (!null_out)
        CHECK(info.vertices == (size_t)0x5A5A5A5A5A5A5A5Aull);
}

static void call_get_design(rng_t *r) {
    char args[128];
    harg h = pick_scene(r);
    KpsDesign *out = (KpsDesign *)(uintptr_t)0xDEAD0000u;
    int null_out = rng_chance(r, 0.08);
    unsigned allowed = handle_errors(h) | (null_out ? ST(KPS_ERROR_NULL_ARGUMENT) : 0u);
    KpsStatus st;
    COUNT_FN(11);
    if (!allowed) allowed = ST(KPS_OK);
    ARGS("%s, %s", h.what, null_out ? "NULL" : "&out");
    st = kps_scene_get_design(h.p, null_out ? NULL : &out);
    check_call("kps_scene_get_design", st, allowed, args);
    if (st == KPS_OK && !null_out) {
        char *j = design_json_quiet(out);
        CHECKF(j && S[h.slot].json && strcmp(j, S[h.slot].json) == 0,
               "case %ld step %d: kps_scene_get_design's JSON changed although no set_design succeeded", g_case, g_step);
        free(j);
        adopt_design(out);
    } else {
        CHECK(out == (KpsDesign *)(uintptr_t)0xDEAD0000u);
    }
}

/* layout (2), positions (3), triangles (3, uint32) */
static void call_array(rng_t *r, int which) {
    static const char *const names[] = {"kps_scene_layout_positions", "kps_scene_positions", "kps_scene_triangles"};
    char args[128];
    harg h = pick_scene(r);
    size_t need = 0, n;
    int null_buf = rng_chance(r, 0.08);
    gbuf g = {0};
    unsigned allowed = handle_errors(h) | (null_buf ? ST(KPS_ERROR_NULL_ARGUMENT) : 0u);
    KpsStatus st;
    COUNT_FN(12 + which);
    if (h.kind == H_LIVE) need = which == 0 ? 2 * S[h.slot].info.vertices : which == 1 ? 3 * S[h.slot].info.vertices : 3 * S[h.slot].info.triangles;
    n = pick_len(r, need);
    if (!null_buf) gb_alloc(&g, n, which == 2 ? sizeof(uint32_t) : sizeof(double));
    if (!allowed) allowed = n < need ? ST(KPS_ERROR_BUFFER_TOO_SMALL) : ST(KPS_OK);
    ARGS("%s, %s, n %lu (needed %lu)", h.what, null_buf ? "NULL" : "buf", (unsigned long)n, (unsigned long)need);
    if (which == 0)
        st = kps_scene_layout_positions(h.p, null_buf ? NULL : (double *)g.p, n);
    else if (which == 1)
        st = kps_scene_positions(h.p, null_buf ? NULL : (double *)g.p, n);
    else
        st = kps_scene_triangles(h.p, null_buf ? NULL : (uint32_t *)g.p, n);
    check_call(names[which], st, allowed, args);
    if (!null_buf) {
        CHECKF(gb_guard_ok(&g), "case %ld step %d: %s(%s) wrote past n", g_case, g_step, names[which], args);
        if (st != KPS_OK) {
            CHECKF(gb_untouched(&g), "case %ld step %d: %s wrote into the buffer on %s", g_case, g_step, names[which],
                   kps_status_name(st));
        } else {
            size_t k, bad = 0;
            for (k = 0; k < need; k++) {
                if (which == 2) {
                    if (((uint32_t *)g.p)[k] >= S[h.slot].info.vertices) bad++;
                } else if (!isfinite(((double *)g.p)[k])) {
                    bad++;
                }
            }
            CHECKF(bad == 0, "case %ld step %d: %s returned %lu invalid values (non-finite or out of range)", g_case, g_step,
                   names[which], (unsigned long)bad);
            for (k = need * (which == 2 ? sizeof(uint32_t) : sizeof(double)); k < g.bytes; k++)
                if (g.p[k] != 0xA7) bad++;
            CHECKF(bad == 0, "case %ld step %d: %s wrote beyond the needed length", g_case, g_step, names[which]);
        }
    }
    free(g.p);
}

static void call_cp_vertex(rng_t *r) {
    char args[128];
    harg h = pick_scene(r);
    size_t q = h.kind == H_LIVE ? S[h.slot].q : 4, i;
    uint32_t v = 0xA5A5A5A5u;
    int null_out = rng_chance(r, 0.08);
    unsigned allowed = handle_errors(h) | (null_out ? ST(KPS_ERROR_NULL_ARGUMENT) : 0u);
    KpsStatus st;
    COUNT_FN(15);
    switch (rng_below(r, 5)) {
    case 0: i = q; break;
    case 1: i = SIZE_MAX; break;
    case 2: i = q + 1 + rng_below(r, 100); break;
    default: i = rng_below(r, q ? q : 1); break;
    }
    if (!allowed) allowed = i >= q ? ST(KPS_ERROR_INVALID_ARGUMENT) : ST(KPS_OK) | ST(KPS_ERROR_INVALID_ARGUMENT);
    ARGS("%s, %lu (of %lu), %s", h.what, (unsigned long)i, (unsigned long)q, null_out ? "NULL" : "&v");
    st = kps_scene_control_point_vertex(h.p, i, null_out ? NULL : &v);
    check_call("kps_scene_control_point_vertex", st, allowed, args);
    if (st == KPS_OK && !null_out)
        CHECKF(v < S[h.slot].info.vertices, "case %ld step %d: control point vertex %u out of range", g_case, g_step, (unsigned)v);
    else if (!null_out)
        CHECK(v == 0xA5A5A5A5u);
}

static void call_rod_vertices(rng_t *r) {
    char args[160];
    harg h = pick_scene(r);
    size_t rods = h.kind == H_LIVE ? S[h.slot].info.rods : 2, rod, need = 0, n, count = (size_t)0x5A5A5A5A5A5A5A5Aull;
    int use_buf = rng_chance(r, 0.75), use_count = rng_chance(r, 0.85);
    gbuf g = {0};
    unsigned allowed = handle_errors(h);
    KpsStatus st;
    COUNT_FN(16);
    switch (rng_below(r, 5)) {
    case 0: rod = rods; break;
    case 1: rod = SIZE_MAX; break;
    default: rod = rng_below(r, rods ? rods : 1); break;
    }
    if (h.kind == H_LIVE && rod < rods) CHECK_OK(kps_scene_rod_vertices(h.p, rod, NULL, 0, &need));
    n = use_buf ? pick_len(r, need) : (rng_chance(r, 0.8) ? 0 : 3);
    if (use_buf) gb_alloc(&g, n, sizeof(uint32_t));
    if (!allowed && h.kind == H_LIVE && rod >= rods) allowed = ST(KPS_ERROR_INVALID_ARGUMENT);
    if (!use_buf && n) allowed |= ST(KPS_ERROR_NULL_ARGUMENT);
    if (!use_buf && !use_count) allowed |= ST(KPS_ERROR_NULL_ARGUMENT);
    if (h.kind == H_LIVE && rod >= rods) allowed |= ST(KPS_ERROR_INVALID_ARGUMENT);
    if (!allowed) allowed = use_buf && n < need ? ST(KPS_ERROR_BUFFER_TOO_SMALL) : ST(KPS_OK);
    ARGS("%s, rod %lu (of %lu), %s, n %lu (needed %lu), %s", h.what, (unsigned long)rod, (unsigned long)rods,
         use_buf ? "buf" : "NULL", (unsigned long)n, (unsigned long)need, use_count ? "&count" : "NULL");
    st = kps_scene_rod_vertices(h.p, rod, use_buf ? (uint32_t *)g.p : NULL, n, use_count ? &count : NULL);
    check_call("kps_scene_rod_vertices", st, allowed, args);
    if (use_buf) {
        CHECKF(gb_guard_ok(&g), "case %ld step %d: rod_vertices(%s) wrote past n", g_case, g_step, args);
        if (st != KPS_OK) CHECKF(gb_untouched(&g), "case %ld step %d: rod_vertices wrote the buffer on %s", g_case, g_step,
                                 kps_status_name(st));
    }
    if ((st == KPS_OK || st == KPS_ERROR_BUFFER_TOO_SMALL) && use_count)
        CHECKF(count == need, "case %ld step %d: rod_vertices count %lu, query %lu", g_case, g_step, (unsigned long)count,
               (unsigned long)need);
    if (st != KPS_OK && st != KPS_ERROR_BUFFER_TOO_SMALL && use_count)
        CHECKF(count == (size_t)0x5A5A5A5A5A5A5A5Aull, "case %ld step %d: rod_vertices wrote *count on %s", g_case, g_step,
               kps_status_name(st));
    free(g.p);
}

static void call_export(rng_t *r) {
    static const char *const names[] = {"kps_scene_write_svg_layout", "kps_scene_write_obj", "kps_scene_write_ply"};
    char args[512], fname[96];
    harg h = pick_scene(r);
    int which = (int)rng_below(r, 3), where = (int)rng_below(r, 6);
    char *path = NULL;
    const char *p;
    unsigned allowed = handle_errors(h);
    KpsStatus st;
    COUNT_FN(17 + which);
    snprintf(fname, sizeof fname, "fuzz_api-%d.%s", (int)getpid(), which == 0 ? "svg" : which == 1 ? "obj" : "ply");
    path = join_path(g_dir, fname);
    switch (where) {
    case 0: p = "/nonexistent-kps-dir/out.obj"; if (!allowed) allowed = ST(KPS_ERROR_IO); else allowed |= ST(KPS_ERROR_IO); break;
    case 1: p = g_dir; if (!allowed) allowed = ST(KPS_ERROR_IO); else allowed |= ST(KPS_ERROR_IO); break;
    case 2: p = NULL; allowed |= ST(KPS_ERROR_NULL_ARGUMENT); break;
    default: p = path; if (!allowed) allowed = ST(KPS_OK); break;
    }
    ARGS("%s, %s", h.what, p ? p : "NULL");
    st = which == 0 ? kps_scene_write_svg_layout(h.p, p) : which == 1 ? kps_scene_write_obj(h.p, p) : kps_scene_write_ply(h.p, p);
    check_call(names[which], st, allowed, args);
    if (p == path) {
        if (st == KPS_OK) CHECK(access(path, F_OK) == 0);
        remove(path);
    }
    free(path);
}

static void call_options_default(rng_t *r) {
    KpsSolveOptions o;
    int null_out = rng_chance(r, 0.2);
    KpsStatus st;
    COUNT_FN(20);
    memset(&o, 0x5A, sizeof o);
    st = kps_solve_options_default(null_out ? NULL : &o);
    check_call("kps_solve_options_default", st, null_out ? ST(KPS_ERROR_NULL_ARGUMENT) : ST(KPS_OK), null_out ? "NULL" : "&o");
    if (st == KPS_OK) CHECK(o.tolerance == 1e-9 && o.max_iterations == 500 && o.progress == NULL && o.user_data == NULL);
}

static int other_live_scene(int self) {
    int i;
    for (i = 0; i < NS; i++)
        if (i != self && S[i].h) return i;
    return -1;
}
static int any_live_design(void) {
    int i;
    for (i = 0; i < ND; i++)
        if (D[i].h) return i;
    return -1;
}

static void call_solve(rng_t *r, int step) {
    char args[320];
    harg h = pick_scene(r);
    KpsSolveOptions o, *op = &o;
    KpsSolveReport rep;
    int use_rep = rng_chance(r, 0.8), invalid = 0;
    struct cbctx cb;
    sstate before;
    unsigned allowed = handle_errors(h);
    const char *fn = step ? "kps_scene_step" : "kps_scene_solve";
    char optdesc[160] = "";
    KpsStatus st;
    COUNT_FN(step ? 22 : 21);
    memset(&cb, 0, sizeof cb);
    kps_solve_options_default(&o);
    if (!step) {
        if (rng_chance(r, 0.02) && h.kind == H_LIVE && S[h.slot].info.vertices < 600 && g_time_scale <= 1.0) {
            op = NULL; /* defaults: a full solve */
            snprintf(optdesc, sizeof optdesc, "NULL options");
        } else {
            o.max_iterations = 1 + (uint32_t)rng_below(r, 6);
            if (rng_chance(r, 0.3)) o.tolerance = rng_log(r, 1e-12, 1e-1);
            switch (rng_below(r, 12)) {
            case 0: o.tolerance = 0.0; invalid = 1; break;
            case 1: o.tolerance = -1e-9; invalid = 1; break;
            case 2: o.tolerance = NAN; invalid = 1; break;
            case 3: o.tolerance = INFINITY; invalid = 1; break;
            case 4: o.max_iterations = 0; invalid = 1; break;
            case 5: o.tolerance = 1e-300; break;
            case 6: o.tolerance = 1e300; break;
            case 7: o.max_iterations = UINT32_MAX; break; /* bounded by a cancelling callback below */
            default: break;
            }
            {
                int kind = (int)rng_below(r, 6);
                if (o.max_iterations == UINT32_MAX) kind = CB_CANCEL;
                if (kind <= CB_FREE_SELF) {
                    static const int32_t vals[] = {1, -1, INT32_MAX, INT32_MIN, 2};
                    cb.kind = kind;
                    cb.cancel_at = 1 + (int)rng_below(r, 4);
                    cb.cancel_value = vals[rng_below(r, 5)];
                    cb.self = (KpsScene *)h.p;
                    cb.other = h.kind == H_LIVE && other_live_scene(h.slot) >= 0 ? S[other_live_scene(h.slot)].h : NULL;
                    cb.design = any_live_design() >= 0 ? D[any_live_design()].h : NULL;
                    if (kind == CB_FREE_SELF && (h.kind != H_LIVE || !rng_chance(r, 0.3))) cb.kind = CB_COUNT;
                    o.progress = progress;
                    o.user_data = &cb;
                }
            }
            snprintf(optdesc, sizeof optdesc, "tolerance %g, max_iterations %u, callback %d (at %d)", o.tolerance,
                     (unsigned)o.max_iterations, o.progress ? cb.kind : -1, cb.cancel_at);
        }
    }
    if (invalid) allowed |= ST(KPS_ERROR_INVALID_ARGUMENT); /* checked before or after the handle */
    if (!allowed)
        allowed = ST(KPS_OK) | ST(KPS_ERROR_NOT_CONVERGED) | ST(KPS_ERROR_NUMERICAL) | (step ? 0u : ST(KPS_ERROR_CANCELLED));
    if (h.kind == H_LIVE) state_take(h.slot, &before);
    sentinel_report(&rep);
    ARGS("%s, %s, %s", h.what, step ? "-" : optdesc, use_rep ? "&report" : "NULL");
    if (step)
        st = kps_scene_step((KpsScene *)h.p, use_rep ? &rep : NULL);
    else {
        sup_counters[C_SOLVES]++;
        st = kps_scene_solve((KpsScene *)h.p, op, use_rep ? &rep : NULL);
    }
    check_call(fn, st, allowed, args);
    if (cb.calls && cb.bad_reentry)
        CHECKF(0, "case %ld step %d: inside the progress callback of %s(%s): %s (%d bad re-entrant calls; expected "
               "KPS_ERROR_BUSY with nothing written)", g_case, g_step, fn, args, cb.bad_what, cb.bad_reentry);
    CHECKF(cb.nonfinite == 0, "case %ld step %d: the progress callback got a non-finite or negative residual/energy", g_case,
           g_step);
    if (cb.returned_nonzero)
        CHECKF(st == KPS_ERROR_CANCELLED, "case %ld step %d: the callback returned %d but %s returned %s", g_case, g_step,
               (int)cb.cancel_value, fn, kps_status_name(st));
    if (st == KPS_ERROR_CANCELLED) {
        sup_counters[C_CANCELLED]++;
        CHECKF(cb.returned_nonzero, "case %ld step %d: KPS_ERROR_CANCELLED although the callback never asked", g_case, g_step);
    }
    if (use_rep) {
        int ran = status_in(st, ST(KPS_OK) | ST(KPS_ERROR_NOT_CONVERGED) | ST(KPS_ERROR_NUMERICAL) | ST(KPS_ERROR_CANCELLED));
        if (ran) {
            CHECKF(!report_untouched(&rep) && rep.status == st, "case %ld step %d: %s returned %s, report %s", g_case, g_step,
                   fn, kps_status_name(st), report_untouched(&rep) ? "not written" : kps_status_name(rep.status));
            if (!step && op)
                CHECKF(rep.iterations <= o.max_iterations, "case %ld step %d: %u iterations with max_iterations %u", g_case,
                       g_step, (unsigned)rep.iterations, (unsigned)o.max_iterations);
            if (step) CHECKF(rep.iterations <= 1, "case %ld step %d: a step took %u iterations", g_case, g_step,
                             (unsigned)rep.iterations);
            if (st == KPS_OK && !step) CHECKF(rep.stable, "case %ld step %d: KPS_OK but not stable", g_case, g_step);
            CHECKF(isfinite(rep.residual) && isfinite(rep.energy) && rep.seconds >= 0.0,
                   "case %ld step %d: report with residual %g energy %g seconds %g", g_case, g_step, rep.residual, rep.energy,
                   rep.seconds);
        } else {
            CHECKF(report_untouched(&rep), "case %ld step %d: %s wrote the report on %s (the solver did not run)", g_case,
                   g_step, fn, kps_status_name(st));
        }
    }
    if (cb.kind == CB_FREE_SELF && cb.calls >= cb.cancel_at) {
        sup_counters[C_FREE_IN_CALLBACK]++;
        CHECKF(cb.free_status == KPS_OK || cb.free_status == KPS_ERROR_BUSY,
               "case %ld step %d: kps_scene_free(self) inside the callback returned %s", g_case, g_step,
               kps_status_name(cb.free_status));
    }
    if (h.kind == H_LIVE) {
        if (cb.freed_self) {
            KpsSceneInfo info;
            drop_scene_slot(h.slot);
            check_call("kps_scene_info", kps_scene_info(h.p, &info), ST(KPS_ERROR_INVALID_HANDLE), "freed in the callback");
        } else {
            sup_counters[C_STATE_CHECKS]++;
            if (!status_in(st, ST(KPS_OK) | ST(KPS_ERROR_NOT_CONVERGED) | ST(KPS_ERROR_NUMERICAL) | ST(KPS_ERROR_CANCELLED)) ||
                (st == KPS_ERROR_CANCELLED && cb.calls == 1))
                CHECKF(state_same(h.slot, &before),
                       "case %ld step %d: %s(%s) returned %s %sbut the scene's state changed", g_case, g_step, fn, args,
                       kps_status_name(st), st == KPS_ERROR_CANCELLED ? "at the first callback (no accepted iterate) " : "");
            else
                CHECKF(all_finite_positions(h.slot), "case %ld step %d: %s(%s) -> %s left non-finite positions", g_case,
                       g_step, fn, args, kps_status_name(st));
            /* sizes and design never change in a solve */
            {
                KpsSceneInfo info;
                char *j = scene_design_json(h.p);
                kps_scene_info(h.p, &info);
                CHECKF(info_equal(&info, &S[h.slot].info) && j && S[h.slot].json && strcmp(j, S[h.slot].json) == 0,
                       "case %ld step %d: %s changed the scene's sizes or design", g_case, g_step, fn);
                free(j);
            }
        }
        state_free(&before);
    }
}

static void call_set_design(rng_t *r) {
    char args[160];
    harg s = pick_scene(r), d = pick_design(r);
    unsigned allowed = handle_errors(s) | handle_errors(d);
    sstate before;
    KpsStatus st;
    COUNT_FN(23);
    if (!allowed) allowed = ST(KPS_OK) | ST(KPS_ERROR_INVALID_DESIGN) | ST(KPS_ERROR_NUMERICAL);
    if (s.kind == H_LIVE) state_take(s.slot, &before);
    ARGS("%s, %s", s.what, d.what);
    st = kps_scene_set_design((KpsScene *)s.p, d.p);
    check_call("kps_scene_set_design", st, allowed, args);
    if (s.kind == H_LIVE) {
        if (st == KPS_OK) {
            char *dj = design_json_quiet(d.p);
            refresh_scene(s.slot);
            CHECKF(dj && S[s.slot].json && strcmp(dj, S[s.slot].json) == 0,
                   "case %ld step %d: after set_design the scene's design differs from the design", g_case, g_step);
            free(dj);
            CHECK(all_finite_positions(s.slot));
        } else {
            sup_counters[C_STATE_CHECKS]++;
            CHECKF(state_same(s.slot, &before), "case %ld step %d: kps_scene_set_design(%s) failed with %s but changed the scene",
                   g_case, g_step, args, kps_status_name(st));
        }
        state_free(&before);
    }
}

/* A random index: usually in range, sometimes at or past the end, or huge. */
static size_t pick_index(rng_t *r, size_t n) {
    switch (rng_below(r, 6)) {
    case 0: return n;
    case 1: return SIZE_MAX / 2;
    default: return n ? rng_below(r, n) : 0;
    }
}

/* Forward design edits: random arguments (indices in and out of range, NaN/huge numbers,
   NULL out-parameters). A failed edit must leave the design's JSON unchanged. */
static void call_design_edit(rng_t *r) {
    char args[200];
    harg h = pick_design(r);
    unsigned allowed = handle_errors(h);
    char *before = h.kind == H_LIVE ? design_json_quiet(h.p) : NULL;
    size_t q = h.kind == H_LIVE ? D[h.slot].nparams / 4 : 4, rods = 6, out_rod = 0;
    size_t out_pt = 0;
    int null_out = rng_chance(r, 0.1);
    static const double nums[] = {1.3, 1.05, 2.0, 0.0, -1.0, NAN, INFINITY, 1e300, 0.5, 1.5, 2.25};
    double x = nums[rng_below(r, sizeof nums / sizeof nums[0])];
    const char *fn;
    KpsStatus st;
    unsigned base = ST(KPS_OK) | ST(KPS_ERROR_INVALID_ARGUMENT) | ST(KPS_ERROR_INVALID_DESIGN);
    COUNT_FN(25);
    switch (rng_below(r, 8)) {
    case 0:
        fn = "kps_design_set_stretch";
        ARGS("%s, %g", h.what, x);
        st = kps_design_set_stretch((KpsDesign *)h.p, x);
        break;
    case 1: {
        size_t rod = pick_index(r, rods);
        int g = rng_chance(r, 0.5);
        fn = "kps_design_set_rod_ghost";
        ARGS("%s, rod %lu, %d", h.what, (unsigned long)rod, g);
        st = kps_design_set_rod_ghost((KpsDesign *)h.p, rod, g != 0);
        break;
    }
    case 2: {
        size_t c = pick_index(r, q);
        int on = rng_chance(r, 0.6);
        fn = "kps_design_set_split";
        ARGS("%s, point %lu, %d", h.what, (unsigned long)c, on);
        st = kps_design_set_split((KpsDesign *)h.p, c, on != 0);
        break;
    }
    case 3:
    case 4: {
        size_t rod = pick_index(r, rods);
        int split = rng_chance(r, 0.5);
        fn = split ? "kps_design_split_rod" : "kps_design_insert_control_point";
        ARGS("%s, rod %lu, t %g%s", h.what, (unsigned long)rod, x, null_out ? ", NULL out" : "");
        st = split ? kps_design_split_rod((KpsDesign *)h.p, rod, x, null_out ? NULL : &out_pt)
                   : kps_design_insert_control_point((KpsDesign *)h.p, rod, x, null_out ? NULL : &out_pt);
        if (null_out) base |= ST(KPS_ERROR_NULL_ARGUMENT);
        break;
    }
    case 5: {
        size_t c = pick_index(r, q);
        fn = "kps_design_remove_control_point";
        ARGS("%s, point %lu", h.what, (unsigned long)c);
        st = kps_design_remove_control_point((KpsDesign *)h.p, c);
        break;
    }
    case 6: {
        KpsRodPoint pts[4];
        size_t n = 2 + rng_below(r, 3), k;
        int closed = n >= 3 && rng_chance(r, 0.3);
        for (k = 0; k < n; k++) {
            pts[k].control_point = rng_chance(r, 0.5) ? -1 : (rng_chance(r, 0.1) ? -5 : (int64_t)pick_index(r, q));
            pts[k].xy[0] = (rng_unit(r) - 0.5) * 200.0;
            pts[k].xy[1] = rng_chance(r, 0.05) ? NAN : (rng_unit(r) - 0.5) * 200.0;
        }
        fn = "kps_design_add_rod";
        ARGS("%s, %lu points, closed %d%s", h.what, (unsigned long)n, closed, null_out ? ", NULL out" : "");
        st = kps_design_add_rod((KpsDesign *)h.p, pts, n, closed != 0, null_out ? NULL : &out_rod);
        if (null_out) base |= ST(KPS_ERROR_NULL_ARGUMENT);
        break;
    }
    default: {
        size_t rod = pick_index(r, rods);
        fn = "kps_design_remove_rod";
        ARGS("%s, rod %lu", h.what, (unsigned long)rod);
        st = kps_design_remove_rod((KpsDesign *)h.p, rod);
        break;
    }
    }
    if (!allowed) allowed = base;
    /* a NULL out-parameter (base has NULL_ARGUMENT only for the calls that got one) may be
       reported before the handle is looked up */
    allowed |= base & ST(KPS_ERROR_NULL_ARGUMENT);
    check_call(fn, st, allowed, args);
    if (h.kind == H_LIVE) {
        if (st != KPS_OK) {
            char *after = design_json_quiet(h.p);
            sup_counters[C_STATE_CHECKS]++;
            CHECKF(before && after && strcmp(before, after) == 0,
                   "case %ld step %d: %s(%s) failed with %s but changed the design's JSON", g_case, g_step, fn, args,
                   kps_status_name(st));
            free(after);
        } else {
            CHECK_OK(kps_design_parameter_count(h.p, &D[h.slot].nparams));
        }
    }
    free(before);
}

/* Guidance queries and the stretch compensation: read-only for the scene (its observable state
   must not change), with random fields, rods, buffer lengths and stretches. */
static void call_guidance(rng_t *r) {
    char args[160];
    harg s = pick_scene(r);
    unsigned allowed = handle_errors(s);
    sstate before;
    size_t V = s.kind == H_LIVE ? S[s.slot].info.vertices : 8, n;
    const char *fn;
    KpsStatus st;
    COUNT_FN(26);
    if (s.kind == H_LIVE) state_take(s.slot, &before);
    switch (rng_below(r, 4)) {
    case 0: {
        uint32_t f = rng_chance(r, 0.8) ? (uint32_t)rng_below(r, 3) : (uint32_t)rng_next(r);
        gbuf g;
        n = pick_len(r, V);
        gb_alloc(&g, n, sizeof(double));
        fn = "kps_scene_field";
        ARGS("%s, field %u, n %lu (vertices %lu)", s.what, (unsigned)f, (unsigned long)n, (unsigned long)V);
        st = kps_scene_field((KpsScene *)s.p, f, (double *)g.p, n);
        if (!allowed) allowed = ST(KPS_OK) | ST(KPS_ERROR_INVALID_ARGUMENT) | ST(KPS_ERROR_BUFFER_TOO_SMALL) |
                                (g.p ? 0u : ST(KPS_ERROR_NULL_ARGUMENT));
        CHECKF(gb_guard_ok(&g), "case %ld step %d: kps_scene_field wrote past the buffer", g_case, g_step);
        free(g.p);
        break;
    }
    case 1: {
        KpsRodStrain rs;
        size_t rod = pick_index(r, s.kind == H_LIVE ? S[s.slot].info.rods : 4);
        fn = "kps_scene_rod_strain";
        ARGS("%s, rod %lu", s.what, (unsigned long)rod);
        st = kps_scene_rod_strain((KpsScene *)s.p, rod, &rs);
        if (!allowed) allowed = ST(KPS_OK) | ST(KPS_ERROR_INVALID_ARGUMENT);
        if (st == KPS_OK) CHECK(rs.min <= rs.mean && rs.mean <= rs.max);
        break;
    }
    case 2: {
        size_t need = 0, len = 0;
        gbuf g;
        fn = "kps_scene_design_report";
        if (s.kind == H_LIVE) CHECK_OK(kps_scene_design_report((KpsScene *)s.p, NULL, 0, &need));
        n = pick_len(r, need);
        gb_alloc(&g, n, 1);
        ARGS("%s, cap %lu (needed %lu)", s.what, (unsigned long)n, (unsigned long)need);
        st = kps_scene_design_report((KpsScene *)s.p, (char *)g.p, n, &len);
        if (!allowed) allowed = ST(KPS_OK) | ST(KPS_ERROR_BUFFER_TOO_SMALL) | (g.p ? 0u : ST(KPS_ERROR_NULL_ARGUMENT));
        if (st == KPS_OK && g.p) CHECK(len == need && strlen((char *)g.p) + 1 == len);
        CHECKF(gb_guard_ok(&g), "case %ld step %d: kps_scene_design_report wrote past the buffer", g_case, g_step);
        free(g.p);
        break;
    }
    default: {
        static const double st_vals[] = {1.35, 1.2, -1.0, NAN, 1e300};
        double x = st_vals[rng_below(r, 5)];
        KpsDesign *out = NULL;
        KpsStretchReport rep;
        fn = "kps_scene_compensate_stretch";
        ARGS("%s, stretch %g", s.what, x);
        st = kps_scene_compensate_stretch((KpsScene *)s.p, x, &out, &rep);
        if (!allowed)
            allowed = ST(KPS_OK) | ST(KPS_ERROR_INVALID_ARGUMENT) | ST(KPS_ERROR_NOT_CONVERGED) |
                      ST(KPS_ERROR_NUMERICAL) | ST(KPS_ERROR_INVALID_DESIGN);
        if (out) adopt_design(out); /* also at the iteration limit (NOT_CONVERGED) */
        else CHECKF(st != KPS_OK, "case %ld step %d: KPS_OK without a design", g_case, g_step);
        break;
    }
    }
    check_call(fn, st, allowed, args);
    if (s.kind == H_LIVE) {
        sup_counters[C_STATE_CHECKS]++;
        CHECKF(state_same(s.slot, &before), "case %ld step %d: %s(%s) changed the scene", g_case, g_step, fn, args);
        state_free(&before);
    }
}

static void call_misc(rng_t *r) {
    COUNT_FN(24);
    switch (rng_below(r, 3)) {
    case 0: {
        int32_t v = rng_chance(r, 0.5) ? (int32_t)rng_below(r, 20) - 3 : (int32_t)(uint32_t)rng_next(r);
        const char *s = kps_status_name(v);
        CHECKF(s != NULL && (v >= 0 && v < N_STATUS ? strncmp(s, "KPS_", 4) == 0 && strcmp(s, "KPS_UNKNOWN_STATUS") != 0
                                                  : strcmp(s, "KPS_UNKNOWN_STATUS") == 0),
               "kps_status_name(%d) = %s", (int)v, s ? s : "NULL");
        break;
    }
    case 1: {
        size_t need = kps_last_error_message(NULL, 0), cap = pick_len(r, need), got;
        gbuf g;
        gb_alloc(&g, cap, 1);
        got = kps_last_error_message((char *)g.p, cap);
        CHECKF(got == need && gb_guard_ok(&g) && (cap == 0 || memchr(g.p, 0, cap) != NULL),
               "kps_last_error_message(buf, %lu): returned %lu (needed %lu), guard %s", (unsigned long)cap,
               (unsigned long)got, (unsigned long)need, gb_guard_ok(&g) ? "ok" : "overwritten");
        free(g.p);
        break;
    }
    default:
        CHECK(kps_version() == (uint32_t)(KPS_VERSION_MAJOR * 10000 + KPS_VERSION_MINOR * 100 + KPS_VERSION_PATCH));
        CHECK(kps_version_string() != NULL);
        break;
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Cases                                                                                      */
/* ------------------------------------------------------------------------------------------ */

static void run_case(long ci) {
    rng_t r;
    int steps, k;
    sup_case_begin(ci);
    g_case = ci;
    g_context = "fuzz_api";
    rng_seed(&r, g_seed, (uint64_t)ci);
    sup_counters[C_CASES]++;
    if (g_verbose) printf("case %ld\n", ci);
    /* initial pool */
    {
        int nd = 1 + (int)rng_below(&r, 3), ns = (int)rng_below(&r, 3);
        for (k = 0; k < nd; k++) {
            KpsDesign *d = NULL;
            size_t t = rng_below(&r, N_TEXTS);
            if (CHECK_OK(kps_design_from_json(TEXTS[t], TEXT_LENS[t], &d))) adopt_design(d);
        }
        for (k = 0; k < ns; k++) {
            int i = any_live_design();
            KpsScene *s = NULL;
            if (i < 0) break;
            i = (int)rng_below(&r, ND);
            while (!D[i].h) i = (i + 1) % ND;
            if (CHECK_OK(kps_scene_new(D[i].h, &s))) adopt_scene(s);
        }
    }
    steps = 15 + (int)rng_below(&r, 46);
    for (g_step = 0; g_step < steps; g_step++) {
        switch (rng_below(&r, 30)) {
        case 0: call_from_json(&r); break;
        case 1: call_from_file(&r); break;
        case 2: call_to_json(&r); break;
        case 3: call_design_free(&r); break;
        case 4: call_clone(&r); break;
        case 5: call_param_count(&r); break;
        case 6: call_get_params(&r); break;
        case 7:
        case 8: call_set_params(&r); break;
        case 9:
        case 10: call_scene_new(&r); break;
        case 11: call_scene_free(&r); break;
        case 12: call_info(&r); break;
        case 13: call_get_design(&r); break;
        case 14: call_array(&r, 0); break;
        case 15:
        case 16: call_array(&r, 1); break;
        case 17: call_array(&r, 2); break;
        case 18: call_cp_vertex(&r); break;
        case 19: call_rod_vertices(&r); break;
        case 20: call_export(&r); break;
        case 21: call_options_default(&r); break;
        case 22:
        case 23:
        case 24: call_solve(&r, 0); break;
        case 25: call_solve(&r, 1); break;
        case 26:
        case 27: call_set_design(&r); break;
        case 28: call_design_edit(&r); break;
        case 29: call_guidance(&r); break;
        default: call_misc(&r); break;
        }
    }
    /* release the pool */
    for (k = 0; k < NS; k++)
        if (S[k].h) {
            CHECK_OK(kps_scene_free(S[k].h));
            drop_scene_slot(k);
        }
    for (k = 0; k < ND; k++)
        if (D[k].h) {
            CHECK_OK(kps_design_free(D[k].h));
            drop_design_slot(k);
        }
    sup_case_end();
}

static void run_range(long first, long last, double deadline) {
    long i;
    for (i = first; i < last; i++) {
        if (now_seconds() >= deadline) break;
        run_case(i);
    }
}

static void describe_case(long i, const char *dir, char *out, size_t cap) {
    (void)dir;
    snprintf(out, cap, "call sequence of case %ld (replay: KPS_FUZZ_CASE=%ld KPS_FUZZ_INPROCESS=1 KPS_FUZZ_VERBOSE=1)", i, i);
}

int main(int argc, char **argv) {
    struct sup_spec spec;
    double budget;
    long first = 0, last = LONG_MAX, one;
    int rc, k;
    static char names[N_FN][96];
    if (argc < 3) {
        fprintf(stderr, "usage: %s <repo-root> <work-dir>\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    g_dir = argv[2];
    mkdir(g_dir, 0755);
    init_strict();
    g_seed = (uint64_t)env_long("KPS_FUZZ_SEED", 20240606L);
    budget = env_double("KPS_FUZZ_SECONDS", 35.0);
    g_verbose = (int)env_long("KPS_FUZZ_VERBOSE", 0);
    one = env_long("KPS_FUZZ_CASE", -1);
    if (one >= 0) {
        first = one;
        last = one + 1;
        budget = 1e9;
    }
    if (env_long("KPS_FUZZ_CASES", -1) > 0) last = first + env_long("KPS_FUZZ_CASES", -1);

    TEXTS[0] = SMALL_SQUARE;
    TEXTS[1] = SMALL_RODS;
    TEXTS[2] = SMALL_FILM;
    TEXTS[3] = SMALL_CROSS;
    g_elastica_path = design_path("elastica.json");
    {
        size_t n = 0;
        char *t = read_file(g_elastica_path, &n);
        if (!t) {
            fprintf(stderr, "cannot read %s\n", g_elastica_path);
            return 2;
        }
        TEXTS[4] = t;
    }
    for (k = 0; k < N_TEXTS; k++) {
        KpsDesign *d = NULL;
        TEXT_LENS[k] = strlen(TEXTS[k]);
        if (kps_design_from_json(TEXTS[k], TEXT_LENS[k], &d) != KPS_OK) {
            fprintf(stderr, "seed design %d does not load: %s\n", k, last_message());
            return 2;
        }
        kps_design_free(d);
    }
    g_missing_path = join_path(g_dir, "no-such-dir/none.json");
    {
        char name[64];
        snprintf(name, sizeof name, "fuzz_api-bad-%d.json", (int)getpid());
        g_bad_file_path = join_path(g_dir, name);
    }
    write_file(g_bad_file_path, "{\"kps\": 1, \xff}", 14);
    g_heap_junk = (unsigned char *)xmalloc(256);
    for (k = 0; k < 256; k++) g_heap_junk[k] = (unsigned char)(k * 37 + 11);

    for (k = 0; k < SUP_NCOUNT; k++) COUNTER_NAMES[k] = NULL;
    COUNTER_NAMES[C_CASES] = "cases";
    COUNTER_NAMES[C_CALLS] = "calls checked";
    COUNTER_NAMES[C_OK] = "  returned KPS_OK";
    COUNTER_NAMES[C_ERR] = "  returned an error";
    COUNTER_NAMES[C_CALLBACK_CALLS] = "progress callbacks";
    COUNTER_NAMES[C_BUSY_CHECKED] = "re-entrant calls checked for KPS_ERROR_BUSY";
    COUNTER_NAMES[C_CANCELLED] = "cancelled solves";
    COUNTER_NAMES[C_SOLVES] = "kps_scene_solve calls";
    COUNTER_NAMES[C_FREE_IN_CALLBACK] = "scene freed inside its own callback";
    COUNTER_NAMES[C_STATE_CHECKS] = "state-unchanged / finite-state checks";
    for (k = 0; k < N_FN && C_FN0 + k < SUP_NCOUNT; k++) {
        snprintf(names[k], sizeof names[k], "  calls of %s", FN_NAMES[k]);
        COUNTER_NAMES[C_FN0 + k] = names[k];
    }

    memset(&spec, 0, sizeof spec);
    spec.name = "fuzz_api";
    spec.counter_names = COUNTER_NAMES;
    spec.phase_names = PHASE_NAMES;
    g_time_scale = env_double("KPS_FUZZ_TIME_SCALE", 1.0);
    spec.phase_limit[0] = 30.0 * g_time_scale;
    spec.run = run_range;
    spec.describe = describe_case;
    printf("fuzz_api: seed %llu, budget %.0f s\n", (unsigned long long)g_seed, budget);
    fflush(stdout);
    rc = sup_main(&spec, first, last, budget, g_dir);
    remove(g_bad_file_path);
    free(g_missing_path);
    free(g_bad_file_path);
    free(g_elastica_path);
    free((void *)TEXTS[4]);
    free(g_heap_junk);
    return rc;
}
