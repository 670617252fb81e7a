/*
 * Fork supervisor of the fuzzers: a child process runs cases first, first+1, ... and reports every
 * case and phase over a pipe; the parent enforces a per-phase time limit (a case that exceeds it is
 * a HANG: the child is killed, the case is saved for reproduction, and a new child continues with
 * the next case), detects crashes (the child dies inside a case: CRASH, same handling) and failures
 * at exit (e.g. LeakSanitizer), and merges the children's counters into one summary.
 *
 * KPS_FUZZ_INPROCESS=1 runs the cases in this process instead (for valgrind, and to reproduce one
 * case with KPS_FUZZ_CASE=<i>).
 *
 * Needs common.h first.
 */
#ifndef KPS_RELIABILITY_SUPERVISE_H
#define KPS_RELIABILITY_SUPERVISE_H

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>

#define SUP_NCOUNT 40
#define SUP_NPHASE 6

enum { SUP_START = 1, SUP_PHASE = 2, SUP_END = 3, SUP_DONE = 4 };

struct sup_record {
    int32_t kind;
    int32_t phase;
    int64_t case_i;
    double t;
    /* SUP_DONE only: */
    int64_t checks, failures, findings;
    int64_t counters[SUP_NCOUNT];
    double slowest[SUP_NPHASE];
    int64_t slowest_case[SUP_NPHASE];
};

/* Child-side state. */
static int sup_fd = -1;
static long sup_case = 0;
static int sup_in_case = 0;
static int sup_cur_phase = 0;
static double sup_phase_t0 = 0.0;
static double sup_slowest[SUP_NPHASE];
static long sup_slowest_case[SUP_NPHASE];
static int64_t sup_counters[SUP_NCOUNT];

static REL_UNUSED void sup_write(const struct sup_record *r) {
    if (sup_fd >= 0) {
        const char *p = (const char *)r;
        size_t left = sizeof *r;
        while (left > 0) {
            ssize_t w = write(sup_fd, p, left);
            if (w < 0 && errno == EINTR) continue;
            if (w <= 0) return;
            p += w;
            left -= (size_t)w;
        }
    }
}

static REL_UNUSED void sup_close_phase(void) {
    double t = now_seconds() - sup_phase_t0;
    if (sup_in_case && t > sup_slowest[sup_cur_phase]) {
        sup_slowest[sup_cur_phase] = t;
        sup_slowest_case[sup_cur_phase] = sup_case;
    }
}

static REL_UNUSED void sup_case_begin(long i) {
    struct sup_record r;
    memset(&r, 0, sizeof r);
    sup_case = i;
    sup_in_case = 1;
    sup_cur_phase = 0;
    sup_phase_t0 = now_seconds();
    r.kind = SUP_START;
    r.case_i = i;
    sup_write(&r);
}

static REL_UNUSED void sup_phase(int phase) {
    struct sup_record r;
    sup_close_phase();
    memset(&r, 0, sizeof r);
    sup_cur_phase = phase;
    sup_phase_t0 = now_seconds();
    r.kind = SUP_PHASE;
    r.phase = phase;
    r.case_i = sup_case;
    sup_write(&r);
}

static REL_UNUSED void sup_fill_done(struct sup_record *r) {
    memset(r, 0, sizeof *r);
    r->kind = SUP_DONE;
    r->checks = g_checks;
    r->failures = g_failures;
    r->findings = g_findings;
    memcpy(r->counters, sup_counters, sizeof sup_counters);
    memcpy(r->slowest, sup_slowest, sizeof sup_slowest);
    {
        int k;
        for (k = 0; k < SUP_NPHASE; k++) r->slowest_case[k] = sup_slowest_case[k];
    }
}

/* The END record carries the child's cumulative counters, so a child killed later still counts. */
static REL_UNUSED void sup_case_end(void) {
    struct sup_record r;
    sup_close_phase();
    sup_fill_done(&r);
    r.kind = SUP_END;
    r.case_i = sup_case;
    sup_write(&r);
    sup_in_case = 0;
}

/* What a fuzzer provides. */
struct sup_spec {
    const char *name;
    const char *const *counter_names; /* SUP_NCOUNT entries, NULL = unused */
    const char *const *phase_names;   /* SUP_NPHASE entries */
    double phase_limit[SUP_NPHASE];   /* hang limits, seconds */
    /* Run cases first, first+1, ... until `deadline` (CLOCK_MONOTONIC seconds) or `last`
       (exclusive; LONG_MAX: none); calls sup_case_begin / sup_phase / sup_case_end. */
    void (*run)(long first, long last, double deadline);
    /* Describe (and save, if `dir` is non-NULL) the input of case i for a report. */
    void (*describe)(long i, const char *dir, char *out, size_t cap);
};

