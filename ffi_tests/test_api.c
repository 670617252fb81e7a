/*
 * C-ABI test harness for kps (libkps.so, include/kps.h).
 *
 * Usage: test_api <repo-root>
 *
 * Exercises the public C API only: version and status names, the thread's last error message,
 * loading every bundled design (designs/<name>.json) from a file and from memory, JSON round trips,
 * design validation errors (status + message naming the problem), handle hygiene (NULL, double
 * free, foreign, freed and garbage handles, NULL out-parameters, out-parameters untouched on
 * failure), design parameters, and scene geometry queries for every bundled design.
 *
 * Build (C11):
 *   gcc -std=c11 -Wall -Wextra -Werror -I include ffi_tests/test_api.c -L target/release -lkps \
 *       -Wl,-rpath,$PWD/target/release -o build/test_api
 * It also compiles as C++17 (g++ -x c++ -std=c++17 ...).
 *
 * Note: libkps.so has the soname libkps.so.0, so the executable records NEEDED libkps.so.0; the
 * rpath directory must contain a file (or symlink) of that name. tests/ffi_harness.rs takes care of it.
 *
 * Exit status: 0 when every check passed, 1 otherwise (2 on a usage error).
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include "kps.h"

#include <dirent.h>
#include <pthread.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"

/* Sentinels for "out-parameter untouched on failure". */
#define SENTINEL_SIZE (SIZE_MAX / 255u * 0x5Au) /* every byte 0x5A, as memset(.., 0x5A, ..) */
#define SENTINEL_U32 ((uint32_t)0xA5A5A5A5u)
#define SENTINEL_DESIGN ((KpsDesign *)(uintptr_t)0xDEAD0000u)
#define SENTINEL_SCENE ((KpsScene *)(uintptr_t)0xBEEF0000u)
static const double SENTINEL_DOUBLE = -7.0e300;

/* ------------------------------------------------------------------------------------------ */
/* Small utilities                                                                            */
/* ------------------------------------------------------------------------------------------ */

