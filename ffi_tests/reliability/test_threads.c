/*
 * Concurrency of the kps C ABI, from C with pthreads.
 *
 * Usage: test_threads <repo-root>
 *
 *  1. Parallel scenes: N = 4 threads, each with its own scene of designs/disk-cross.json, solve
 *     concurrently; positions, iteration counts and energies are bit-identical to a serial solve in
 *     the main thread (and to each other).
 *  2. One handle, two threads: thread A advances one scene by chunks of kps_scene_solve
 *     (max_iterations 6, retrying on KPS_ERROR_BUSY) while thread B hammers it with kps_scene_info,
 *     kps_scene_positions and other queries. Every call returns KPS_OK or KPS_ERROR_BUSY; every
 *     positions snapshot B reads is bit-identical to one of the states of the serial chunked run
 *     (never a torn or intermediate state); A's chunks and the final state equal the serial run.
 *     Two threads solving the same scene at once: one is served, the other gets KPS_ERROR_BUSY.
 *  3. Free while in use: a scene freed (kps_scene_free) by the main thread while another thread is
 *     inside kps_scene_solve on it (held at a known iteration through the progress callback); the
 *     solve finishes without a crash and every later use is KPS_ERROR_INVALID_HANDLE. Then many
 *     random races: a worker loops over queries / to_json / scene_new on a design or scene that the
 *     main thread frees at a random moment; results are OK / BUSY until the free and
 *     KPS_ERROR_INVALID_HANDLE after it, never a crash.
 *  4. The last error message stays per thread while threads fail concurrently.
 *
 * Exit status 0 when every check passed. Build with -pthread (the harness adds
 * -fsanitize=address,undefined).
 */
#include "common.h"

#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>

#define NT 4

/* ------------------------------------------------------------------------------------------ */
/* 1. Parallel scenes                                                                         */
/* ------------------------------------------------------------------------------------------ */

struct par_job {
    const char *design;
    KpsStatus new_status, solve_status;
    KpsSolveReport report;
    double *xyz;
    size_t V;
    double seconds;
    atomic_int *go;
};

static void *par_main(void *arg) {
    struct par_job *j = (struct par_job *)arg;
    KpsDesign *d = NULL;
    KpsScene *s = NULL;
    double t0;
    while (!atomic_load(j->go)) sched_yield();
    t0 = now_seconds();
    j->new_status = kps_design_from_file(j->design, &d);
    if (j->new_status == KPS_OK) j->new_status = kps_scene_new(d, &s);
    if (j->new_status == KPS_OK) {
        j->solve_status = kps_scene_solve(s, NULL, &j->report);
        j->xyz = positions_quiet(s, &j->V);
    }
    j->seconds = now_seconds() - t0;
    if (s) kps_scene_free(s);
    if (d) kps_design_free(d);
    return NULL;
}