struct sup_result {
    long cases, hangs, crashes, exit_failures, children;
    int64_t checks, failures, findings;
    int64_t counters[SUP_NCOUNT];
    double slowest[SUP_NPHASE];
    long slowest_case[SUP_NPHASE];
};

static REL_UNUSED void sup_merge(struct sup_result *res, const struct sup_record *d) {
    int k;
    res->checks += d->checks;
    res->failures += d->failures;
    res->findings += d->findings;
    for (k = 0; k < SUP_NCOUNT; k++) res->counters[k] += d->counters[k];
    for (k = 0; k < SUP_NPHASE; k++)
        if (d->slowest[k] > res->slowest[k]) {
            res->slowest[k] = d->slowest[k];
            res->slowest_case[k] = (long)d->slowest_case[k];
        }
}

static REL_UNUSED void sup_print_summary(const struct sup_spec *spec, const struct sup_result *res, double seconds,
                                         const char *dir) {
    int k;
    printf("%s: %ld cases in %.1f s (%ld child processes)\n", spec->name, res->cases, seconds, res->children);
    for (k = 0; k < SUP_NCOUNT; k++)
        if (spec->counter_names[k] && spec->counter_names[k][0])
            printf("  %-40s %lld\n", spec->counter_names[k], (long long)res->counters[k]);
    for (k = 0; k < SUP_NPHASE; k++) {
        char desc[1024];
        if (!spec->phase_names[k] || !spec->phase_names[k][0] || res->slowest[k] <= 0.0) continue;
        desc[0] = '\0';
        spec->describe(res->slowest_case[k], NULL, desc, sizeof desc);
        printf("  slowest %-12s %.3f s: case %ld (%s)\n", spec->phase_names[k], res->slowest[k], res->slowest_case[k],
               desc);
    }
    (void)dir;
    printf("%s: %lld checks, %lld failures, %ld hangs, %ld crashes, %ld exit failures, %lld findings\n", spec->name,
           (long long)res->checks, (long long)res->failures, res->hangs, res->crashes, res->exit_failures,
           (long long)res->findings);
    fflush(stdout);
}

