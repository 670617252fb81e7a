/*
 * Small self-contained output helpers shared by the C examples: OBJ writing (triangles + rod
 * polylines), a PNG encoder (stored deflate blocks, no zlib needed), a z-buffered triangle
 * rasterizer with an oblique view and a 3x5 pixel font for labels. Header-only (static
 * functions); include after kps.h.
 */
#ifndef KPS_EXAMPLES_RENDER_H
#define KPS_EXAMPLES_RENDER_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Each program uses some of these helpers: the others must not warn (-Wunused-function). */
#if defined(__GNUC__) || defined(__clang__)
#define RENDER_UNUSED __attribute__((unused))
#else
#define RENDER_UNUSED
#endif

static RENDER_UNUSED void *xmalloc(size_t n) {
    void *p = malloc(n ? n : 1);
    if (!p) {
        fprintf(stderr, "out of memory\n");
        exit(3);
    }
    return p;
}

/* ---- OBJ ------------------------------------------------------------------------------------ */

static RENDER_UNUSED int write_obj(const char *path, const double *x, size_t nv, const uint32_t *tri, size_t nt,
                     KpsScene *s, size_t rods) {
    FILE *f = fopen(path, "w");
    size_t i, r;
    if (!f) {
        fprintf(stderr, "cannot write %s\n", path);
        return 1;
    }
    fprintf(f, "# kps design-space mode shape\n");
    for (i = 0; i < nv; i++) fprintf(f, "v %.9g %.9g %.9g\n", x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    for (i = 0; i < nt; i++) fprintf(f, "f %u %u %u\n", tri[3 * i] + 1, tri[3 * i + 1] + 1, tri[3 * i + 2] + 1);
    for (r = 0; r < rods; r++) {
        size_t n = 0, k;
        uint32_t *idx;
        if (kps_scene_rod_vertices(s, r, NULL, 0, &n) != KPS_OK || n < 2) continue;
        idx = (uint32_t *)xmalloc(n * sizeof *idx);
        if (kps_scene_rod_vertices(s, r, idx, n, &n) == KPS_OK) {
            fprintf(f, "l");
            for (k = 0; k < n; k++) fprintf(f, " %u", idx[k] + 1);
            fprintf(f, "\n");
        }
        free(idx);
    }
    fclose(f);
    return 0;
}

/* ---- PNG (stored deflate) -------------------------------------------------------------------- */

static uint32_t crc_table[256];

static RENDER_UNUSED void crc_init(void) {
    uint32_t n, c;
    int k;
    for (n = 0; n < 256; n++) {
        c = n;
        for (k = 0; k < 8; k++) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        crc_table[n] = c;
    }
}

static RENDER_UNUSED uint32_t crc(uint32_t c, const unsigned char *b, size_t n) {
    size_t i;
    for (i = 0; i < n; i++) c = crc_table[(c ^ b[i]) & 0xFF] ^ (c >> 8);
    return c;
}

static RENDER_UNUSED void put32(unsigned char *p, uint32_t v) {
    p[0] = (unsigned char)(v >> 24);
    p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8);
    p[3] = (unsigned char)v;
}

static RENDER_UNUSED void chunk(FILE *f, const char *type, const unsigned char *data, size_t n) {
    unsigned char h[8];
    uint32_t c;
    put32(h, (uint32_t)n);
    memcpy(h + 4, type, 4);
    fwrite(h, 1, 8, f);
    if (n) fwrite(data, 1, n, f);
    c = crc(0xFFFFFFFFu, h + 4, 4);
    c = crc(c, data, n) ^ 0xFFFFFFFFu;
    put32(h, c);
    fwrite(h, 1, 4, f);
}