static void test_parallel(const double *ref, size_t V, const KpsSolveReport *ref_rep) {
    struct par_job jobs[NT];
    pthread_t t[NT];
    atomic_int go;
    char *path = design_path("disk-cross.json");
    int k;
    double t0;
    g_context = "parallel scenes";
    atomic_init(&go, 0);
    for (k = 0; k < NT; k++) {
        memset(&jobs[k], 0, sizeof jobs[k]);
        jobs[k].design = path;
        jobs[k].go = &go;
        CHECK(pthread_create(&t[k], NULL, par_main, &jobs[k]) == 0);
    }
    t0 = now_seconds();
    atomic_store(&go, 1);
    for (k = 0; k < NT; k++) pthread_join(t[k], NULL);
    printf("    %d threads, own disk-cross scenes, solved concurrently in %.2f s wall\n", NT, now_seconds() - t0);
    for (k = 0; k < NT; k++) {
        CHECK_OK(jobs[k].new_status);
        CHECK_OK(jobs[k].solve_status);
        printf("    thread %d: %s, %u iterations, energy %.17g, %.2f s\n", k, kps_status_name(jobs[k].solve_status),
               (unsigned)jobs[k].report.iterations, jobs[k].report.energy, jobs[k].seconds);
        if (CHECK(jobs[k].xyz != NULL && jobs[k].V == V)) {
            size_t i = first_diff(jobs[k].xyz, ref, 3 * V);
            CHECKF(i == 3 * V,
                   "thread %d's positions differ from the serial solve: first at coordinate %lu (%.17g vs %.17g), max "
                   "difference %.3e mm",
                   k, (unsigned long)i, jobs[k].xyz[i < 3 * V ? i : 0], ref[i < 3 * V ? i : 0],
                   max_abs_diff(jobs[k].xyz, ref, 3 * V));
        }
        CHECKF(reports_match(&jobs[k].report, ref_rep),
               "thread %d's report differs from the serial one: %u vs %u iterations, energy %.17g vs %.17g", k,
               (unsigned)jobs[k].report.iterations, (unsigned)ref_rep->iterations, jobs[k].report.energy, ref_rep->energy);
        free(jobs[k].xyz);
    }
    free(path);
}

/* ------------------------------------------------------------------------------------------ */
/* 2. One handle, two threads                                                                 */
/* ------------------------------------------------------------------------------------------ */

#define CHUNK 6
#define MAX_SNAP 256

struct snapshots {
    size_t n, V;
    double *xyz[MAX_SNAP]; /* state after chunk k (0 = initial) */
    uint64_t hash[MAX_SNAP];
    KpsStatus status[MAX_SNAP];
};

static void snap_add(struct snapshots *s, const KpsScene *sc, KpsStatus st) {
    if (s->n >= MAX_SNAP) return;
    s->xyz[s->n] = positions_quiet(sc, &s->V);
    s->hash[s->n] = s->xyz[s->n] ? positions_hash(s->xyz[s->n], 3 * s->V) : 0;
    s->status[s->n] = st;
    s->n++;
}

/* Index of the snapshot equal to xyz, or -1. */
static int snap_find(const struct snapshots *s, const double *xyz) {
    uint64_t h = positions_hash(xyz, 3 * s->V);
    size_t k;
    for (k = 0; k < s->n; k++)
        if (s->hash[k] == h && memcmp(s->xyz[k], xyz, 3 * s->V * sizeof(double)) == 0) return (int)k;
    return -1;
}

struct hammer {
    KpsScene *scene;
    const struct snapshots *ref;
    atomic_int stop;
    atomic_long ok; /* read by the solving thread */
    long busy, other, calls, torn, snaps_seen;
    atomic_int max_snapshot; /* read by the solving thread while it waits for the final state */
    char bad[512];
};

