/*
 * A small JSON DOM for the design fuzzer: parse trusted JSON (the bundled designs and the library's
 * canonical output), mutate the tree, serialize it back. Numbers keep their text (so "NaN", "1e999"
 * or "-0" can be written), strings keep their escaped text, objects keep key order and may hold
 * duplicate keys, and a RAW node emits arbitrary bytes (deep nesting, invalid UTF-8). Serialization
 * is iterative-free only for RAW nodes: trees are shallow, deep nesting is always RAW.
 *
 * Needs common.h first.
 */
#ifndef KPS_RELIABILITY_JSON_DOM_H
#define KPS_RELIABILITY_JSON_DOM_H

enum { J_NULL, J_BOOL, J_NUM, J_STR, J_ARR, J_OBJ, J_RAW };

typedef struct jv {
    int t;
    int b;        /* J_BOOL */
    char *s;      /* J_NUM: number text; J_STR: escaped content (no quotes); J_RAW: bytes */
    size_t slen;  /* bytes in s */
    size_t n, cap;
    struct jv **a; /* J_ARR elements / J_OBJ values */
    char **k;      /* J_OBJ keys (escaped text, NUL-terminated) */
} jv;

/* ---- growable byte buffer ---- */
typedef struct {
    char *p;
    size_t n, cap;
} sbuf;

static REL_UNUSED void sb_reserve(sbuf *b, size_t extra) {
    if (b->n + extra + 1 > b->cap) {
        size_t c = b->cap ? b->cap : 256;
        while (c < b->n + extra + 1) c *= 2;
        b->p = (char *)xrealloc(b->p, c);
        b->cap = c;
    }
}
static REL_UNUSED void sb_add(sbuf *b, const char *s, size_t n) {
    sb_reserve(b, n);
    memcpy(b->p + b->n, s, n);
    b->n += n;
    b->p[b->n] = '\0';
}
static REL_UNUSED void sb_puts(sbuf *b, const char *s) { sb_add(b, s, strlen(s)); }
static REL_UNUSED void sb_printf(sbuf *b, const char *fmt, ...) REL_PRINTF(2, 3);
static REL_UNUSED void sb_printf(sbuf *b, const char *fmt, ...) {
    char tmp[512];
    va_list ap;
    int n;
    va_start(ap, fmt);
    n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n < 0) return;
    if ((size_t)n < sizeof tmp) {
        sb_add(b, tmp, (size_t)n);
    } else {
        char *big = (char *)xmalloc((size_t)n + 1);
        va_start(ap, fmt);
        vsnprintf(big, (size_t)n + 1, fmt, ap);
        va_end(ap);
        sb_add(b, big, (size_t)n);
        free(big);
    }
}
static REL_UNUSED void sb_repeat(sbuf *b, const char *s, size_t times) {
    size_t n = strlen(s), i;
    sb_reserve(b, n * times);
    for (i = 0; i < times; i++) {
        memcpy(b->p + b->n, s, n);
        b->n += n;
    }
    b->p[b->n] = '\0';
}

/* ---- constructors ---- */
static REL_UNUSED jv *jv_new(int t) {
    jv *v = (jv *)xmalloc(sizeof *v);
    memset(v, 0, sizeof *v);
    v->t = t;
    return v;
}
static REL_UNUSED jv *jv_text(int t, const char *s, size_t n) {
    jv *v = jv_new(t);
    v->s = (char *)xmalloc(n + 1);
    memcpy(v->s, s, n);
    v->s[n] = '\0';
    v->slen = n;
    return v;
}
static REL_UNUSED jv *jv_num(const char *text) { return jv_text(J_NUM, text, strlen(text)); }
static REL_UNUSED jv *jv_numf(double x) {
    char t[64];
    snprintf(t, sizeof t, "%.17g", x);
    if (!strpbrk(t, ".eEn")) strcat(t, ".0"); /* keep it a float literal */
    return jv_num(t);
}
static REL_UNUSED jv *jv_int(long long x) {
    char t[32];
    snprintf(t, sizeof t, "%lld", x);
    return jv_num(t);
}
static REL_UNUSED jv *jv_str(const char *s) { return jv_text(J_STR, s, strlen(s)); }
static REL_UNUSED jv *jv_raw(const char *s, size_t n) { return jv_text(J_RAW, s, n); }
static REL_UNUSED jv *jv_bool(int b) {
    jv *v = jv_new(J_BOOL);
    v->b = b;
    return v;
}

static REL_UNUSED void jv_free(jv *v) {
    size_t i;
    if (!v) return;
    for (i = 0; i < v->n; i++) {
        jv_free(v->a[i]);
        if (v->k) free(v->k[i]);
    }
    free(v->a);
    free(v->k);
    free(v->s);
    free(v);
}

