/*
 * Determinism across processes: solve a bundled design (default designs/disk-cross.json) from a
 * fresh scene and print a hash of the positions (FNV-1a over the IEEE-754 bytes), the iteration
 * count and the bits of the energy and residual. tests/reliability.rs runs it as separate processes
 * (different environments, heap layouts and address-space randomization, with and without
 * AddressSanitizer) and compares the lines. With a second argument "twice" it also solves a second
 * scene in the same process and checks the two agree bitwise.
 *
 * Usage: solve_hash <repo-root> [design.json] [twice]
 * Output: "solve_hash <design> vertices <V> iterations <N> energy <hex> residual <hex> positions <hex>"
 */
#include "common.h"

static int solve_once(const char *name, char *line, size_t cap, double **xyz_out, size_t *V_out) {
    KpsScene *s = new_scene(name);
    KpsSolveReport r;
    KpsStatus st;
    double *xyz;
    size_t V = 0;
    uint64_t eb, rb;
    if (!s) return 0;
    st = kps_scene_solve(s, NULL, &r);
    if (st != KPS_OK) {
        fprintf(stderr, "solve of %s returned %s: %s\n", name, kps_status_name(st), last_message());
        kps_scene_free(s);
        return 0;
    }
    xyz = positions_quiet(s, &V);
    kps_scene_free(s);
    if (!xyz) return 0;
    memcpy(&eb, &r.energy, sizeof eb);
    memcpy(&rb, &r.residual, sizeof rb);
    snprintf(line, cap, "solve_hash %s vertices %lu iterations %u energy %016llx residual %016llx positions %016llx", name,
             (unsigned long)V, (unsigned)r.iterations, (unsigned long long)eb, (unsigned long long)rb,
             (unsigned long long)positions_hash(xyz, 3 * V));
    *xyz_out = xyz;
    *V_out = V;
    return 1;
}

int main(int argc, char **argv) {
    const char *name = argc > 2 ? argv[2] : "disk-cross.json";
    char a[512], b[512];
    double *xa = NULL, *xb = NULL;
    size_t Va = 0, Vb = 0;
    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root> [design.json] [twice]\n", argv[0]);
        return 2;
    }
    g_root = argv[1];
    if (!solve_once(name, a, sizeof a, &xa, &Va)) return 1;
    printf("%s\n", a);
    if (argc > 3 && strcmp(argv[3], "twice") == 0) {
        if (!solve_once(name, b, sizeof b, &xb, &Vb)) return 1;
        if (strcmp(a, b) != 0 || Va != Vb || memcmp(xa, xb, 3 * Va * sizeof(double)) != 0) {
            fprintf(stderr, "two solves in one process differ:\n  %s\n  %s\n", a, b);
            return 1;
        }
        printf("in-process repeat: identical\n");
    }
    free(xa);
    free(xb);
    return 0;
}