static void *hammer_main(void *arg) {
    struct hammer *h = (struct hammer *)arg;
    size_t V = h->ref->V;
    double *xyz = (double *)xmalloc((3 * V + 1) * sizeof(double));
    double *xy = (double *)xmalloc((2 * V + 1) * sizeof(double));
    uint32_t *idx = (uint32_t *)xmalloc(3 * 4 * V * sizeof(uint32_t));
    unsigned k = 0;
    while (!atomic_load(&h->stop)) {
        KpsSceneInfo info;
        KpsStatus st;
        KpsDesign *d = NULL;
        uint32_t v;
        size_t cnt;
        int which = (int)(k++ % 8);
        switch (which) {
        case 0:
        case 1:
        case 2: st = kps_scene_positions(h->scene, xyz, 3 * V); break;
        case 3: st = kps_scene_info(h->scene, &info); break;
        case 4: st = kps_scene_layout_positions(h->scene, xy, 2 * V); break;
        case 5: st = kps_scene_triangles(h->scene, idx, 3 * 4 * V); break;
        case 6:
            st = kps_scene_get_design(h->scene, &d);
            if (st == KPS_OK) kps_design_free(d);
            break;
        default:
            st = k % 2 ? kps_scene_control_point_vertex(h->scene, 16, &v) : kps_scene_rod_vertices(h->scene, 0, NULL, 0, &cnt);
            break;
        }
        h->calls++;
        if (st == KPS_OK) {
            atomic_fetch_add(&h->ok, 1);
            if (which <= 2) {
                int s = snap_find(h->ref, xyz);
                h->snaps_seen++;
                if (s < 0) {
                    if (!h->torn++)
                        snprintf(h->bad, sizeof h->bad,
                                 "kps_scene_positions returned KPS_OK with positions that match no state of the serial "
                                 "run (a torn or intermediate state)");
                } else if (s > atomic_load(&h->max_snapshot)) {
                    atomic_store(&h->max_snapshot, s);
                } else if (s < atomic_load(&h->max_snapshot)) {
                    if (!h->torn++)
                        snprintf(h->bad, sizeof h->bad, "positions went back from chunk %d to chunk %d",
                                 atomic_load(&h->max_snapshot), s);
                }
            } else if (which == 3 && info.vertices != V) {
                if (!h->torn++) snprintf(h->bad, sizeof h->bad, "kps_scene_info reported %lu vertices", (unsigned long)info.vertices);
            }
        } else if (st == KPS_ERROR_BUSY) {
            h->busy++;
        } else {
            if (!h->other++) {
                char m[300];
                kps_last_error_message(m, sizeof m); /* this thread's message (last_message() is not thread-safe) */
                snprintf(h->bad, sizeof h->bad, "a query on the shared scene returned %s: %.300s", kps_status_name(st), m);
            }
        }
    }
    free(xyz);
    free(xy);
    free(idx);
    return NULL;
}

struct solver_args {
    KpsScene *scene;
    KpsSolveOptions opts;
    KpsStatus status;
    KpsSolveReport report;
    atomic_int *go;
};
static void *solver_main(void *arg) {
    struct solver_args *a = (struct solver_args *)arg;
    while (!atomic_load(a->go)) sched_yield();
    a->status = kps_scene_solve(a->scene, &a->opts, &a->report);
    return NULL;
}