static RENDER_UNUSED int write_png(const char *path, const unsigned char *rgb, int w, int h) {
    size_t raw_n = (size_t)h * (size_t)(3 * w + 1), nblocks = (raw_n + 65534) / 65535, i, o = 0;
    size_t z_n = 2 + raw_n + 5 * nblocks + 4;
    unsigned char *raw = (unsigned char *)xmalloc(raw_n), *z = (unsigned char *)xmalloc(z_n), ihdr[13];
    uint32_t a = 1, b = 0;
    int y;
    FILE *f = fopen(path, "wb");
    if (!f) {
        fprintf(stderr, "cannot write %s\n", path);
        return 1;
    }
    for (y = 0; y < h; y++) {
        raw[(size_t)y * (3 * w + 1)] = 0; /* filter: none */
        memcpy(raw + (size_t)y * (3 * w + 1) + 1, rgb + (size_t)y * 3 * w, (size_t)3 * w);
    }
    z[o++] = 0x78;
    z[o++] = 0x01;
    for (i = 0; i < nblocks; i++) {
        size_t len = raw_n - i * 65535 < 65535 ? raw_n - i * 65535 : 65535;
        z[o++] = (unsigned char)(i + 1 == nblocks);
        z[o++] = (unsigned char)(len & 0xFF);
        z[o++] = (unsigned char)(len >> 8);
        z[o++] = (unsigned char)(~len & 0xFF);
        z[o++] = (unsigned char)((~len >> 8) & 0xFF);
        memcpy(z + o, raw + i * 65535, len);
        o += len;
    }
    for (i = 0; i < raw_n; i++) {
        a = (a + raw[i]) % 65521u;
        b = (b + a) % 65521u;
    }
    put32(z + o, (b << 16) | a);
    o += 4;
    fwrite("\x89PNG\r\n\x1a\n", 1, 8, f);
    put32(ihdr, (uint32_t)w);
    put32(ihdr + 4, (uint32_t)h);
    ihdr[8] = 8;  /* bit depth */
    ihdr[9] = 2;  /* RGB */
    ihdr[10] = 0;
    ihdr[11] = 0;
    ihdr[12] = 0;
    chunk(f, "IHDR", ihdr, 13);
    chunk(f, "IDAT", z, o);
    chunk(f, "IEND", NULL, 0);
    fclose(f);
    free(raw);
    free(z);
    return 0;
}

/* ---- a tiny z-buffered rasterizer ----------------------------------------------------------- */

typedef struct {
    unsigned char *rgb;
    float *depth;
    int w, h, x0; /* panel origin in a strip of width w */
    int pw;
} Canvas;

/* Oblique view: rotate about z by 30°, tilt by 55°; returns screen (u, v) and depth d. */
static RENDER_UNUSED void project(const double *p, const double *c, double scale, int pw, int ph, double *u, double *v,
                    double *d) {
    const double az = 0.5235987756, el = 0.9599310886;
    double x = p[0] - c[0], y = p[1] - c[1], z = p[2] - c[2];
    double xr = cos(az) * x - sin(az) * y, yr = sin(az) * x + cos(az) * y;
    double yv = cos(el) * yr - sin(el) * z, zv = sin(el) * yr + cos(el) * z;
    *u = 0.5 * pw + scale * xr;
    *v = 0.5 * ph - scale * zv;
    *d = yv;
}

static RENDER_UNUSED void colormap(double t, double shade, unsigned char *out) {
    /* blue → white → red */
    double r, g, b;
    if (t < 0) t = 0;
    if (t > 1) t = 1;
    if (t < 0.5) {
        r = 0.2 + 1.6 * t;
        g = 0.3 + 1.4 * t;
        b = 0.9 + 0.2 * t;
    } else {
        r = 1.0;
        g = 1.0 - 1.4 * (t - 0.5);
        b = 1.0 - 1.6 * (t - 0.5);
    }
    out[0] = (unsigned char)(255.0 * fmin(1.0, r * shade));
    out[1] = (unsigned char)(255.0 * fmin(1.0, g * shade));
    out[2] = (unsigned char)(255.0 * fmin(1.0, b * shade));
}