/* Run the fuzzer. Returns the process exit status (0 when everything passed). */
static REL_UNUSED int sup_main(const struct sup_spec *spec, long first, long last, double budget, const char *dir) {
    struct sup_result res;
    double t0 = now_seconds(), deadline = t0 + budget;
    long next = first;
    int inprocess = getenv("KPS_FUZZ_INPROCESS") && strcmp(getenv("KPS_FUZZ_INPROCESS"), "0") != 0;
    memset(&res, 0, sizeof res);

    if (inprocess) {
        struct sup_record d;
        spec->run(first, last, deadline);
        sup_fill_done(&d);
        sup_merge(&res, &d);
        res.cases = (long)d.counters[0];
        res.children = 0;
        sup_print_summary(spec, &res, now_seconds() - t0, dir);
        return res.failures == 0 ? 0 : 1;
    }

    signal(SIGPIPE, SIG_IGN);
    for (;;) {
        int fds[2];
        pid_t pid;
        long cur = 0;
        int in_case = 0, cur_phase = 0, done = 0, status = 0;
        double phase_t0 = now_seconds();
        struct sup_record d;
        int have_snap = 0;
        if (next >= last) break;
        if (now_seconds() >= deadline && res.children > 0 && next >= 0) break;
        if (pipe(fds) != 0) {
            perror("pipe");
            return 2;
        }
        fflush(stdout);
        fflush(stderr);
        pid = fork();
        if (pid < 0) {
            perror("fork");
            return 2;
        }
        if (pid == 0) {
            struct sup_record r;
            close(fds[0]);
            sup_fd = fds[1];
            g_checks = g_failures = g_findings = 0;
            spec->run(next, last, deadline);
            sup_fill_done(&r);
            sup_write(&r);
            close(sup_fd);
            fflush(stdout);
            fflush(stderr);
            exit(0); /* exit (not _exit): LeakSanitizer runs at exit */
        }
        res.children++;
        close(fds[1]);
        memset(&d, 0, sizeof d);
        for (;;) {
            struct pollfd p;
            struct sup_record r;
            double limit = spec->phase_limit[cur_phase], waited = now_seconds() - phase_t0;
            int timeout_ms, pr;
            if (in_case && waited > limit) {
                char desc[1024];
                kill(pid, SIGKILL);
                res.hangs++;
                desc[0] = '\0';
                spec->describe(cur, dir, desc, sizeof desc);
                fprintf(stderr,
                        "%s: HANG: case %ld exceeded the %.1f s limit of phase %s (killed after %.1f s): %s\n"
                        "    reproduce: KPS_FUZZ_CASE=%ld KPS_FUZZ_INPROCESS=1 <fuzzer> <root> <dir>\n",
                        spec->name, cur, limit, spec->phase_names[cur_phase], waited, desc, cur);
                fflush(stderr);
                next = cur + 1;
                break;
            }
            timeout_ms = in_case ? (int)((limit - waited) * 1000.0) + 10 : 1000;
            p.fd = fds[0];
            p.events = POLLIN;
            pr = poll(&p, 1, timeout_ms);
            if (pr < 0 && errno == EINTR) continue;
            if (pr == 0) continue;
            {
                size_t got = 0;
                ssize_t n = 0;
                while (got < sizeof r) {
                    n = read(fds[0], (char *)&r + got, sizeof r - got);
                    if (n < 0 && errno == EINTR) continue;
                    if (n <= 0) break;
                    got += (size_t)n;
                }
                if (got < sizeof r) { /* EOF: the child exited or died */
                    break;
                }
            }
            if (r.kind == SUP_START) {
                cur = (long)r.case_i;
                in_case = 1;
                cur_phase = 0;
                phase_t0 = now_seconds();
            } else if (r.kind == SUP_PHASE) {
                cur_phase = r.phase;
                phase_t0 = now_seconds();
            } else if (r.kind == SUP_END) {
                d = r;
                have_snap = 1;
                res.cases++;
                next = cur + 1;
                in_case = 0;
                cur_phase = 0;
            } else if (r.kind == SUP_DONE) {
                d = r;
                have_snap = 1;
                done = 1;
            }
        }
        close(fds[0]);
        while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
        }
        if (have_snap) sup_merge(&res, &d);
        if (in_case && !done && !(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)) {
            char desc[1024];
            res.crashes++;
            desc[0] = '\0';
            spec->describe(cur, dir, desc, sizeof desc);
            fprintf(stderr,
                    "%s: CRASH: the child died in case %ld, phase %s (%s %d): %s\n"
                    "    reproduce: KPS_FUZZ_CASE=%ld KPS_FUZZ_INPROCESS=1 <fuzzer> <root> <dir>\n",
                    spec->name, cur, spec->phase_names[cur_phase], WIFSIGNALED(status) ? "signal" : "exit status",
                    WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status), desc, cur);
            fflush(stderr);
            next = cur + 1;
        } else if (done && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
            res.exit_failures++;
            fprintf(stderr,
                    "%s: the child process ran cases up to %ld and then failed at exit (%s %d): see the sanitizer "
                    "report above (LeakSanitizer runs at exit)\n",
                    spec->name, next - 1, WIFSIGNALED(status) ? "signal" : "exit status",
                    WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status));
            fflush(stderr);
        } else if (!done && !in_case && !(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)) {
            res.crashes++;
            fprintf(stderr, "%s: CRASH: the child died between cases (after case %ld; %s %d)\n", spec->name, next - 1,
                    WIFSIGNALED(status) ? "signal" : "exit status",
                    WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status));
            fflush(stderr);
        }
        if (done) break; /* the child ran until the deadline or `last` */
        if (res.hangs + res.crashes > 5000) {
            fprintf(stderr, "%s: more than 5000 hangs and crashes, stopping\n", spec->name);
            break;
        }
    }
    sup_print_summary(spec, &res, now_seconds() - t0, dir);
    if (res.hangs > 0 && !g_strict)
        printf("%s: KPS_STRICT=0: the %ld hangs are reported as findings, not failures\n", spec->name, res.hangs);
    return res.failures == 0 && (res.hangs == 0 || !g_strict) && res.crashes == 0 && res.exit_failures == 0 ? 0 : 1;
}

#endif /* KPS_RELIABILITY_SUPERVISE_H */