static void test_shared(void) {
    struct snapshots ref;
    KpsScene *serial, *shared;
    KpsSolveOptions o;
    KpsStatus st;
    struct hammer h;
    pthread_t ht;
    size_t k, chunks = 0;
    long solve_busy = 0;
    double t0;

    g_context = "one scene, two threads";
    memset(&ref, 0, sizeof ref);
    serial = new_scene("disk-cross.json");
    shared = new_scene("disk-cross.json");
    if (!serial || !shared) goto out;
    kps_solve_options_default(&o);
    o.max_iterations = CHUNK;
    /* serial chunked run */
    snap_add(&ref, serial, KPS_OK);
    do {
        st = kps_scene_solve(serial, &o, NULL);
        snap_add(&ref, serial, st);
    } while (st == KPS_ERROR_NOT_CONVERGED && ref.n < MAX_SNAP);
    CHECKF(st == KPS_OK, "the serial chunked solve of disk-cross ended with %s after %lu chunks: %s", kps_status_name(st),
           (unsigned long)(ref.n - 1), last_message());
    printf("    serial run: %lu chunks of %d iterations, %s\n", (unsigned long)(ref.n - 1), CHUNK, kps_status_name(st));

    /* the same with a hammering second thread */
    memset(&h, 0, sizeof h);
    h.scene = shared;
    h.ref = &ref;
    atomic_init(&h.stop, 0);
    atomic_init(&h.ok, 0);
    atomic_init(&h.max_snapshot, -1);
    CHECK(pthread_create(&ht, NULL, hammer_main, &h) == 0);
    t0 = now_seconds();
    for (k = 1; k < ref.n + 2; k++) {
        double *xyz = NULL;
        do {
            st = kps_scene_solve(shared, &o, NULL);
            if (st == KPS_ERROR_BUSY) {
                solve_busy++;
                sched_yield();
            }
        } while (st == KPS_ERROR_BUSY);
        chunks++;
        /* our own read of the state reached (retry while the other thread holds it) */
        while (!(xyz = positions_quiet(shared, NULL))) sched_yield();
        if (k < ref.n) {
            size_t i = first_diff(xyz, ref.xyz[k], 3 * ref.V);
            CHECKF(st == ref.status[k], "chunk %lu returned %s, serial run %s", (unsigned long)k, kps_status_name(st),
                   kps_status_name(ref.status[k]));
            CHECKF(i == 3 * ref.V, "after chunk %lu the shared scene differs from the serial run at coordinate %lu (max %.3e mm)",
                   (unsigned long)k, (unsigned long)i, max_abs_diff(xyz, ref.xyz[k], 3 * ref.V));
        }
        free(xyz);
        if (st == KPS_OK) break;
    }
    {
        /* let the other thread read the final state at least once (up to 10 s). Waiting for a
           few more KPS_OK calls was not enough: they can all be non-position queries (CI saw
           "latest snapshot of chunk 9" under ASan on a loaded machine). */
        double t1 = now_seconds();
        while (atomic_load(&h.max_snapshot) < (int)ref.n - 1 && now_seconds() - t1 < 10.0) sched_yield();
    }
    atomic_store(&h.stop, 1);
    pthread_join(ht, NULL);
    printf("    shared scene: %lu chunks in %.2f s; solve got KPS_ERROR_BUSY %ld times (retried); the other thread made "
           "%ld calls: %ld KPS_OK, %ld KPS_ERROR_BUSY, %ld other; %ld position snapshots, the latest of chunk %d\n",
           (unsigned long)chunks, now_seconds() - t0, solve_busy, h.calls, (long)atomic_load(&h.ok), h.busy, h.other,
           h.snaps_seen, atomic_load(&h.max_snapshot));
    CHECKF(h.other == 0 && h.torn == 0, "%s", h.bad);
    CHECKF(atomic_load(&h.ok) > 0 && h.busy > 0, "the hammering thread saw %ld KPS_OK and %ld KPS_ERROR_BUSY (both expected)",
           (long)atomic_load(&h.ok), h.busy);
    CHECKF(atomic_load(&h.max_snapshot) == (int)ref.n - 1,
           "the hammering thread's latest snapshot is of chunk %d, the final state is chunk %lu", atomic_load(&h.max_snapshot),
           (unsigned long)(ref.n - 1));
    CHECKF(chunks == ref.n - 1, "the shared scene took %lu chunks, the serial run %lu", (unsigned long)chunks,
           (unsigned long)(ref.n - 1));
    {
        double *fin = positions_quiet(shared, NULL);
        CHECKF(fin && memcmp(fin, ref.xyz[ref.n - 1], 3 * ref.V * sizeof(double)) == 0,
               "the final state of the shared scene differs from the serial solve");
        free(fin);
    }

    /* two threads solving the same (solved) scene at once, from a fresh scene: one gets BUSY */
    g_context = "two solvers, one scene";
    {
        KpsScene *s2 = new_scene("disk-cross.json");
        struct solver_args a[2];
        pthread_t t[2];
        atomic_int go;
        int j, busy = 0, ok = 0;
        if (s2) {
            atomic_init(&go, 0);
            for (j = 0; j < 2; j++) {
                memset(&a[j], 0, sizeof a[j]);
                a[j].scene = s2;
                kps_solve_options_default(&a[j].opts);
                a[j].go = &go;
                sentinel_report(&a[j].report);
                CHECK(pthread_create(&t[j], NULL, solver_main, &a[j]) == 0);
            }
            atomic_store(&go, 1);
            for (j = 0; j < 2; j++) pthread_join(t[j], NULL);
            for (j = 0; j < 2; j++) {
                if (a[j].status == KPS_ERROR_BUSY) {
                    busy++;
                    CHECKF(report_untouched(&a[j].report), "a KPS_ERROR_BUSY solve wrote its report");
                } else {
                    CHECK_OK(a[j].status);
                    ok++;
                }
            }
            /* either serialized by luck (both OK, the second with 0 iterations) or one BUSY */
            CHECKF(ok >= 1 && ok + busy == 2, "two concurrent solves: %d OK, %d BUSY", ok, busy);
            printf("    two concurrent solves of one scene: %d KPS_OK, %d KPS_ERROR_BUSY\n", ok, busy);
            {
                double *fin = positions_quiet(s2, NULL);
                CHECKF(fin && memcmp(fin, ref.xyz[ref.n - 1], 3 * ref.V * sizeof(double)) == 0,
                       "after two concurrent solves the state differs from the serial solve");
                free(fin);
            }
            CHECK_OK(kps_scene_free(s2));
        }
    }
out:
    for (k = 0; k < ref.n; k++) free(ref.xyz[k]);
    if (serial) CHECK_OK(kps_scene_free(serial));
    if (shared) CHECK_OK(kps_scene_free(shared));
}