static RENDER_UNUSED void fill_triangle(Canvas *cv, const double *su, const double *sv, const double *sd, const double *col,
                          double shade) {
    int minx = (int)floor(fmin(su[0], fmin(su[1], su[2]))), maxx = (int)ceil(fmax(su[0], fmax(su[1], su[2])));
    int miny = (int)floor(fmin(sv[0], fmin(sv[1], sv[2]))), maxy = (int)ceil(fmax(sv[0], fmax(sv[1], sv[2])));
    double area = (su[1] - su[0]) * (sv[2] - sv[0]) - (su[2] - su[0]) * (sv[1] - sv[0]);
    int x, y;
    if (fabs(area) < 1e-12) return;
    if (minx < 0) minx = 0;
    if (miny < 0) miny = 0;
    if (maxx >= cv->pw) maxx = cv->pw - 1;
    if (maxy >= cv->h) maxy = cv->h - 1;
    for (y = miny; y <= maxy; y++)
        for (x = minx; x <= maxx; x++) {
            double px = x + 0.5, py = y + 0.5;
            double l0 = ((su[1] - px) * (sv[2] - py) - (su[2] - px) * (sv[1] - py)) / area;
            double l1 = ((su[2] - px) * (sv[0] - py) - (su[0] - px) * (sv[2] - py)) / area;
            double l2 = 1.0 - l0 - l1, dd;
            size_t k;
            if (l0 < 0 || l1 < 0 || l2 < 0) continue;
            dd = l0 * sd[0] + l1 * sd[1] + l2 * sd[2];
            k = (size_t)y * cv->w + (size_t)(cv->x0 + x);
            if (dd >= cv->depth[k]) continue;
            cv->depth[k] = (float)dd;
            colormap(l0 * col[0] + l1 * col[1] + l2 * col[2], shade, cv->rgb + 3 * k);
        }
}

static RENDER_UNUSED void draw_line(Canvas *cv, double u0, double v0, double d0, double u1, double v1, double d1) {
    int n = (int)ceil(fmax(fabs(u1 - u0), fabs(v1 - v0))) + 1, i, dx, dy;
    for (i = 0; i <= n; i++) {
        double t = (double)i / n, u = u0 + t * (u1 - u0), v = v0 + t * (v1 - v0), d = d0 + t * (d1 - d0) - 1e-3;
        for (dy = -1; dy <= 1; dy++)
            for (dx = -1; dx <= 1; dx++) {
                int x = (int)u + dx, y = (int)v + dy;
                size_t k;
                if (x < 0 || y < 0 || x >= cv->pw || y >= cv->h) continue;
                k = (size_t)y * cv->w + (size_t)(cv->x0 + x);
                if (d > cv->depth[k] + 1e-9 && cv->depth[k] < 1e30f) continue;
                cv->depth[k] = (float)d;
                cv->rgb[3 * k] = 30;
                cv->rgb[3 * k + 1] = 30;
                cv->rgb[3 * k + 2] = 30;
            }
    }
}


/* Render positions y (3 per vertex) into panel `panel` of the canvas: triangles shaded and
   coloured by col[v] ∈ [0, 1], rods drawn as dark lines. c/scale: view centre and pixels/mm. */
static RENDER_UNUSED int render_panel(Canvas *cv, int panel, const double *y, const double *col, const uint32_t *tri,
                        size_t nt, KpsScene *s, size_t rods, const double *c, double scale) {
    size_t t, q;
    cv->x0 = panel * cv->pw;
    for (t = 0; t < nt; t++) {
        double su[3], sv[3], sd[3], cc[3], e1[3], e2[3], nrm[3], nn, shade;
        for (q = 0; q < 3; q++) {
            project(y + 3 * tri[3 * t + q], c, scale, cv->pw, cv->h, &su[q], &sv[q], &sd[q]);
            cc[q] = col[tri[3 * t + q]];
        }
        for (q = 0; q < 3; q++) {
            e1[q] = y[3 * tri[3 * t + 1] + q] - y[3 * tri[3 * t] + q];
            e2[q] = y[3 * tri[3 * t + 2] + q] - y[3 * tri[3 * t] + q];
        }
        nrm[0] = e1[1] * e2[2] - e1[2] * e2[1];
        nrm[1] = e1[2] * e2[0] - e1[0] * e2[2];
        nrm[2] = e1[0] * e2[1] - e1[1] * e2[0];
        nn = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
        shade = nn > 0 ? 0.45 + 0.55 * fabs(0.3 * nrm[0] - 0.4 * nrm[1] + 0.87 * nrm[2]) / nn : 1.0;
        fill_triangle(cv, su, sv, sd, cc, shade);
    }
    for (t = 0; t < rods; t++) {
        size_t n = 0, e;
        uint32_t *idx;
        if (kps_scene_rod_vertices(s, t, NULL, 0, &n) != KPS_OK || n < 2) continue;
        idx = (uint32_t *)xmalloc(n * sizeof *idx);
        if (kps_scene_rod_vertices(s, t, idx, n, &n) != KPS_OK) {
            free(idx);
            return 1;
        }
        for (e = 0; e + 1 < n; e++) {
            double u0, v0, d0, u1, v1, d1;
            project(y + 3 * idx[e], c, scale, cv->pw, cv->h, &u0, &v0, &d0);
            project(y + 3 * idx[e + 1], c, scale, cv->pw, cv->h, &u1, &v1, &d1);
            draw_line(cv, u0, v0, d0, u1, v1, d1);
        }
        free(idx);
    }
    return 0;
}