static int cmp_str(const void *a, const void *b) {
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

/* ------------------------------------------------------------------------------------------ */
/* A minimal JSON reader (enough to cross-check the library against the design text)          */
/* ------------------------------------------------------------------------------------------ */

static const char *js_ws(const char *p) {
    while (p && (*p == ' ' || *p == '\n' || *p == '\r' || *p == '\t')) p++;
    return p;
}

static const char *js_skip_string(const char *p) {
    if (!p || *p != '"') return NULL;
    p++;
    while (*p && *p != '"') {
        if (*p == '\\' && p[1]) p++;
        p++;
    }
    return *p == '"' ? p + 1 : NULL;
}

/* Skip one value; returns the position after it, or NULL on malformed input. */
static const char *js_skip(const char *p) {
    p = js_ws(p);
    if (!p || !*p) return NULL;
    if (*p == '"') return js_skip_string(p);
    if (*p == '{' || *p == '[') {
        char close = *p == '{' ? '}' : ']';
        p = js_ws(p + 1);
        if (*p == close) return p + 1;
        for (;;) {
            if (close == '}') {
                p = js_ws(js_skip_string(js_ws(p)));
                if (!p || *p != ':') return NULL;
                p++;
            }
            p = js_ws(js_skip(p));
            if (!p) return NULL;
            if (*p == ',') {
                p++;
                continue;
            }
            if (*p == close) return p + 1;
            return NULL;
        }
    }
    while (*p && *p != ',' && *p != ']' && *p != '}' && *p != ' ' && *p != '\n' && *p != '\r' && *p != '\t') p++;
    return p;
}

/* The value of `key` in the object at p, or NULL. */
static const char *js_get(const char *p, const char *key) {
    size_t kl = strlen(key);
    p = js_ws(p);
    if (!p || *p != '{') return NULL;
    p = js_ws(p + 1);
    while (p && *p == '"') {
        const char *k = p + 1;
        const char *e = js_skip_string(p);
        int match;
        if (!e) return NULL;
        match = (size_t)(e - 1 - k) == kl && strncmp(k, key, kl) == 0;
        p = js_ws(e);
        if (*p != ':') return NULL;
        p = js_ws(p + 1);
        if (match) return p;
        p = js_ws(js_skip(p));
        if (!p || *p != ',') return NULL;
        p = js_ws(p + 1);
    }
    return NULL;
}

static int js_is_array(const char *p) {
    p = js_ws(p);
    return p && *p == '[';
}

static int js_is_literal(const char *p, const char *lit) {
    p = js_ws(p);
    return p && strncmp(p, lit, strlen(lit)) == 0;
}

/* Element i of the array at p, or NULL. */
static const char *js_at(const char *p, size_t i) {
    size_t k = 0;
    p = js_ws(p);
    if (!p || *p != '[') return NULL;
    p = js_ws(p + 1);
    if (*p == ']') return NULL;
    for (;;) {
        const char *e;
        if (k == i) return p;
        e = js_ws(js_skip(p));
        if (!e || *e != ',') return NULL;
        p = js_ws(e + 1);
        k++;
    }
}

/* Length of the array at p ((size_t)-1 if p is not an array). */
static size_t js_len(const char *p) {
    size_t k = 0;
    p = js_ws(p);
    if (!p || *p != '[') return (size_t)-1;
    p = js_ws(p + 1);
    if (*p == ']') return 0;
    for (;;) {
        k++;
        p = js_ws(js_skip(p));
        if (!p || *p != ',') return k;
        p = js_ws(p + 1);
    }
}

static double js_num(const char *p) {
    p = js_ws(p);
    return p ? strtod(p, NULL) : NAN;
}

/* ------------------------------------------------------------------------------------------ */
/* API helpers                                                                                */
/* ------------------------------------------------------------------------------------------ */

/* to_json into a fresh malloc'd string (NULL on failure); exercises the snprintf protocol. */
static char *design_json(const KpsDesign *d) {
    size_t len = SENTINEL_SIZE, len2 = SENTINEL_SIZE, len3 = SENTINEL_SIZE;
    char *buf;
    if (!CHECK_OK(kps_design_to_json(d, NULL, 0, &len))) return NULL;
    if (!CHECK(len != SENTINEL_SIZE && len > 2)) return NULL;
    buf = (char *)xmalloc(len + 8);
    memset(buf, 'X', len + 8);
    /* short buffer: BUFFER_TOO_SMALL, needed length still reported */
    CHECK_STATUS(kps_design_to_json(d, buf, len - 1, &len2), KPS_ERROR_BUFFER_TOO_SMALL);
    CHECK(len2 == len);
    len2 = SENTINEL_SIZE;
    CHECK_STATUS(kps_design_to_json(d, buf, 1, &len2), KPS_ERROR_BUFFER_TOO_SMALL);
    CHECK(len2 == len);
    /* exact buffer */
    memset(buf, 'X', len + 8);
    if (!CHECK_OK(kps_design_to_json(d, buf, len, &len3))) {
        free(buf);
        return NULL;
    }
    CHECK(len3 == len);
    CHECK(buf[len - 1] == '\0');
    CHECK(strlen(buf) + 1 == len);
    CHECK(buf[len] == 'X'); /* nothing written beyond the needed size */
    /* a larger buffer gives the same text; len may be NULL when a buffer is given */
    {
        char *big = (char *)xmalloc(len + 100);
        CHECK_OK(kps_design_to_json(d, big, len + 100, NULL));
        CHECK(strcmp(big, buf) == 0);
        free(big);
    }
    return buf;
}

static double *design_params(const KpsDesign *d, size_t *n_out) {
    size_t n = SENTINEL_SIZE;
    double *p;
    if (!CHECK_OK(kps_design_parameter_count(d, &n))) return NULL;
    if (!CHECK(n != SENTINEL_SIZE)) return NULL;
    p = (double *)xmalloc(n * sizeof(double));
    if (!CHECK_OK(kps_design_get_parameters(d, p, n))) {
        free(p);
        return NULL;
    }
    *n_out = n;
    return p;
}

static KpsDesign *load_mem(const char *json) {
    KpsDesign *d = NULL;
    if (!CHECK_OK(kps_design_from_json(json, strlen(json), &d))) return NULL;
    CHECK(d != NULL);
    return d;
}

/* Parse `json` expecting failure with `status`, and a message containing each fragment. */
static void expect_design_error(const char *what, const char *json, size_t len, KpsStatus status,
                                const char *frag1, const char *frag2) {
    KpsDesign *d = SENTINEL_DESIGN;
    const char *saved = g_context;
    g_context = what;
    CHECK_STATUS(kps_design_from_json(json, len, &d), status);
    CHECK(d == SENTINEL_DESIGN); /* out-parameter untouched */
    if (frag1) CHECK_MSG(frag1);
    if (frag2) CHECK_MSG(frag2);
    if (d != SENTINEL_DESIGN && d != NULL) kps_design_free(d);
    g_context = saved;
}

/* ------------------------------------------------------------------------------------------ */
/* Version, status names, last error message                                                  */
/* ------------------------------------------------------------------------------------------ */

static void test_version(void) {
    char expect[64];
    g_context = "version";
    CHECK(kps_version() == (uint32_t)(KPS_VERSION_MAJOR * 10000 + KPS_VERSION_MINOR * 100 + KPS_VERSION_PATCH));
    snprintf(expect, sizeof expect, "%d.%d.%d", KPS_VERSION_MAJOR, KPS_VERSION_MINOR, KPS_VERSION_PATCH);
    CHECK(kps_version_string() != NULL);
    CHECK(strcmp(kps_version_string(), expect) == 0);
    CHECK(kps_version_string() == kps_version_string()); /* static */
}

static void test_status_names(void) {
    static const char *const names[13] = {
        "KPS_OK",
        "KPS_ERROR_NULL_ARGUMENT",
        "KPS_ERROR_INVALID_HANDLE",
        "KPS_ERROR_INVALID_ARGUMENT",
        "KPS_ERROR_PARSE",
        "KPS_ERROR_INVALID_DESIGN",
        "KPS_ERROR_IO",
        "KPS_ERROR_BUFFER_TOO_SMALL",
        "KPS_ERROR_NOT_CONVERGED",
        "KPS_ERROR_NUMERICAL",
        "KPS_ERROR_CANCELLED",
        "KPS_ERROR_BUSY",
        "KPS_ERROR_PANIC",
    };
    static const KpsStatus values[13] = {
        KPS_OK,
        KPS_ERROR_NULL_ARGUMENT,
        KPS_ERROR_INVALID_HANDLE,
        KPS_ERROR_INVALID_ARGUMENT,
        KPS_ERROR_PARSE,
        KPS_ERROR_INVALID_DESIGN,
        KPS_ERROR_IO,
        KPS_ERROR_BUFFER_TOO_SMALL,
        KPS_ERROR_NOT_CONVERGED,
        KPS_ERROR_NUMERICAL,
        KPS_ERROR_CANCELLED,
        KPS_ERROR_BUSY,
        KPS_ERROR_PANIC,
    };
    static const int32_t unknown[] = {-1, 13, 14, 100, 1000, -1000, INT32_MIN, INT32_MAX};
    size_t i;
    g_context = "status names";
    for (i = 0; i < 13; i++) {
        const char *s = kps_status_name((int32_t)values[i]);
        CHECK((int)values[i] == (int)i);
        CHECK(s != NULL);
        if (s && !CHECK(strcmp(s, names[i]) == 0)) fprintf(stderr, "    status %d: got \"%s\"\n", (int)i, s);
        CHECK(kps_status_name((int32_t)values[i]) == s); /* static string */
    }
    for (i = 0; i < sizeof unknown / sizeof unknown[0]; i++) {
        const char *s = kps_status_name(unknown[i]);
        CHECK(s != NULL);
        if (s && !CHECK(strcmp(s, "KPS_UNKNOWN_STATUS") == 0))
            fprintf(stderr, "    status %ld: got \"%s\"\n", (long)unknown[i], s);
    }
}

static void test_last_error(void) {
    static const char bad[] = "{ not json";
    KpsDesign *d = SENTINEL_DESIGN;
    size_t need, got, n;
    char *full;
    char small[6];
    char one[1];
    g_context = "last error message";
    CHECK_STATUS(kps_design_from_json(bad, strlen(bad), &d), KPS_ERROR_PARSE);
    CHECK(d == SENTINEL_DESIGN);
    need = kps_last_error_message(NULL, 0);
    CHECK(need > 1);
    full = (char *)xmalloc(need + 10);
    memset(full, 'X', need + 10);
    got = kps_last_error_message(full, need);
    CHECK(got == need);
    CHECK(strlen(full) + 1 == need);
    CHECK(full[need] == 'X');
    /* exactly-full buffer, larger buffer */
    {
        char *big = (char *)xmalloc(need + 50);
        CHECK(kps_last_error_message(big, need + 50) == need);
        CHECK(strcmp(big, full) == 0);
        free(big);
    }
    /* truncation: NUL-terminated, prefix of the full message, return value still the full size */
    memset(small, 'X', sizeof small);
    got = kps_last_error_message(small, sizeof small);
    CHECK(got == need);
    n = strlen(small);
    CHECK(n == sizeof small - 1 || n == need - 1);
    CHECK(strncmp(small, full, n) == 0);
    /* buffer one byte short of the message */
    {
        char *shorter = (char *)xmalloc(need);
        memset(shorter, 'X', need);
        CHECK(kps_last_error_message(shorter, need - 1) == need);
        CHECK(shorter[need - 2] == '\0');
        CHECK(strlen(shorter) == need - 2);
        CHECK(strncmp(shorter, full, need - 2) == 0);
        free(shorter);
    }
    one[0] = 'X';
    CHECK(kps_last_error_message(one, 1) == need);
    CHECK(one[0] == '\0');
    /* cap == 0 with a non-NULL buffer writes nothing */
    one[0] = 'Y';
    CHECK(kps_last_error_message(one, 0) == need);
    CHECK(one[0] == 'Y');
    /* a successful call does not clear the message */
    CHECK(strcmp(kps_version_string(), "") != 0);
    {
        static const char ok_json[] =
            "{\"kps\":1,\"control_points\":[[0,0],[10,0]],\"widths\":{\"normal\":0.2,\"binormal\":0.4},"
            "\"rods\":[{\"points\":[0,1]}],\"rod_material\":{\"young\":3310,\"poisson\":0.36},"
            "\"resolution\":{\"rod_edge\":1.0}}";
        KpsDesign *ok = NULL;
        if (CHECK_OK(kps_design_from_json(ok_json, strlen(ok_json), &ok))) {
            char *after = (char *)xmalloc(need + 10);
            CHECK(kps_last_error_message(after, need + 10) == need);
            CHECK(strcmp(after, full) == 0);
            free(after);
            CHECK_OK(kps_design_free(ok));
        }
    }
    /* a new failure replaces the message */
    CHECK_STATUS(kps_design_from_file("/nonexistent/dir/kps-test.json", &d), KPS_ERROR_IO);
    CHECK(d == SENTINEL_DESIGN);
    CHECK_MSG("/nonexistent/dir/kps-test.json");
    CHECK(strcmp(last_message(), full) != 0);
    free(full);
}

/* ------------------------------------------------------------------------------------------ */
/* Design validation errors                                                                   */
/* ------------------------------------------------------------------------------------------ */

/* A valid fabric design: a closed square loop of 4 control points. %s slots allow variations. */
#define SQUARE_POINTS "[[0,0],[100,0],[100,100],[0,100]]"
#define COMMON_TAIL                                                                                              \
    "\"rod_material\":{\"young\":3310.0,\"poisson\":0.36},"                                                      \
    "\"membrane\":{\"stretch\":1.3,\"thickness\":0.5,\"material\":{\"model\":\"stvk\",\"young\":0.0472,"         \
    "\"poisson\":0.3},\"bending\":1.0,\"holes\":[]},"                                                            \
    "\"resolution\":{\"rod_edge\":4.0,\"membrane_edge\":8.0}}"
#define ROD_ONLY_TAIL                                                                                            \
    "\"rod_material\":{\"young\":3310.0,\"poisson\":0.36},"                                                      \
    "\"resolution\":{\"rod_edge\":4.0}}"
#define WIDTHS "\"widths\":{\"normal\":0.2,\"binormal\":0.4},\"width_bounds\":[0.1,3.0],"

static void test_design_errors(void) {
    /* sanity: the templates are valid as written */
    {
        static const char valid[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                    "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL;
        static const char valid_rods[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                         "\"rods\":[{\"points\":[0,1]},{\"points\":[2,3]}]," ROD_ONLY_TAIL;
        KpsDesign *d;
        g_context = "error templates";
        d = load_mem(valid);
        if (d) CHECK_OK(kps_design_free(d));
        d = load_mem(valid_rods);
        if (d) CHECK_OK(kps_design_free(d));
    }
    {
        static const char j[] = "{\n  \"kps\": 1,\n  \"name\": ,\n  \"rods\": []\n}";
        expect_design_error("syntax error", j, strlen(j), KPS_ERROR_PARSE, "line", "3");
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                "\"rodz\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL;
        expect_design_error("unknown key", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "rodz", NULL);
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true,\"ghots\":false}]," COMMON_TAIL;
        expect_design_error("unknown nested key", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "rods[0].ghots", NULL);
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":\"yes\"}]," COMMON_TAIL;
        expect_design_error("wrong type (closed)", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "rods[0].closed",
                            "boolean");
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":\"square\"," WIDTHS
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL;
        expect_design_error("wrong type (control_points)", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "control_points",
                            "array");
    }
    {
        static const char j[] = "{\"kps\":1," WIDTHS "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL;
        expect_design_error("missing field", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "control_points", "missing");
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                "\"rods\":[{\"points\":[0,1,2,7],\"closed\":true}]," COMMON_TAIL;
        expect_design_error("control point index out of range", j, strlen(j), KPS_ERROR_INVALID_DESIGN,
                            "rods[0].points", "7");
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":[[0,0],[10,0]]," WIDTHS
                                "\"rods\":[{\"points\":[0]},{\"points\":[0,1]}]," ROD_ONLY_TAIL;
        expect_design_error("rod with one point", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "rods[0].points", "2");
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS ","
                                "\"widths\":{\"normal\":-0.2,\"binormal\":0.4},\"width_bounds\":[0.1,3.0],"
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL;
        expect_design_error("negative width", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "widths.normal", NULL);
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                "\"rods\":[{\"points\":[0,2]},{\"points\":[1,3]}]," ROD_ONLY_TAIL;
        expect_design_error("crossing rods", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "rods[0]", "rods[1]");
        expect_design_error("crossing rods (point)", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "50", NULL);
    }
    {
        static const char j[] = "{\"kps\":2,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL;
        expect_design_error("unsupported version", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "kps", "version");
        expect_design_error("unsupported version (number)", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "2", NULL);
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":[[0,0],[100,0],[100,0],[0,100]]," WIDTHS
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL;
        expect_design_error("coincident consecutive points", j, strlen(j), KPS_ERROR_INVALID_DESIGN,
                            "rods[0].points", "coincide");
    }
    {
        static const char j[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS ","
                                "\"widths\":{\"normal\":0.2,\"binormal\":[0.4,0.4,0.4]},\"width_bounds\":[0.1,3.0],"
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL;
        expect_design_error("width array of wrong length", j, strlen(j), KPS_ERROR_INVALID_DESIGN,
                            "widths.binormal", "3");
    }
    {
        /* a closed square loop plus an open rod dangling outside it from corner 1 */
        static const char j[] = "{\"kps\":1,\"control_points\":[[0,0],[100,0],[100,100],[0,100],[160,-20]]," WIDTHS
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true},{\"points\":[1,4]}]," COMMON_TAIL;
        expect_design_error("rod outside the fabric", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "rods[1]", "outside");
    }
    {
        static const char j[] = "{\"kps\":1,\"name\":\"bad \xff\xfe utf8\",\"control_points\":" SQUARE_POINTS "," WIDTHS
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL;
        expect_design_error("invalid UTF-8", j, strlen(j), KPS_ERROR_PARSE, "UTF-8", NULL);
    }
    {
        /* truncated multi-byte sequence at the very end of the buffer */
        static const char j[] = "{\"kps\":1}\xe2\x82";
        expect_design_error("truncated UTF-8", j, strlen(j), KPS_ERROR_PARSE, "UTF-8", NULL);
    }
    {
        static const char j[] = "";
        expect_design_error("empty input", j, 0, KPS_ERROR_PARSE, NULL, NULL);
    }
    {
        static const char j[] = "[1, 2, 3]";
        expect_design_error("not an object", j, strlen(j), KPS_ERROR_INVALID_DESIGN, "object", NULL);
    }
    {
        /* trailing garbage after a complete document is a syntax error */
        static const char j[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                "\"rods\":[{\"points\":[0,1,2,3],\"closed\":true}]," COMMON_TAIL " }";
        expect_design_error("trailing garbage", j, strlen(j), KPS_ERROR_PARSE, "line", NULL);
    }
    {
        /* an embedded NUL inside the given length is not valid JSON */
        static const char j[] = "{\"kps\":1}\0 ";
        expect_design_error("embedded NUL", j, sizeof j - 1, KPS_ERROR_PARSE, NULL, NULL);
    }
    /* NULL arguments */
    {
        static const char j[] = "{}";
        KpsDesign *d = SENTINEL_DESIGN;
        g_context = "from_json NULL arguments";
        CHECK_STATUS(kps_design_from_json(NULL, 10, &d), KPS_ERROR_NULL_ARGUMENT);
        CHECK(d == SENTINEL_DESIGN);
        CHECK_STATUS(kps_design_from_json(j, strlen(j), NULL), KPS_ERROR_NULL_ARGUMENT);
        /* (NULL, 0): either a NULL-argument error or the parse error of an empty document */
        {
            KpsStatus st = kps_design_from_json(NULL, 0, &d);
            g_status = st;
            CHECK(st == KPS_ERROR_NULL_ARGUMENT || st == KPS_ERROR_PARSE);
            CHECK(d == SENTINEL_DESIGN);
        }
        CHECK_STATUS(kps_design_from_file(NULL, &d), KPS_ERROR_NULL_ARGUMENT);
        CHECK(d == SENTINEL_DESIGN);
        CHECK_STATUS(kps_design_from_file("/nonexistent/kps.json", NULL), KPS_ERROR_NULL_ARGUMENT);
        CHECK_STATUS(kps_design_from_file("/nonexistent/kps.json", &d), KPS_ERROR_IO);
        CHECK(d == SENTINEL_DESIGN);
        CHECK_MSG("/nonexistent/kps.json");
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Handles                                                                                    */
/* ------------------------------------------------------------------------------------------ */

static void test_handles(const char *root) {
    char *path = join_path(root, "designs/square-frame.json");
    KpsDesign *d = NULL, *d2 = NULL, *freed = NULL;
    KpsScene *s = NULL, *sfreed = NULL;
    size_t n = SENTINEL_SIZE;
    int stack_var = 42;
    double stack_doubles[4] = {1.0, 2.0, 3.0, 4.0};
    KpsDesign *garbage[3];
    size_t gi;

    g_context = "handles";
    CHECK_OK(kps_design_free(NULL));
    CHECK_OK(kps_scene_free(NULL));

    if (!CHECK_OK(kps_design_from_file(path, &d)) || !d) {
        free(path);
        return;
    }
    CHECK_OK(kps_design_from_file(path, &freed));
    CHECK(freed != d);
    CHECK_OK(kps_scene_new(d, &s));
    CHECK_OK(kps_scene_new(d, &sfreed));
    CHECK(s != NULL && sfreed != NULL && s != sfreed);
    CHECK((void *)s != (void *)d);

    /* double free of a design */
    CHECK_OK(kps_design_free(freed));
    CHECK_STATUS(kps_design_free(freed), KPS_ERROR_INVALID_HANDLE);
    CHECK_MSG("handle");
    /* freed design handle used */
    n = SENTINEL_SIZE;
    CHECK_STATUS(kps_design_parameter_count(freed, &n), KPS_ERROR_INVALID_HANDLE);
    CHECK(n == SENTINEL_SIZE);
    {
        size_t len = SENTINEL_SIZE;
        CHECK_STATUS(kps_design_to_json(freed, NULL, 0, &len), KPS_ERROR_INVALID_HANDLE);
        CHECK(len == SENTINEL_SIZE);
    }
    {
        KpsScene *out = SENTINEL_SCENE;
        CHECK_STATUS(kps_scene_new(freed, &out), KPS_ERROR_INVALID_HANDLE);
        CHECK(out == SENTINEL_SCENE);
    }
    {
        KpsDesign *out = SENTINEL_DESIGN;
        CHECK_STATUS(kps_design_clone(freed, &out), KPS_ERROR_INVALID_HANDLE);
        CHECK(out == SENTINEL_DESIGN);
    }
    /* a new handle never reuses a freed one */
    CHECK_OK(kps_design_from_file(path, &d2));
    CHECK(d2 != freed);
    CHECK_OK(kps_design_parameter_count(d2, &n));
    CHECK_STATUS(kps_design_parameter_count(freed, &n), KPS_ERROR_INVALID_HANDLE);

    /* double free of a scene, freed scene used */
    CHECK_OK(kps_scene_free(sfreed));
    CHECK_STATUS(kps_scene_free(sfreed), KPS_ERROR_INVALID_HANDLE);
    {
        KpsSceneInfo info;
        memset(&info, 0x5A, sizeof info);
        CHECK_STATUS(kps_scene_info(sfreed, &info), KPS_ERROR_INVALID_HANDLE);
        CHECK(info.vertices == SENTINEL_SIZE && info.parameters == SENTINEL_SIZE);
    }

    /* a scene handle used as a design and vice versa */
    n = SENTINEL_SIZE;
    CHECK_STATUS(kps_design_parameter_count((const KpsDesign *)s, &n), KPS_ERROR_INVALID_HANDLE);
    CHECK(n == SENTINEL_SIZE);
    CHECK_STATUS(kps_design_free((KpsDesign *)s), KPS_ERROR_INVALID_HANDLE);
    {
        KpsSceneInfo info;
        memset(&info, 0x5A, sizeof info);
        CHECK_STATUS(kps_scene_info((const KpsScene *)d, &info), KPS_ERROR_INVALID_HANDLE);
        CHECK(info.vertices == SENTINEL_SIZE);
        CHECK_STATUS(kps_scene_free((KpsScene *)d), KPS_ERROR_INVALID_HANDLE);
    }
    {
        KpsScene *out = SENTINEL_SCENE;
        CHECK_STATUS(kps_scene_new((const KpsDesign *)s, &out), KPS_ERROR_INVALID_HANDLE);
        CHECK(out == SENTINEL_SCENE);
    }
    /* both are still alive after the failed cross-type frees */
    CHECK_OK(kps_design_parameter_count(d, &n));
    {
        KpsSceneInfo info;
        CHECK_OK(kps_scene_info(s, &info));
    }

    /* garbage pointers */
    garbage[0] = (KpsDesign *)(uintptr_t)0x1234;
    garbage[1] = (KpsDesign *)(void *)&stack_var;
    garbage[2] = (KpsDesign *)(void *)stack_doubles;
    for (gi = 0; gi < 3; gi++) {
        KpsSceneInfo info;
        size_t len = SENTINEL_SIZE;
        uint32_t v = SENTINEL_U32;
        n = SENTINEL_SIZE;
        CHECK_STATUS(kps_design_parameter_count(garbage[gi], &n), KPS_ERROR_INVALID_HANDLE);
        CHECK(n == SENTINEL_SIZE);
        CHECK_STATUS(kps_design_to_json(garbage[gi], NULL, 0, &len), KPS_ERROR_INVALID_HANDLE);
        CHECK(len == SENTINEL_SIZE);
        CHECK_STATUS(kps_design_free(garbage[gi]), KPS_ERROR_INVALID_HANDLE);
        memset(&info, 0x5A, sizeof info);
        CHECK_STATUS(kps_scene_info((const KpsScene *)garbage[gi], &info), KPS_ERROR_INVALID_HANDLE);
        CHECK(info.vertices == SENTINEL_SIZE);
        CHECK_STATUS(kps_scene_control_point_vertex((const KpsScene *)garbage[gi], 0, &v), KPS_ERROR_INVALID_HANDLE);
        CHECK(v == SENTINEL_U32);
        CHECK_STATUS(kps_scene_free((KpsScene *)garbage[gi]), KPS_ERROR_INVALID_HANDLE);
    }
    CHECK(stack_var == 42);

    /* NULL handles: a missing required pointer */
    n = SENTINEL_SIZE;
    CHECK_STATUS(kps_design_parameter_count(NULL, &n), KPS_ERROR_NULL_ARGUMENT);
    CHECK(n == SENTINEL_SIZE);
    {
        KpsSceneInfo info;
        memset(&info, 0x5A, sizeof info);
        CHECK_STATUS(kps_scene_info(NULL, &info), KPS_ERROR_NULL_ARGUMENT);
        CHECK(info.vertices == SENTINEL_SIZE);
        {
            KpsScene *out = SENTINEL_SCENE;
            CHECK_STATUS(kps_scene_new(NULL, &out), KPS_ERROR_NULL_ARGUMENT);
            CHECK(out == SENTINEL_SCENE);
        }
    }

    /* NULL out-parameters */
    CHECK_STATUS(kps_design_parameter_count(d, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_MSG("NULL");
    CHECK_STATUS(kps_design_to_json(d, NULL, 0, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_design_to_json(d, NULL, 10, &n), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_design_get_parameters(d, NULL, 16), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_design_set_parameters(d, NULL, 16), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_design_clone(d, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_new(d, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_info(s, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_get_design(s, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_layout_positions(s, NULL, 1000000), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_positions(s, NULL, 1000000), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_triangles(s, NULL, 1000000), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_control_point_vertex(s, 0, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_rod_vertices(s, 0, NULL, 0, NULL), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_rod_vertices(s, 0, NULL, 10, &n), KPS_ERROR_NULL_ARGUMENT);
    CHECK_STATUS(kps_scene_write_svg_layout(s, NULL), KPS_ERROR_NULL_ARGUMENT);
    /* the handles survived all of that */
    CHECK_OK(kps_design_parameter_count(d, &n));
    CHECK(n == 16);

    /* a scene keeps its own copy of the design: freeing the design does not affect it */
    {
        char *before = design_json(d);
        KpsDesign *back = NULL;
        KpsSceneInfo info;
        CHECK_OK(kps_design_free(d));
        d = NULL;
        CHECK_OK(kps_scene_info(s, &info));
        CHECK(info.parameters == 16);
        if (CHECK_OK(kps_scene_get_design(s, &back))) {
            char *after = design_json(back);
            CHECK(before && after && strcmp(before, after) == 0);
            free(after);
            CHECK_OK(kps_design_free(back));
        }
        free(before);
    }

    /* clone: independent copy */
    {
        KpsDesign *c = NULL;
        if (CHECK_OK(kps_design_clone(d2, &c))) {
            size_t cn = 0, dn = 0;
            double *cp = design_params(c, &cn);
            double *dp = design_params(d2, &dn);
            char *cj = design_json(c), *dj = design_json(d2);
            CHECK(c != d2);
            CHECK(cj && dj && strcmp(cj, dj) == 0);
            if (cp && dp && cn == dn) {
                double *dp2;
                size_t dn2 = 0;
                cp[0] += 1.0;
                CHECK_OK(kps_design_set_parameters(c, cp, cn));
                dp2 = design_params(d2, &dn2);
                CHECK(dp2 && dn2 == dn && memcmp(dp2, dp, dn * sizeof(double)) == 0);
                free(dp2);
            }
            free(cp);
            free(dp);
            free(cj);
            free(dj);
            CHECK_OK(kps_design_free(c));
            CHECK_STATUS(kps_design_free(c), KPS_ERROR_INVALID_HANDLE);
        }
    }

    CHECK_OK(kps_scene_free(s));
    CHECK_OK(kps_design_free(d2));
    CHECK_STATUS(kps_design_free(d2), KPS_ERROR_INVALID_HANDLE);
    free(path);
}

/* ------------------------------------------------------------------------------------------ */
/* Parameters                                                                                 */
/* ------------------------------------------------------------------------------------------ */

/* `d` is a scratch design (it is modified). q = number of control points, json = its to_json. */
static void test_parameters(KpsDesign *d, size_t q, const char *json) {
    size_t n = SENTINEL_SIZE, i;
    double *p, *buf, *after;
    double lo, hi;
    const char *bounds;

    CHECK_OK(kps_design_parameter_count(d, &n));
    if (!CHECK(n == 4 * q) || n == 0) return;
    p = (double *)xmalloc(n * sizeof(double));
    buf = (double *)xmalloc((n + 4) * sizeof(double));
    after = (double *)xmalloc(n * sizeof(double));
    CHECK_OK(kps_design_get_parameters(d, p, n));

    /* get: short buffer → BUFFER_TOO_SMALL, buffer untouched */
    for (i = 0; i < n + 4; i++) buf[i] = SENTINEL_DOUBLE;
    CHECK_STATUS(kps_design_get_parameters(d, buf, n - 1), KPS_ERROR_BUFFER_TOO_SMALL);
    {
        int untouched = 1;
        for (i = 0; i < n + 4; i++) untouched &= buf[i] == SENTINEL_DOUBLE;
        CHECK(untouched);
    }
    CHECK_STATUS(kps_design_get_parameters(d, buf, 0), KPS_ERROR_BUFFER_TOO_SMALL);
    /* get: a longer buffer is fine; only n values are written */
    CHECK_OK(kps_design_get_parameters(d, buf, n + 4));
    CHECK(memcmp(buf, p, n * sizeof(double)) == 0);
    CHECK(buf[n] == SENTINEL_DOUBLE && buf[n + 3] == SENTINEL_DOUBLE);

    /* widths are positive and within width_bounds */
    bounds = js_get(json, "width_bounds");
    lo = js_num(js_at(bounds, 0));
    hi = js_num(js_at(bounds, 1));
    CHECK(bounds != NULL && lo > 0.0 && hi >= lo);
    {
        int ok = 1;
        for (i = 2 * q; i < n; i++) ok &= p[i] >= lo && p[i] <= hi;
        CHECK(ok);
    }

    /* set: wrong n → INVALID_ARGUMENT, unchanged */
    memcpy(buf, p, n * sizeof(double));
    buf[n] = 1.0;
    CHECK_STATUS(kps_design_set_parameters(d, buf, n - 1), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("parameters");
    CHECK_STATUS(kps_design_set_parameters(d, buf, n + 1), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_STATUS(kps_design_set_parameters(d, buf, 0), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(kps_design_get_parameters(d, after, n));
    CHECK(memcmp(after, p, n * sizeof(double)) == 0);

    /* set: NaN / infinity in a position → error, unchanged */
    memcpy(buf, p, n * sizeof(double));
    buf[1] = NAN;
    CHECK_STATUS(kps_design_set_parameters(d, buf, n), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_MSG("parameters[1]");
    memcpy(buf, p, n * sizeof(double));
    buf[2 * q + q / 2] = INFINITY;
    CHECK_STATUS(kps_design_set_parameters(d, buf, n), KPS_ERROR_INVALID_ARGUMENT);
    CHECK_OK(kps_design_get_parameters(d, after, n));
    CHECK(memcmp(after, p, n * sizeof(double)) == 0);

    /* set: a negative width → error, unchanged */
    memcpy(buf, p, n * sizeof(double));
    buf[3 * q] = -0.4; /* w_b of control point 0 */
    {
        KpsStatus st = kps_design_set_parameters(d, buf, n);
        g_status = st;
        CHECK(st == KPS_ERROR_INVALID_DESIGN || st == KPS_ERROR_INVALID_ARGUMENT);
        CHECK_MSG("widths.binormal");
    }
    /* a width beyond width_bounds → error */
    memcpy(buf, p, n * sizeof(double));
    buf[2 * q + q - 1] = hi * 2.0 + 1.0;
    {
        KpsStatus st = kps_design_set_parameters(d, buf, n);
        g_status = st;
        CHECK(st == KPS_ERROR_INVALID_DESIGN || st == KPS_ERROR_INVALID_ARGUMENT);
        CHECK_MSG("width_bounds");
    }
    /* two control points made coincident (0 and 1 are consecutive on a rod in every bundled design) */
    memcpy(buf, p, n * sizeof(double));
    buf[2] = buf[0];
    buf[3] = buf[1];
    {
        KpsStatus st = kps_design_set_parameters(d, buf, n);
        g_status = st;
        CHECK(st == KPS_ERROR_INVALID_DESIGN || st == KPS_ERROR_INVALID_ARGUMENT);
    }
    CHECK_OK(kps_design_get_parameters(d, after, n));
    CHECK(memcmp(after, p, n * sizeof(double)) == 0);

    /* valid: move control point 0 by 1 mm in x (and 0.5 mm in y), change one width */
    memcpy(buf, p, n * sizeof(double));
    buf[0] += 1.0;
    buf[1] -= 0.5;
    buf[2 * q] = (p[2 * q] + hi) / 2.0;
    if (CHECK_OK(kps_design_set_parameters(d, buf, n))) {
        char *j2;
        CHECK_OK(kps_design_get_parameters(d, after, n));
        CHECK(memcmp(after, buf, n * sizeof(double)) == 0);
        j2 = design_json(d);
        if (j2) {
            const char *cp0 = js_at(js_get(j2, "control_points"), 0);
            const char *cp1 = js_at(js_get(j2, "control_points"), 1);
            const char *wn = js_get(js_get(j2, "widths"), "normal");
            const char *wb = js_get(js_get(j2, "widths"), "binormal");
            CHECK(js_num(js_at(cp0, 0)) == buf[0]);
            CHECK(js_num(js_at(cp0, 1)) == buf[1]);
            CHECK(js_num(js_at(cp1, 0)) == buf[2]);
            CHECK(js_num(js_at(cp1, 1)) == buf[3]);
            /* widths became per-control-point arrays */
            CHECK(js_len(wn) == q);
            CHECK(js_len(wb) == q);
            CHECK(js_num(js_at(wn, 0)) == buf[2 * q]);
            CHECK(js_num(js_at(wb, q - 1)) == buf[4 * q - 1]);
            /* the written JSON reloads to the same parameters */
            {
                KpsDesign *r = load_mem(j2);
                if (r) {
                    size_t rn = 0;
                    double *rp = design_params(r, &rn);
                    char *j3 = design_json(r);
                    CHECK(rp && rn == n && memcmp(rp, buf, n * sizeof(double)) == 0);
                    CHECK(j3 && strcmp(j3, j2) == 0);
                    free(rp);
                    free(j3);
                    CHECK_OK(kps_design_free(r));
                }
            }
            free(j2);
        }
        /* and back: the original values restore exactly */
        CHECK_OK(kps_design_set_parameters(d, p, n));
        CHECK_OK(kps_design_get_parameters(d, after, n));
        CHECK(memcmp(after, p, n * sizeof(double)) == 0);
    }
    free(p);
    free(buf);
    free(after);
}

/* ------------------------------------------------------------------------------------------ */
/* Scenes                                                                                     */
/* ------------------------------------------------------------------------------------------ */

static int cmp_u64(const void *a, const void *b) {
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y ? 1 : 0;
}

static uint64_t edge_key(uint32_t a, uint32_t b) {
    return a < b ? ((uint64_t)a << 32) | b : ((uint64_t)b << 32) | a;
}

static void test_scene(KpsDesign *d, const char *file_text, const char *json, const char *tmpdir, const char *name) {
    KpsScene *s = NULL;
    KpsSceneInfo info;
    size_t q, nrods, V, T, i, np = 0;
    double *params = NULL, *xy = NULL, *xyz = NULL;
    uint32_t *tri = NULL;
    uint64_t *edges = NULL;
    size_t nedges = 0;
    int rod_only, is_elastica;
    const char *rods_js = js_get(file_text, "rods");
    unsigned char *covered = NULL;

    q = js_len(js_get(file_text, "control_points"));
    nrods = js_len(rods_js);
    rod_only = !js_get(file_text, "membrane") || js_is_literal(js_get(file_text, "membrane"), "null");
    is_elastica = strcmp(name, "elastica.json") == 0;

    if (!CHECK_OK(kps_scene_new(d, &s)) || !s) return;
    memset(&info, 0x5A, sizeof info);
    if (!CHECK_OK(kps_scene_info(s, &info))) goto done;
    V = info.vertices;
    T = info.triangles;
    CHECK(V > 0 && V != SENTINEL_SIZE);
    CHECK(info.rod_vertices > 0);
    CHECK(info.rod_vertices <= V);
    CHECK(info.parameters == 4 * q);
    CHECK(info.rods == nrods);
    CHECK(info.dofs >= 3 * V);
    CHECK(info.junctions < V);
    CHECK((T == 0) == (is_elastica != 0));
    CHECK((T == 0) == (rod_only != 0));
    if (rod_only) CHECK(info.rod_vertices == V);
    /* a rod-only scene: dofs = 3V + twists (one per edge) + 3 per junction */
    if (is_elastica) CHECK(info.dofs == 3 * V + (V - 1) + 3 * info.junctions);
    printf("  %-28s vertices %lu, triangles %lu, rods %lu, rod vertices %lu, junctions %lu, dofs %lu\n", name,
           (unsigned long)V, (unsigned long)T, (unsigned long)info.rods, (unsigned long)info.rod_vertices,
           (unsigned long)info.junctions, (unsigned long)info.dofs);

    params = design_params(d, &np);
    if (!CHECK(params != NULL && np == 4 * q)) goto done;

    /* layout positions */
    xy = (double *)xmalloc((2 * V + 2) * sizeof(double));
    for (i = 0; i < 2 * V + 2; i++) xy[i] = SENTINEL_DOUBLE;
    CHECK_STATUS(kps_scene_layout_positions(s, xy, 2 * V - 1), KPS_ERROR_BUFFER_TOO_SMALL);
    CHECK(xy[0] == SENTINEL_DOUBLE);
    CHECK_OK(kps_scene_layout_positions(s, xy, 2 * V + 2));
    CHECK(xy[2 * V] == SENTINEL_DOUBLE && xy[2 * V + 1] == SENTINEL_DOUBLE);
    if (!CHECK_OK(kps_scene_layout_positions(s, xy, 2 * V))) goto done;
    {
        int finite = 1;
        for (i = 0; i < 2 * V; i++) finite &= isfinite(xy[i]) ? 1 : 0;
        CHECK(finite);
    }

    /* control points sit exactly on their mesh vertex */
    for (i = 0; i < q; i++) {
        uint32_t v = SENTINEL_U32;
        if (!CHECK_OK(kps_scene_control_point_vertex(s, i, &v))) continue;
        if (!CHECK(v < info.rod_vertices)) continue;
        if (!CHECK(xy[2 * v] == params[2 * i] && xy[2 * v + 1] == params[2 * i + 1]))
            fprintf(stderr, "    control point %lu: design (%.17g, %.17g), vertex %u layout (%.17g, %.17g)\n",
                    (unsigned long)i, params[2 * i], params[2 * i + 1], (unsigned)v, xy[2 * v], xy[2 * v + 1]);
    }
    {
        uint32_t v = SENTINEL_U32;
        CHECK_STATUS(kps_scene_control_point_vertex(s, q, &v), KPS_ERROR_INVALID_ARGUMENT);
        CHECK(v == SENTINEL_U32);
        CHECK_STATUS(kps_scene_control_point_vertex(s, (size_t)-1, &v), KPS_ERROR_INVALID_ARGUMENT);
        CHECK(v == SENTINEL_U32);
    }

    /* positions before any solve = layout at z = 0 */
    xyz = (double *)xmalloc((3 * V + 1) * sizeof(double));
    for (i = 0; i < 3 * V + 1; i++) xyz[i] = SENTINEL_DOUBLE;
    CHECK_STATUS(kps_scene_positions(s, xyz, 3 * V - 1), KPS_ERROR_BUFFER_TOO_SMALL);
    CHECK(xyz[0] == SENTINEL_DOUBLE);
    if (CHECK_OK(kps_scene_positions(s, xyz, 3 * V))) {
        /* kps.h: "Before any solve this is the flat layout at z = 0 (plus the design's `initial.z`
           offsets, if any); anchor offsets are applied by the solve." So every vertex, anchored or
           not, is exactly at (layout x, layout y, 0) unless the design gives initial.z. */
        const char *init = js_get(file_text, "initial");
        const char *init_z = init ? js_get(init, "z") : NULL;
        int has_initial_z = init_z != NULL && !js_is_literal(init_z, "null");
        size_t bad_xy = 0, bad_z = 0, first_bad = (size_t)-1;
        for (i = 0; i < V; i++) {
            int xy_ok = xyz[3 * i] == xy[2 * i] && xyz[3 * i + 1] == xy[2 * i + 1];
            int z_ok = xyz[3 * i + 2] == 0.0;
            bad_xy += xy_ok ? 0 : 1;
            bad_z += z_ok ? 0 : 1;
            if ((!xy_ok || (!z_ok && !has_initial_z)) && first_bad == (size_t)-1) first_bad = i;
        }
        if (!CHECK(bad_xy == 0))
            fprintf(stderr, "    %lu of %lu vertices are not at their layout (x, y) before any solve\n",
                    (unsigned long)bad_xy, (unsigned long)V);
        if (has_initial_z)
            printf("  %-28s has initial.z: %lu of %lu vertices start off z = 0\n", name, (unsigned long)bad_z,
                   (unsigned long)V);
        else if (!CHECK(bad_z == 0))
            fprintf(stderr, "    %lu of %lu vertices are not at z = 0 before any solve\n", (unsigned long)bad_z,
                    (unsigned long)V);
        if (first_bad != (size_t)-1)
            fprintf(stderr, "    first: vertex %lu at (%.17g, %.17g, %.17g), layout (%.17g, %.17g)\n",
                    (unsigned long)first_bad, xyz[3 * first_bad], xyz[3 * first_bad + 1], xyz[3 * first_bad + 2],
                    xy[2 * first_bad], xy[2 * first_bad + 1]);
        CHECK(xyz[3 * V] == SENTINEL_DOUBLE);
    }

    /* triangles */
    if (T > 0) {
        size_t bad_index = 0, bad_orient = 0, degenerate = 0, unused = 0;
        unsigned char *used = (unsigned char *)xmalloc(V);
        tri = (uint32_t *)xmalloc((3 * T + 1) * sizeof(uint32_t));
        for (i = 0; i < 3 * T + 1; i++) tri[i] = SENTINEL_U32;
        CHECK_STATUS(kps_scene_triangles(s, tri, 3 * T - 1), KPS_ERROR_BUFFER_TOO_SMALL);
        CHECK(tri[0] == SENTINEL_U32);
        if (CHECK_OK(kps_scene_triangles(s, tri, 3 * T))) {
            CHECK(tri[3 * T] == SENTINEL_U32);
            memset(used, 0, V);
            edges = (uint64_t *)xmalloc(3 * T * sizeof(uint64_t));
            for (i = 0; i < T; i++) {
                uint32_t a = tri[3 * i], b = tri[3 * i + 1], c = tri[3 * i + 2];
                double area2;
                if (a >= V || b >= V || c >= V) {
                    bad_index++;
                    continue;
                }
                if (a == b || b == c || a == c) degenerate++;
                used[a] = used[b] = used[c] = 1;
                area2 = (xy[2 * b] - xy[2 * a]) * (xy[2 * c + 1] - xy[2 * a + 1]) -
                        (xy[2 * b + 1] - xy[2 * a + 1]) * (xy[2 * c] - xy[2 * a]);
                if (!(area2 > 0.0)) bad_orient++;
                edges[nedges++] = edge_key(a, b);
                edges[nedges++] = edge_key(b, c);
                edges[nedges++] = edge_key(c, a);
            }
            qsort(edges, nedges, sizeof(uint64_t), cmp_u64);
            for (i = 0; i < V; i++) unused += used[i] ? 0 : 1;
            if (!CHECK(bad_index == 0)) fprintf(stderr, "    %lu triangles with indices >= %lu\n",
                                                (unsigned long)bad_index, (unsigned long)V);
            CHECK(degenerate == 0);
            if (!CHECK(bad_orient == 0)) fprintf(stderr, "    %lu of %lu triangles are not counter-clockwise\n",
                                                 (unsigned long)bad_orient, (unsigned long)T);
            if (!CHECK(unused == 0)) fprintf(stderr, "    %lu vertices are in no triangle\n", (unsigned long)unused);
        }
        free(used);
    } else {
        uint32_t dummy = SENTINEL_U32;
        CHECK_OK(kps_scene_triangles(s, &dummy, 0));
        CHECK(dummy == SENTINEL_U32);
    }

    /* rod vertices */
    covered = (unsigned char *)xmalloc(info.rod_vertices);
    memset(covered, 0, info.rod_vertices);
    for (i = 0; i < nrods && i < info.rods; i++) {
        const char *rod = js_at(rods_js, i);
        const char *pts = js_get(rod, "points");
        size_t npts = js_len(pts);
        int closed = js_is_literal(js_get(rod, "closed"), "true");
        size_t count = SENTINEL_SIZE, count2 = SENTINEL_SIZE, k;
        uint32_t *idx;
        char ctx[256];
        snprintf(ctx, sizeof ctx, "%s rods[%lu]", name, (unsigned long)i);
        g_context = ctx;
        if (!CHECK_OK(kps_scene_rod_vertices(s, i, NULL, 0, &count))) continue;
        if (!CHECK(count >= 2 && count <= info.rod_vertices)) continue;
        idx = (uint32_t *)xmalloc((count + 1) * sizeof(uint32_t));
        /* short buffer: BUFFER_TOO_SMALL and the count is still reported */
        CHECK_STATUS(kps_scene_rod_vertices(s, i, idx, count - 1, &count2), KPS_ERROR_BUFFER_TOO_SMALL);
        CHECK(count2 == count);
        count2 = SENTINEL_SIZE;
        CHECK_STATUS(kps_scene_rod_vertices(s, i, idx, 0, &count2), KPS_ERROR_BUFFER_TOO_SMALL);
        CHECK(count2 == count);
        for (k = 0; k <= count; k++) idx[k] = SENTINEL_U32;
        count2 = SENTINEL_SIZE;
        if (!CHECK_OK(kps_scene_rod_vertices(s, i, idx, count + 1, &count2))) {
            free(idx);
            continue;
        }
        CHECK(count2 == count);
        CHECK(idx[count] == SENTINEL_U32);
        {
            size_t out_of_prefix = 0, dups = 0, missing_edges = 0, j;
            for (k = 0; k < count; k++) {
                if (idx[k] >= info.rod_vertices) {
                    out_of_prefix++;
                    continue;
                }
                covered[idx[k]] = 1;
                for (j = 0; j < k; j++) dups += idx[j] == idx[k];
            }
            if (!CHECK(out_of_prefix == 0))
                fprintf(stderr, "    %lu vertices outside the rod prefix\n", (unsigned long)out_of_prefix);
            CHECK(dups == 0); /* closed rods do not repeat their first vertex */
            if (T > 0 && edges) {
                size_t m = closed ? count : count - 1;
                for (k = 0; k < m; k++) {
                    uint64_t key = edge_key(idx[k], idx[(k + 1) % count]);
                    if (!bsearch(&key, edges, nedges, sizeof(uint64_t), cmp_u64)) missing_edges++;
                }
                if (!CHECK(missing_edges == 0))
                    fprintf(stderr, "    %lu consecutive rod vertex pairs are not mesh edges\n",
                            (unsigned long)missing_edges);
            }
            /* consecutive rod vertices are distinct points in the layout */
            {
                size_t zero = 0;
                for (k = 0; k + 1 < count; k++)
                    if (idx[k] < V && idx[k + 1] < V && xy[2 * idx[k]] == xy[2 * idx[k + 1]] &&
                        xy[2 * idx[k] + 1] == xy[2 * idx[k + 1] + 1])
                        zero++;
                CHECK(zero == 0);
            }
            /* the rod's control points appear along the chain in order, starting at points[0]
               (and for an open rod ending at its last point) */
            {
                size_t pos = 0, kk;
                int in_order = 1;
                for (kk = 0; kk < npts && in_order; kk++) {
                    uint32_t v = SENTINEL_U32;
                    size_t cpi = (size_t)js_num(js_at(pts, kk));
                    if (!CHECK_OK(kps_scene_control_point_vertex(s, cpi, &v))) {
                        in_order = 0;
                        break;
                    }
                    if (kk == 0) {
                        if (!CHECK(idx[0] == v)) in_order = 0;
                        continue;
                    }
                    while (pos < count && idx[pos] != v) pos++;
                    if (pos == count) in_order = 0;
                }
                CHECK(in_order);
                if (!closed) {
                    uint32_t v = SENTINEL_U32;
                    size_t last = (size_t)js_num(js_at(pts, npts - 1));
                    if (CHECK_OK(kps_scene_control_point_vertex(s, last, &v))) CHECK(idx[count - 1] == v);
                }
            }
        }
        free(idx);
    }
    g_context = name;
    {
        size_t uncovered = 0;
        for (i = 0; i < info.rod_vertices; i++) uncovered += covered[i] ? 0 : 1;
        if (!CHECK(uncovered == 0))
            fprintf(stderr, "    %lu rod vertices belong to no rod's chain\n", (unsigned long)uncovered);
    }
    {
        size_t count = SENTINEL_SIZE;
        uint32_t buf[4];
        CHECK_STATUS(kps_scene_rod_vertices(s, info.rods, NULL, 0, &count), KPS_ERROR_INVALID_ARGUMENT);
        CHECK(count == SENTINEL_SIZE);
        CHECK_MSG("rod");
        CHECK_STATUS(kps_scene_rod_vertices(s, info.rods + 100, buf, 4, &count), KPS_ERROR_INVALID_ARGUMENT);
        CHECK(count == SENTINEL_SIZE);
        CHECK_STATUS(kps_scene_rod_vertices(s, (size_t)-1, buf, 4, &count), KPS_ERROR_INVALID_ARGUMENT);
        CHECK(count == SENTINEL_SIZE);
    }

    /* the scene's design is the original */
    {
        KpsDesign *back = SENTINEL_DESIGN;
        if (CHECK_OK(kps_scene_get_design(s, &back))) {
            char *j = design_json(back);
            CHECK(back != SENTINEL_DESIGN && back != d);
            CHECK(j && json && strcmp(j, json) == 0);
            free(j);
            CHECK_OK(kps_design_free(back));
        }
    }

    /* SVG layout */
    {
        char fname[256];
        char *path, *bad_path, *svg;
        size_t svg_len = 0;
        snprintf(fname, sizeof fname, "%s.svg", name);
        path = join_path(tmpdir, fname);
        if (CHECK_OK(kps_scene_write_svg_layout(s, path))) {
            svg = read_file(path, &svg_len);
            CHECK(svg != NULL);
            if (svg) {
                CHECK(strncmp(svg, "<?xml", 5) == 0);
                CHECK(strstr(svg, "<svg") != NULL);
                CHECK(strstr(svg, "</svg>") != NULL);
                CHECK(strstr(svg, "mm\"") != NULL); /* 1:1 mm */
                free(svg);
            }
            remove(path);
        }
        bad_path = join_path(tmpdir, "no-such-dir/sub/layout.svg");
        CHECK_STATUS(kps_scene_write_svg_layout(s, bad_path), KPS_ERROR_IO);
        CHECK_MSG("no-such-dir");
        free(bad_path);
        free(path);
    }

done:
    free(covered);
    free(edges);
    free(tri);
    free(xyz);
    free(xy);
    free(params);
    CHECK_OK(kps_scene_free(s));
    {
        KpsSceneInfo after;
        CHECK_STATUS(kps_scene_info(s, &after), KPS_ERROR_INVALID_HANDLE);
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Bundled designs                                                                            */
/* ------------------------------------------------------------------------------------------ */

static void test_bundled_design(const char *root, const char *name, const char *tmpdir) {
    char *rel = join_path("designs", name);
    char *path = join_path(root, rel);
    size_t text_len = 0, q, i;
    char *text = read_file(path, &text_len);
    KpsDesign *df = NULL, *dm = NULL, *dg = NULL, *dr = NULL;
    char *jf = NULL, *jm = NULL, *jg = NULL, *jr = NULL, *jr2 = NULL;

    g_context = name;
    if (!CHECK(text != NULL)) goto out;

    /* from a file */
    if (!CHECK_OK(kps_design_from_file(path, &df)) || !df) goto out;
    /* from memory: an exactly sized buffer without a terminating NUL */
    {
        char *raw = (char *)xmalloc(text_len);
        memcpy(raw, text, text_len);
        CHECK_OK(kps_design_from_json(raw, text_len, &dm));
        free(raw);
    }
    /* from memory: the length is honoured even with garbage right after it */
    {
        static const char garbage[] = "}]{ GARBAGE \xff";
        char *raw = (char *)xmalloc(text_len + sizeof garbage);
        memcpy(raw, text, text_len);
        memcpy(raw + text_len, garbage, sizeof garbage);
        CHECK_OK(kps_design_from_json(raw, text_len, &dg));
        /* ...and the same bytes with the garbage included fail to parse */
        {
            KpsDesign *bad = SENTINEL_DESIGN;
            CHECK_STATUS(kps_design_from_json(raw, text_len + sizeof garbage - 1, &bad), KPS_ERROR_PARSE);
            CHECK(bad == SENTINEL_DESIGN);
        }
        free(raw);
    }
    /* a truncated file is a syntax error */
    {
        KpsDesign *bad = SENTINEL_DESIGN;
        CHECK_STATUS(kps_design_from_json(text, text_len / 2, &bad), KPS_ERROR_PARSE);
        CHECK_MSG("line");
        CHECK(bad == SENTINEL_DESIGN);
    }
    CHECK(dm != NULL && dg != NULL && dm != df && dg != dm);

    /* round trip */
    jf = design_json(df);
    if (dm) jm = design_json(dm);
    if (dg) jg = design_json(dg);
    if (!CHECK(jf != NULL)) goto out;
    CHECK(jm && strcmp(jm, jf) == 0);
    CHECK(jg && strcmp(jg, jf) == 0);
    if (CHECK_OK(kps_design_from_json(jf, strlen(jf), &dr)) && dr) {
        jr = design_json(dr);
        CHECK(jr && strcmp(jr, jf) == 0);
    }
    /* canonical JSON: all fields explicit */
    {
        static const char *const keys[] = {"kps", "name", "control_points", "widths", "width_bounds", "rods",
                                           "splits", "rod_material", "membrane", "resolution", "anchors",
                                           "constraints", "initial"};
        for (i = 0; i < sizeof keys / sizeof keys[0]; i++) {
            if (!CHECK(js_get(jf, keys[i]) != NULL)) fprintf(stderr, "    key \"%s\" missing from to_json\n", keys[i]);
        }
        CHECK(js_num(js_get(jf, "kps")) == 1.0);
    }

    /* the parameters are the file's numbers, exactly */
    q = js_len(js_get(text, "control_points"));
    CHECK(q != (size_t)-1 && q > 0);
    CHECK(js_len(js_get(jf, "control_points")) == q);
    {
        size_t n = 0;
        double *p = design_params(df, &n);
        if (p && CHECK(n == 4 * q)) {
            size_t bad = 0;
            const char *cps = js_get(text, "control_points");
            const char *w = js_get(text, "widths");
            const char *wn = js_get(w, "normal"), *wb = js_get(w, "binormal");
            for (i = 0; i < q; i++) {
                const char *pt = js_at(cps, i);
                if (js_num(js_at(pt, 0)) != p[2 * i] || js_num(js_at(pt, 1)) != p[2 * i + 1]) bad++;
                if ((js_is_array(wn) ? js_num(js_at(wn, i)) : js_num(wn)) != p[2 * q + i]) bad++;
                if ((js_is_array(wb) ? js_num(js_at(wb, i)) : js_num(wb)) != p[3 * q + i]) bad++;
            }
            if (!CHECK(bad == 0)) fprintf(stderr, "    %lu parameter values differ from the file\n", (unsigned long)bad);
        }
        free(p);
    }

    /* parameters (on a reloaded scratch copy), then scenes (on the file-loaded design) */
    if (dr) {
        test_parameters(dr, q, jf);
        /* after restoring, the design's JSON may differ only in width representation; its params match */
        jr2 = design_json(dr);
        CHECK(jr2 != NULL);
    }
    g_context = name;
    test_scene(df, text, jf, tmpdir, name);
    g_context = name;

    /* the design is unaffected by building scenes */
    {
        char *again = design_json(df);
        CHECK(again && strcmp(again, jf) == 0);
        free(again);
    }

out:
    if (df) CHECK_OK(kps_design_free(df));
    if (dm) CHECK_OK(kps_design_free(dm));
    if (dg) CHECK_OK(kps_design_free(dg));
    if (dr) CHECK_OK(kps_design_free(dr));
    free(jf);
    free(jm);
    free(jg);
    free(jr);
    free(jr2);
    free(text);
    free(path);
    free(rel);
}

/* ------------------------------------------------------------------------------------------ */
/* Threads: the last error message is per thread; different handles work in parallel          */
/* ------------------------------------------------------------------------------------------ */

struct thread_job {
    const char *path; /* design file to load, scene, and query */
    KpsStatus load_status, scene_status, info_status, error_status;
    size_t vertices;
    char message[512]; /* this thread's last error message after its own failing call */
};

static void *thread_main(void *arg) {
    struct thread_job *job = (struct thread_job *)arg;
    KpsDesign *d = NULL;
    KpsScene *s = NULL;
    KpsSceneInfo info;
    size_t n = 0;
    job->load_status = kps_design_from_file(job->path, &d);
    job->scene_status = job->load_status == KPS_OK ? kps_scene_new(d, &s) : KPS_ERROR_PANIC;
    job->info_status = job->scene_status == KPS_OK ? kps_scene_info(s, &info) : KPS_ERROR_PANIC;
    job->vertices = job->info_status == KPS_OK ? info.vertices : 0;
    job->error_status = kps_design_parameter_count((const KpsDesign *)(uintptr_t)0x4321, &n);
    kps_last_error_message(job->message, sizeof job->message);
    if (s) kps_scene_free(s);
    if (d) kps_design_free(d);
    return NULL;
}

static void test_threads(const char *root) {
    enum { NT = 4 };
    static const char *const files[NT] = {"designs/square-frame.json", "designs/disk-spokes.json",
                                          "designs/two-disks.json", "designs/elastica.json"};
    struct thread_job jobs[NT];
    pthread_t tids[NT];
    char *paths[NT];
    char mine[512];
    int started[NT];
    size_t k;
    KpsDesign *d = SENTINEL_DESIGN;
    static const char bad[] = "{\"kps\":1,\"zzz_main_thread\":0}";

    g_context = "threads";
    CHECK_STATUS(kps_design_from_json(bad, strlen(bad), &d), KPS_ERROR_INVALID_DESIGN);
    kps_last_error_message(mine, sizeof mine);
    CHECK(strstr(mine, "zzz_main_thread") != NULL);
    for (k = 0; k < NT; k++) {
        memset(&jobs[k], 0, sizeof jobs[k]);
        paths[k] = join_path(root, files[k]);
        jobs[k].path = paths[k];
        started[k] = pthread_create(&tids[k], NULL, thread_main, &jobs[k]) == 0;
        CHECK(started[k]);
    }
    for (k = 0; k < NT; k++) {
        if (started[k]) pthread_join(tids[k], NULL);
        CHECK(jobs[k].load_status == KPS_OK);
        CHECK(jobs[k].scene_status == KPS_OK);
        CHECK(jobs[k].info_status == KPS_OK);
        CHECK(jobs[k].vertices > 0);
        CHECK(jobs[k].error_status == KPS_ERROR_INVALID_HANDLE);
        CHECK(strstr(jobs[k].message, "0x4321") != NULL);
        CHECK(strstr(jobs[k].message, "zzz_main_thread") == NULL);
        free(paths[k]);
    }
    /* the main thread's message is untouched by the other threads' failures */
    CHECK(strcmp(last_message(), mine) == 0);
}

/* ------------------------------------------------------------------------------------------ */
/* Files and geometric validation of parameter edits                                          */
/* ------------------------------------------------------------------------------------------ */

static void write_text(const char *path, const char *text, size_t len) {
    FILE *f = fopen(path, "wb");
    if (!CHECK(f != NULL)) return;
    CHECK(fwrite(text, 1, len, f) == len);
    fclose(f);
}

static void test_files_and_geometry(const char *root, const char *tmpdir) {
    KpsDesign *d = SENTINEL_DESIGN;
    char *dir = join_path(root, "designs");
    char *bad_utf8 = join_path(tmpdir, "bad-utf8.json");
    char *bad_design = join_path(tmpdir, "bad-design.json");
    static const char utf8_text[] = "{\"kps\":1,\"name\":\"\xc3\x28\"}";
    static const char design_text[] = "{\"kps\":1,\"control_points\":" SQUARE_POINTS "," WIDTHS
                                      "\"rods\":[{\"points\":[0,1,2,5],\"closed\":true}]," COMMON_TAIL;

    g_context = "files";
    /* a directory is not a readable file */
    CHECK_STATUS(kps_design_from_file(dir, &d), KPS_ERROR_IO);
    CHECK(d == SENTINEL_DESIGN);
    /* invalid UTF-8 in a file */
    write_text(bad_utf8, utf8_text, strlen(utf8_text));
    CHECK_STATUS(kps_design_from_file(bad_utf8, &d), KPS_ERROR_PARSE);
    CHECK_MSG("UTF-8");
    CHECK(d == SENTINEL_DESIGN);
    /* an invalid design in a file: the message names the file and the JSON path */
    write_text(bad_design, design_text, strlen(design_text));
    CHECK_STATUS(kps_design_from_file(bad_design, &d), KPS_ERROR_INVALID_DESIGN);
    CHECK_MSG("bad-design.json");
    CHECK_MSG("rods[0].points[3]");
    CHECK(d == SENTINEL_DESIGN);
    remove(bad_utf8);
    remove(bad_design);
    free(bad_utf8);
    free(bad_design);
    free(dir);

    /* set_parameters validates geometry: a move that makes two rods cross is rejected */
    g_context = "parameter geometry";
    {
        char *path = join_path(root, "designs/square-frame.json");
        KpsDesign *sq = NULL;
        if (CHECK_OK(kps_design_from_file(path, &sq))) {
            size_t n = 0;
            double *p = design_params(sq, &n);
            if (p && CHECK(n == 16)) {
                double *q = (double *)xmalloc(n * sizeof(double));
                double *after = (double *)xmalloc(n * sizeof(double));
                char *before_json = design_json(sq);
                char *after_json;
                memcpy(q, p, n * sizeof(double));
                q[0] = 200.0; /* control point 0 far right: rod 3 (3→0) now crosses rod 1 (1→2) */
                q[1] = 60.0;
                CHECK_STATUS(kps_design_set_parameters(sq, q, n), KPS_ERROR_INVALID_DESIGN);
                CHECK_MSG("rods[1]");
                CHECK_MSG("rods[3]");
                CHECK_OK(kps_design_get_parameters(sq, after, n));
                CHECK(memcmp(after, p, n * sizeof(double)) == 0);
                after_json = design_json(sq);
                CHECK(before_json && after_json && strcmp(before_json, after_json) == 0);
                free(before_json);
                free(after_json);
                free(q);
                free(after);
            }
            free(p);
            CHECK_OK(kps_design_free(sq));
        }
        free(path);
    }
}

static char **list_designs(const char *root, size_t *count) {
    char *dir = join_path(root, "designs");
    DIR *dp = opendir(dir);
    struct dirent *e;
    char **names = NULL;
    size_t n = 0, cap = 0;
    *count = 0;
    if (!dp) {
        fprintf(stderr, "cannot open %s\n", dir);
        free(dir);
        return NULL;
    }
    while ((e = readdir(dp)) != NULL) {
        size_t len = strlen(e->d_name);
        if (len > 5 && strcmp(e->d_name + len - 5, ".json") == 0) {
            if (n == cap) {
                cap = cap ? 2 * cap : 16;
                names = (char **)realloc(names, cap * sizeof(char *));
                if (!names) exit(3);
            }
            names[n++] = xstrdup(e->d_name);
        }
    }
    closedir(dp);
    free(dir);
    if (n) qsort(names, n, sizeof(char *), cmp_str);
    *count = n;
    return names;
}

int main(int argc, char **argv) {
    const char *root;
    char tmpl[] = "/tmp/kps-test-api-XXXXXX";
    char *tmpdir;
    char **names;
    size_t ndesigns = 0, i;
    int found_elastica = 0;

    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root>\n", argv[0]);
        return 2;
    }
    root = argv[1];
    tmpdir = mkdtemp(tmpl);
    if (!tmpdir) {
        perror("mkdtemp");
        return 2;
    }
    printf("kps %s (header %d.%d.%d), repo %s\n", kps_version_string(), KPS_VERSION_MAJOR, KPS_VERSION_MINOR,
           KPS_VERSION_PATCH, root);

    test_version();
    test_status_names();
    test_last_error();
    test_design_errors();
    test_handles(root);
    test_threads(root);
    test_files_and_geometry(root, tmpdir);

    names = list_designs(root, &ndesigns);
    g_context = "bundled designs";
    CHECK(ndesigns >= 8);
    for (i = 0; i < ndesigns; i++) {
        int before = g_failures;
        found_elastica |= strcmp(names[i], "elastica.json") == 0;
        test_bundled_design(root, names[i], tmpdir);
        printf("  %-28s %s\n", names[i], g_failures == before ? "ok" : "FAILED");
        fflush(stdout);
        free(names[i]);
    }
    free(names);
    g_context = "bundled designs";
    CHECK(found_elastica);
    rmdir(tmpdir);

    printf("%d checks, %d failures\n", g_checks, g_failures);
    return g_failures == 0 ? 0 : 1;
}