/* ------------------------------------------------------------------------------------------ */
/* 3. Free while in use                                                                       */
/* ------------------------------------------------------------------------------------------ */

struct held_solve {
    KpsScene *scene;
    atomic_int in_callback; /* set at the 3rd callback */
    atomic_int release;
    KpsStatus status;
    KpsSolveReport report;
    int calls;
};

static int32_t hold_cb(uint32_t it, double r, double e, void *user) {
    struct held_solve *h = (struct held_solve *)user;
    (void)it;
    (void)r;
    (void)e;
    if (++h->calls == 3) {
        atomic_store(&h->in_callback, 1);
        while (!atomic_load(&h->release)) sched_yield();
    }
    return 0;
}

static void *held_main(void *arg) {
    struct held_solve *h = (struct held_solve *)arg;
    KpsSolveOptions o;
    kps_solve_options_default(&o);
    o.max_iterations = 12;
    o.progress = hold_cb;
    o.user_data = h;
    h->status = kps_scene_solve(h->scene, &o, &h->report);
    return NULL;
}

struct racer {
    void *handle;
    int is_scene;
    atomic_int *freed; /* set by the main thread after kps_*_free returned */
    long ok, busy, invalid, bad, after_free_ok;
    int seen_invalid;
    KpsStatus bad_status;
};

static void *racer_main(void *arg) {
    struct racer *r = (struct racer *)arg;
    int k;
    for (k = 0; k < 400; k++) {
        KpsStatus st;
        int freed_before = atomic_load(r->freed);
        if (r->is_scene) {
            KpsSceneInfo info;
            double xyz[3];
            switch (k % 4) {
            case 0: st = kps_scene_info((KpsScene *)r->handle, &info); break;
            case 1: st = kps_scene_positions((KpsScene *)r->handle, xyz, 3); if (st == KPS_ERROR_BUFFER_TOO_SMALL) st = KPS_OK; break;
            case 2: st = kps_scene_step((KpsScene *)r->handle, NULL); if (st == KPS_ERROR_NOT_CONVERGED || st == KPS_ERROR_NUMERICAL) st = KPS_OK; break;
            default: {
                KpsDesign *d = NULL;
                st = kps_scene_get_design((KpsScene *)r->handle, &d);
                if (st == KPS_OK) kps_design_free(d);
                break;
            }
            }
        } else {
            size_t n;
            switch (k % 3) {
            case 0: st = kps_design_parameter_count((KpsDesign *)r->handle, &n); break;
            case 1: st = kps_design_to_json((KpsDesign *)r->handle, NULL, 0, &n); break;
            default: {
                KpsScene *s = NULL;
                st = kps_scene_new((KpsDesign *)r->handle, &s);
                if (st == KPS_OK) kps_scene_free(s);
                break;
            }
            }
        }
        if (st == KPS_OK) {
            r->ok++;
            if (freed_before) r->after_free_ok++; /* the call started after the free returned */
        } else if (st == KPS_ERROR_BUSY) {
            r->busy++;
        } else if (st == KPS_ERROR_INVALID_HANDLE) {
            r->invalid++;
            r->seen_invalid = 1;
        } else {
            r->bad++;
            r->bad_status = st;
        }
        if (r->seen_invalid && k > 20) break;
    }
    return NULL;
}