static RENDER_UNUSED Canvas canvas_new(int panels, int pw, int ph) {
    Canvas cv;
    size_t i;
    cv.w = pw * panels;
    cv.h = ph;
    cv.pw = pw;
    cv.x0 = 0;
    cv.rgb = (unsigned char *)xmalloc((size_t)cv.w * cv.h * 3);
    cv.depth = (float *)xmalloc((size_t)cv.w * cv.h * sizeof(float));
    memset(cv.rgb, 245, (size_t)cv.w * cv.h * 3);
    for (i = 0; i < (size_t)cv.w * cv.h; i++) cv.depth[i] = 1e30f;
    crc_init();
    return cv;
}

/* ---- labels: a 3×5 pixel font (upper case, digits, a little punctuation) -------------------- */

/* One glyph: 5 rows of 3 bits (the top row in the high bits, the left column in each row's high
   bit). Lower-case letters are drawn as upper case; characters without a glyph as a space. */
static RENDER_UNUSED uint16_t glyph(char ch) {
    static const char *const keys = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ.,-:/()%=+_";
    static const uint16_t rows[] = {
        /* 0-9 */
        0x7B6F, 0x2C97, 0x73E7, 0x73CF, 0x5BC9, 0x79CF, 0x79EF, 0x7249, 0x7BEF, 0x7BCF,
        /* A-Z */
        0x2BED, 0x6BAE, 0x3923, 0x6B6E, 0x79A7, 0x79A4, 0x396B, 0x5BED, 0x7497, 0x126A, 0x5BAD, 0x4927,
        0x5FED, 0x6B6D, 0x2B6A, 0x6BA4, 0x2B73, 0x6BAD, 0x388E, 0x7492, 0x5B6F, 0x5B6A, 0x5BFD, 0x5AAD,
        0x5A92, 0x72A7,
        /* . , - : / ( ) % = + _ */
        0x0002, 0x0014, 0x01C0, 0x0410, 0x12A4, 0x1491, 0x4494, 0x52A5, 0x0E38, 0x05D0, 0x0007};
    const char *p;
    if (ch >= 'a' && ch <= 'z') ch = (char)(ch - 'a' + 'A');
    p = ch ? strchr(keys, ch) : NULL;
    return p ? rows[p - keys] : 0;
}

/* Draw `text` with its top-left corner at pixel (x, y) of the whole canvas, each font pixel a
   `px`-square, in dark grey. Returns the x after the last character. */
static RENDER_UNUSED int draw_text(Canvas *cv, int x, int y, int px, const char *text) {
    for (; *text; text++, x += 4 * px) {
        uint16_t g = glyph(*text);
        int r, c, dx, dy;
        for (r = 0; r < 5; r++)
            for (c = 0; c < 3; c++) {
                if (!((g >> (3 * (4 - r) + (2 - c))) & 1)) continue;
                for (dy = 0; dy < px; dy++)
                    for (dx = 0; dx < px; dx++) {
                        int u = x + c * px + dx, v = y + r * px + dy;
                        unsigned char *o;
                        if (u < 0 || v < 0 || u >= cv->w || v >= cv->h) continue;
                        o = cv->rgb + 3 * ((size_t)v * cv->w + (size_t)u);
                        o[0] = o[1] = o[2] = 40;
                    }
            }
    }
    return x;
}

#endif