static REL_UNUSED jv *jv_clone(const jv *v) {
    jv *c = jv_new(v->t);
    size_t i;
    c->b = v->b;
    if (v->s) {
        c->s = (char *)xmalloc(v->slen + 1);
        memcpy(c->s, v->s, v->slen + 1);
        c->slen = v->slen;
    }
    if (v->n) {
        c->cap = v->n;
        c->n = v->n;
        c->a = (jv **)xmalloc(v->n * sizeof(jv *));
        if (v->t == J_OBJ) c->k = (char **)xmalloc(v->n * sizeof(char *));
        for (i = 0; i < v->n; i++) {
            c->a[i] = jv_clone(v->a[i]);
            if (v->t == J_OBJ) c->k[i] = xstrdup(v->k[i]);
        }
    }
    return c;
}

static REL_UNUSED void jv_grow(jv *v) {
    if (v->n == v->cap) {
        v->cap = v->cap ? 2 * v->cap : 4;
        v->a = (jv **)xrealloc(v->a, v->cap * sizeof(jv *));
        if (v->t == J_OBJ) v->k = (char **)xrealloc(v->k, v->cap * sizeof(char *));
    }
}
static REL_UNUSED void jv_push(jv *arr, jv *x) {
    jv_grow(arr);
    arr->a[arr->n++] = x;
}
/* Append a member (duplicates allowed). */
static REL_UNUSED void jv_add(jv *obj, const char *key, jv *x) {
    jv_grow(obj);
    obj->k[obj->n] = xstrdup(key);
    obj->a[obj->n++] = x;
}
static REL_UNUSED jv *jv_get(const jv *obj, const char *key) {
    size_t i;
    if (!obj || obj->t != J_OBJ) return NULL;
    for (i = 0; i < obj->n; i++)
        if (strcmp(obj->k[i], key) == 0) return obj->a[i];
    return NULL;
}
/* Replace the value of `key` (first occurrence) or add it. */
static REL_UNUSED void jv_put(jv *obj, const char *key, jv *x) {
    size_t i;
    for (i = 0; i < obj->n; i++)
        if (strcmp(obj->k[i], key) == 0) {
            jv_free(obj->a[i]);
            obj->a[i] = x;
            return;
        }
    jv_add(obj, key, x);
}
static REL_UNUSED void jv_remove_at(jv *v, size_t i) {
    jv_free(v->a[i]);
    if (v->t == J_OBJ) free(v->k[i]);
    memmove(v->a + i, v->a + i + 1, (v->n - i - 1) * sizeof(jv *));
    if (v->t == J_OBJ) memmove(v->k + i, v->k + i + 1, (v->n - i - 1) * sizeof(char *));
    v->n--;
}
static REL_UNUSED void jv_insert_at(jv *arr, size_t i, jv *x) {
    jv_grow(arr);
    memmove(arr->a + i + 1, arr->a + i, (arr->n - i) * sizeof(jv *));
    arr->a[i] = x;
    arr->n++;
}
/* Replace node contents in place (x is consumed). */
static REL_UNUSED void jv_replace(jv *v, jv *x) {
    size_t i;
    for (i = 0; i < v->n; i++) {
        jv_free(v->a[i]);
        if (v->k) free(v->k[i]);
    }
    free(v->a);
    free(v->k);
    free(v->s);
    *v = *x;
    free(x);
}
static REL_UNUSED double jv_number(const jv *v) { return v && v->t == J_NUM ? strtod(v->s, NULL) : NAN; }
static REL_UNUSED int jv_is_int(const jv *v) {
    return v && v->t == J_NUM && v->s && !strpbrk(v->s, ".eE") && strlen(v->s) < 18;
}