static void test_free_while_in_use(void) {
    struct held_solve h;
    pthread_t t;
    KpsStatus st;
    KpsSceneInfo info;
    int round;
    rng_t rng;

    g_context = "free while in use";
    memset(&h, 0, sizeof h);
    atomic_init(&h.in_callback, 0);
    atomic_init(&h.release, 0);
    h.scene = new_scene("disk-cross.json");
    if (!h.scene) return;
    CHECK(pthread_create(&t, NULL, held_main, &h) == 0);
    while (!atomic_load(&h.in_callback)) sched_yield();
    /* the solving thread is inside its progress callback, holding the scene */
    st = kps_scene_info(h.scene, &info);
    CHECKF(st == KPS_ERROR_BUSY, "kps_scene_info on a scene being solved by another thread returned %s", kps_status_name(st));
    st = kps_scene_free(h.scene);
    /* A handle in use is not freed (it used to be removed from the registry while the solve ran on). */
    CHECKF(st == KPS_ERROR_BUSY, "kps_scene_free on a scene being solved returned %s", kps_status_name(st));
    printf("    kps_scene_free while another thread is inside kps_scene_solve: %s\n", kps_status_name(st));
    atomic_store(&h.release, 1);
    pthread_join(t, NULL);
    CHECKF(status_in(h.status, ST(KPS_OK) | ST(KPS_ERROR_NOT_CONVERGED)),
           "the solve whose scene was freed meanwhile returned %s", kps_status_name(h.status));
    printf("    ...the solve finished: %s after %u iterations\n", kps_status_name(h.status), (unsigned)h.report.iterations);
    if (st == KPS_OK) {
        CHECK_STATUS(kps_scene_info(h.scene, &info), KPS_ERROR_INVALID_HANDLE);
        CHECK_STATUS(kps_scene_solve(h.scene, NULL, NULL), KPS_ERROR_INVALID_HANDLE);
        CHECK_STATUS(kps_scene_free(h.scene), KPS_ERROR_INVALID_HANDLE);
    } else {
        CHECK_OK(kps_scene_free(h.scene));
    }

    /* random races between a worker and a free */
    g_context = "free races";
    rng_seed(&rng, 77, 1);
    {
        long ok = 0, busy = 0, invalid = 0, bad = 0, late_ok = 0, free_busy = 0;
        char *path = design_path("elastica.json");
        for (round = 0; round < 120; round++) {
            struct racer r;
            atomic_int freed;
            KpsDesign *d = NULL;
            KpsScene *s = NULL;
            int is_scene = round % 2;
            if (!CHECK_OK(kps_design_from_file(path, &d))) break;
            if (is_scene && !CHECK_OK(kps_scene_new(d, &s))) break;
            memset(&r, 0, sizeof r);
            atomic_init(&freed, 0);
            r.handle = is_scene ? (void *)s : (void *)d;
            r.is_scene = is_scene;
            r.freed = &freed;
            CHECK(pthread_create(&t, NULL, racer_main, &r) == 0);
            sleep_seconds(rng_unit(&rng) * 0.004);
            for (;;) {
                st = is_scene ? kps_scene_free(s) : kps_design_free(d);
                if (st != KPS_ERROR_BUSY) break;
                free_busy++;
                sched_yield();
            }
            CHECKF(st == KPS_OK, "round %d: freeing the %s under use returned %s", round, is_scene ? "scene" : "design",
                   kps_status_name(st));
            atomic_store(&freed, 1);
            pthread_join(t, NULL);
            if (is_scene) CHECK_OK(kps_design_free(d));
            ok += r.ok;
            busy += r.busy;
            invalid += r.invalid;
            bad += r.bad;
            late_ok += r.after_free_ok;
            CHECKF(r.bad == 0, "round %d: a call racing with the free returned %s", round, kps_status_name(r.bad_status));
            CHECKF(r.after_free_ok == 0, "round %d: %ld calls that started after the free returned KPS_OK", round,
                   r.after_free_ok);
        }
        free(path);
        printf("    120 free races: worker calls %ld KPS_OK, %ld KPS_ERROR_BUSY, %ld KPS_ERROR_INVALID_HANDLE, %ld other; "
               "free returned BUSY %ld times\n",
               ok, busy, invalid, bad, free_busy);
        CHECK(invalid > 0);
    }
}

