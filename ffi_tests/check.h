/*
 * Shared check machinery of the C harnesses (include once per program, after kps.h).
 *
 * CHECK(cond), CHECK_STATUS(expr, want), CHECK_OK(expr), CHECK_MSG(fragment) count checks and
 * print each failure with the file, line, the current context string and the library's last
 * error message. A program ends with check_summary(), which prints "N checks, F failures" and
 * returns the exit status (0 only without failures).
 */
#ifndef KPS_FFI_TESTS_CHECK_H
#define KPS_FFI_TESTS_CHECK_H

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util.h"

/* Helpers a program may leave unused (-Wall -Werror builds). */
#if defined(__GNUC__)
#define KPS_CHECK_MAYBE_UNUSED __attribute__((unused))
#else
#define KPS_CHECK_MAYBE_UNUSED
#endif

static int g_checks = 0;
static int g_failures = 0;
static KpsStatus g_status = KPS_OK; /* status of the most recent call made through a macro */
static const char *g_context = "";  /* what is being tested */

static const char *last_message(void) {
    static char buf[4096];
    kps_last_error_message(buf, sizeof buf);
    return buf;
}

static void report_failure(const char *file, int line, const char *what) {
    g_failures++;
    fprintf(stderr, "%s:%d: FAILED [%s]: %s\n    status of the last checked call: %s (%d)\n"
            "    kps_last_error_message: %s\n", file, line, g_context, what,
            kps_status_name((int32_t)g_status), (int)g_status, last_message());
}

static int check_impl(int ok, const char *expr, const char *file, int line) {
    g_checks++;
    if (!ok) report_failure(file, line, expr);
    return ok;
}

static int check_status_impl(KpsStatus got, KpsStatus want, const char *expr, const char *file,
                             int line) {
    char what[1024];
    g_checks++;
    g_status = got;
    if (got == want) return 1;
    snprintf(what, sizeof what, "%s returned %s (%d), expected %s (%d)", expr,
             kps_status_name((int32_t)got), (int)got, kps_status_name((int32_t)want), (int)want);
    report_failure(file, line, what);
    return 0;
}

/* The last error message contains `fragment` (ASCII case-insensitive). */
KPS_CHECK_MAYBE_UNUSED static int check_msg_impl(const char *fragment, const char *file, int line) {
    char what[1024];
    const char *msg = last_message();
    size_t n = strlen(fragment), i, j;
    g_checks++;
    for (i = 0; msg[i]; i++) {
        for (j = 0; j < n && msg[i + j]; j++)
            if (tolower((unsigned char)msg[i + j]) != tolower((unsigned char)fragment[j])) break;
        if (j == n) return 1;
    }
    snprintf(what, sizeof what, "last error message does not contain \"%s\"", fragment);
    report_failure(file, line, what);
    return 0;
}

#define CHECK(cond) check_impl((cond) ? 1 : 0, #cond, __FILE__, __LINE__)
#define CHECK_STATUS(expr, want) check_status_impl((expr), (want), #expr, __FILE__, __LINE__)
#define CHECK_OK(expr) CHECK_STATUS(expr, KPS_OK)
#define CHECK_MSG(fragment) check_msg_impl((fragment), __FILE__, __LINE__)

/* Repository root (argv[1] of the harness). */
static const char *g_root = ".";

/* The file <g_root>/<rel>, NUL-terminated (exits on an I/O error: the harness cannot run). */
KPS_CHECK_MAYBE_UNUSED static char *read_repo_text(const char *rel) {
    char path[4096];
    char *buf;
    snprintf(path, sizeof path, "%s/%s", g_root, rel);
    buf = read_file(path, NULL);
    if (!buf) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(2);
    }
    return buf;
}

/* designs/<name>.json loaded, with the empty list `"<field>": []` replaced by `value` (JSON
   text) when `value` is non-NULL. NULL (and a failed check) on error. */
KPS_CHECK_MAYBE_UNUSED static KpsDesign *design_with_field(const char *name, const char *field, const char *value) {
    char rel[256], key[128], *text, *out;
    KpsDesign *d = NULL;
    snprintf(rel, sizeof rel, "designs/%s.json", name);
    snprintf(key, sizeof key, "\"%s\": []", field);
    text = read_repo_text(rel);
    out = text;
    if (value) {
        char *at = strstr(text, key);
        size_t head;
        if (!CHECK(at != NULL)) {
            free(text);
            return NULL;
        }
        head = (size_t)(at - text);
        out = (char *)xmalloc(strlen(text) + strlen(value) + strlen(field) + 8);
        memcpy(out, text, head);
        sprintf(out + head, "\"%s\": %s%s", field, value, at + strlen(key));
        free(text);
    }
    if (!CHECK_OK(kps_design_from_json(out, strlen(out), &d))) d = NULL;
    free(out);
    return d;
}

KPS_CHECK_MAYBE_UNUSED static int check_summary(void) {
    printf("%d checks, %d failures\n", g_checks, g_failures);
    return g_failures ? 1 : 0;
}

#endif