/* ---- parser (trusted input) ---- */
static const char *jp_ws(const char *p) {
    while (*p == ' ' || *p == '\n' || *p == '\r' || *p == '\t') p++;
    return p;
}
static jv *jp_value(const char **pp, int depth);
static char *jp_string(const char **pp, size_t *len) {
    const char *p = *pp + 1, *s = p;
    char *out;
    while (*p && *p != '"') {
        if (*p == '\\' && p[1]) p++;
        p++;
    }
    if (*p != '"') return NULL;
    *len = (size_t)(p - s);
    out = (char *)xmalloc(*len + 1);
    memcpy(out, s, *len);
    out[*len] = '\0';
    *pp = p + 1;
    return out;
}
static jv *jp_value(const char **pp, int depth) {
    const char *p = jp_ws(*pp);
    jv *v = NULL;
    if (depth > 200) return NULL;
    if (*p == '{' || *p == '[') {
        int obj = *p == '{';
        v = jv_new(obj ? J_OBJ : J_ARR);
        p = jp_ws(p + 1);
        if (*p == (obj ? '}' : ']')) {
            *pp = p + 1;
            return v;
        }
        for (;;) {
            char *key = NULL;
            size_t kl;
            jv *x;
            p = jp_ws(p);
            if (obj) {
                if (*p != '"' || !(key = jp_string(&p, &kl))) break;
                p = jp_ws(p);
                if (*p != ':') {
                    free(key);
                    break;
                }
                p++;
            }
            x = jp_value(&p, depth + 1);
            if (!x) {
                free(key);
                break;
            }
            if (obj) {
                jv_add(v, key, x);
                free(key);
            } else {
                jv_push(v, x);
            }
            p = jp_ws(p);
            if (*p == ',') {
                p++;
                continue;
            }
            if (*p == (obj ? '}' : ']')) {
                *pp = p + 1;
                return v;
            }
            break;
        }
        jv_free(v);
        return NULL;
    }
    if (*p == '"') {
        size_t n;
        char *s = jp_string(&p, &n);
        if (!s) return NULL;
        v = jv_new(J_STR);
        v->s = s;
        v->slen = n;
        *pp = p;
        return v;
    }
    if (strncmp(p, "true", 4) == 0 || strncmp(p, "false", 5) == 0) {
        v = jv_bool(*p == 't');
        *pp = p + (*p == 't' ? 4 : 5);
        return v;
    }
    if (strncmp(p, "null", 4) == 0) {
        *pp = p + 4;
        return jv_new(J_NULL);
    }
    if (*p == '-' || (*p >= '0' && *p <= '9')) {
        const char *s = p;
        while (*p == '-' || *p == '+' || *p == '.' || *p == 'e' || *p == 'E' || (*p >= '0' && *p <= '9')) p++;
        v = jv_text(J_NUM, s, (size_t)(p - s));
        *pp = p;
        return v;
    }
    return NULL;
}
/* Parse a whole document; NULL when it is not (simple, valid) JSON. */
static REL_UNUSED jv *jv_parse(const char *text) {
    const char *p = text;
    jv *v = jp_value(&p, 0);
    if (v && *jp_ws(p) != '\0') {
        jv_free(v);
        return NULL;
    }
    return v;
}

/* ---- serializer ---- */
static void jv_write_rec(const jv *v, sbuf *b, int pretty, int indent) {
    size_t i;
    int k;
    switch (v->t) {
    case J_NULL: sb_puts(b, "null"); break;
    case J_BOOL: sb_puts(b, v->b ? "true" : "false"); break;
    case J_NUM: sb_add(b, v->s, v->slen); break;
    case J_RAW: sb_add(b, v->s, v->slen); break;
    case J_STR:
        sb_add(b, "\"", 1);
        sb_add(b, v->s, v->slen);
        sb_add(b, "\"", 1);
        break;
    case J_ARR:
    case J_OBJ:
        sb_add(b, v->t == J_OBJ ? "{" : "[", 1);
        for (i = 0; i < v->n; i++) {
            if (i) sb_add(b, ",", 1);
            if (pretty) {
                sb_add(b, "\n", 1);
                for (k = 0; k < indent + 2; k++) sb_add(b, " ", 1);
            }
            if (v->t == J_OBJ) {
                sb_add(b, "\"", 1);
                sb_puts(b, v->k[i]);
                sb_add(b, pretty ? "\": " : "\":", pretty ? 3 : 2);
            }
            jv_write_rec(v->a[i], b, pretty, indent + 2);
        }
        if (pretty && v->n) {
            sb_add(b, "\n", 1);
            for (k = 0; k < indent; k++) sb_add(b, " ", 1);
        }
        sb_add(b, v->t == J_OBJ ? "}" : "]", 1);
        break;
    }
}
static REL_UNUSED void jv_write(const jv *v, sbuf *b, int pretty) { jv_write_rec(v, b, pretty, 0); }

/* ---- node enumeration with paths ---- */
typedef struct {
    jv *v;
    jv *parent; /* NULL for the root */
    size_t idx; /* index in parent */
    char path[160];
} jnode;

typedef struct {
    jnode *items;
    size_t n, cap;
} jnodes;

static void jn_collect_rec(jnodes *out, jv *v, jv *parent, size_t idx, const char *path, size_t limit) {
    size_t i;
    jnode *nd;
    if (out->n >= limit) return;
    if (out->n == out->cap) {
        out->cap = out->cap ? 2 * out->cap : 64;
        out->items = (jnode *)xrealloc(out->items, out->cap * sizeof(jnode));
    }
    nd = &out->items[out->n++];
    nd->v = v;
    nd->parent = parent;
    nd->idx = idx;
    snprintf(nd->path, sizeof nd->path, "%s", path);
    if (v->t == J_ARR || v->t == J_OBJ) {
        for (i = 0; i < v->n && out->n < limit; i++) {
            char p[160];
            if (v->t == J_OBJ)
                snprintf(p, sizeof p, "%s%s%.60s", path, path[0] ? "." : "", v->k[i]);
            else
                snprintf(p, sizeof p, "%s[%lu]", path, (unsigned long)i);
            jn_collect_rec(out, v->a[i], v, i, p, limit);
        }
    }
}
static REL_UNUSED void jn_collect(jnodes *out, jv *root, size_t limit) {
    out->n = 0;
    jn_collect_rec(out, root, NULL, 0, "", limit);
}

#endif /* KPS_RELIABILITY_JSON_DOM_H */