/* ------------------------------------------------------------------------------------------ */
/* 4. Per-thread error messages under concurrency                                              */
/* ------------------------------------------------------------------------------------------ */

struct msg_job {
    int id;
    long mismatches;
};
static void *msg_main(void *arg) {
    struct msg_job *j = (struct msg_job *)arg;
    int k;
    char expect[64], buf[512];
    for (k = 0; k < 2000; k++) {
        size_t n;
        uintptr_t fake = ((uintptr_t)(j->id + 1) << 8) | 0x3; /* never a handle (low bits) */
        kps_design_parameter_count((const KpsDesign *)fake, &n);
        snprintf(expect, sizeof expect, "%#lx", (unsigned long)fake);
        kps_last_error_message(buf, sizeof buf);
        if (!strstr(buf, expect)) j->mismatches++;
    }
    return NULL;
}

static void test_messages(void) {
    struct msg_job jobs[NT];
    pthread_t t[NT];
    int k;
    g_context = "per-thread messages";
    for (k = 0; k < NT; k++) {
        jobs[k].id = k;
        jobs[k].mismatches = 0;
        CHECK(pthread_create(&t[k], NULL, msg_main, &jobs[k]) == 0);
    }
    for (k = 0; k < NT; k++) {
        pthread_join(t[k], NULL);
        CHECKF(jobs[k].mismatches == 0, "thread %d read another thread's error message %ld times", k, jobs[k].mismatches);
    }
}

int main(int argc, char **argv) {
    KpsScene *s;
    KpsSolveReport rep;
    double *ref = NULL, t0 = now_seconds(), t;
    size_t V = 0;
    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root>\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    init_strict();
    printf("kps %s: concurrency tests\n", kps_version_string());

    g_context = "serial reference";
    t = now_seconds();
    s = new_scene("disk-cross.json");
    if (s) {
        CHECK_OK(kps_scene_solve(s, NULL, &rep));
        ref = positions_quiet(s, &V);
        print_report("serial disk-cross solve", &rep);
        CHECK_OK(kps_scene_free(s));
    }
    printf("  serial reference (%.2f s)\n", now_seconds() - t);
    if (ref) {
        t = now_seconds();
        test_parallel(ref, V, &rep);
        printf("  parallel scenes %s (%.2f s)\n", g_failures ? "FAILED" : "ok", now_seconds() - t);
    }
    t = now_seconds();
    test_shared();
    printf("  one scene, two threads %s (%.2f s)\n", g_failures ? "FAILED" : "ok", now_seconds() - t);
    t = now_seconds();
    test_free_while_in_use();
    printf("  free while in use %s (%.2f s)\n", g_failures ? "FAILED" : "ok", now_seconds() - t);
    t = now_seconds();
    test_messages();
    printf("  per-thread messages %s (%.2f s)\n", g_failures ? "FAILED" : "ok", now_seconds() - t);
    free(ref);
    printf("%ld checks, %ld failures, %ld findings (%.2f s)\n", g_checks, g_failures, g_findings, now_seconds() - t0);
    return g_failures == 0 ? 0 : 1;
}
