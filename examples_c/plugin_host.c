/* A plug-in host that loads libkps at run time, as CAD hosts load plug-ins: dlopen + dlsym,
 * no link-time dependency on libkps (build: cc -std=c11 -Iinclude plugin_host.c -ldl).
 * kps.h is included only for the types and the KPS_VERSION_* macros.
 *
 * Checks that the library's kps_version() is compatible with the header this host was compiled
 * against (same major; for 0.x also the same minor; library patch level not older), loads a
 * design, builds its scene, solves for the deployed equilibrium and writes it as OBJ.
 *
 *   usage: plugin_host [LIBKPS.so [DESIGN.json [OUT.obj]]]   (an empty LIBKPS.so means the default)
 *   defaults: libkps.so.<MAJOR> (found by the dynamic loader: LD_LIBRARY_PATH, ld.so.cache),
 *             designs/disk-cross.json, deployed.obj
 * Exit status: 0 deployed and stable, 1 failure, 2 library cannot be used, 3 version mismatch.
 */
#include <kps.h>

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STR2(x) #x
#define STR(x) STR2(x)
#define KPS_SONAME "libkps.so." STR(KPS_VERSION_MAJOR)

/* The entry points this host uses, resolved by name. */
typedef struct {
    uint32_t (*version)(void);
    const char *(*version_string)(void);
    const char *(*status_name)(int32_t);
    size_t (*last_error_message)(char *, size_t);
    KpsStatus (*design_from_file)(const char *, KpsDesign **);
    KpsStatus (*design_free)(KpsDesign *);
    KpsStatus (*scene_new)(const KpsDesign *, KpsScene **);
    KpsStatus (*scene_free)(KpsScene *);
    KpsStatus (*scene_info)(const KpsScene *, KpsSceneInfo *);
    KpsStatus (*solve_options_default)(KpsSolveOptions *);
    KpsStatus (*scene_solve)(KpsScene *, const KpsSolveOptions *, KpsSolveReport *);
    KpsStatus (*scene_write_obj)(const KpsScene *, const char *);
} KpsApi;

/* dlsym returns void *; ISO C has no conversion to function pointers, POSIX guarantees the
 * representation, so copy the bits. */
static int resolve(void *lib, const char *name, void *fn_ptr, size_t size) {
    void *sym;
    dlerror();
    sym = dlsym(lib, name);
    if (sym == NULL) {
        const char *e = dlerror();
        fprintf(stderr, "plugin_host: missing symbol %s: %s\n", name, e ? e : "(null)");
        return 0;
    }
    memcpy(fn_ptr, &sym, size);
    return 1;
}

#define RESOLVE(lib, api, field) resolve((lib), "kps_" #field, &(api)->field, sizeof (api)->field)

static int load_api(void *lib, KpsApi *api) {
    return RESOLVE(lib, api, version) && RESOLVE(lib, api, version_string) && RESOLVE(lib, api, status_name) &&
           RESOLVE(lib, api, last_error_message) && RESOLVE(lib, api, design_from_file) &&
           RESOLVE(lib, api, design_free) && RESOLVE(lib, api, scene_new) && RESOLVE(lib, api, scene_free) &&
           RESOLVE(lib, api, scene_info) && RESOLVE(lib, api, solve_options_default) &&
           RESOLVE(lib, api, scene_solve) && RESOLVE(lib, api, scene_write_obj);
}

/* Same major version; while the major is 0 also the same minor (0.x minors may break the ABI);
 * the library must not be older than the header. */
static int compatible(uint32_t lib_version) {
    const uint32_t header = KPS_VERSION_MAJOR * 10000u + KPS_VERSION_MINOR * 100u + KPS_VERSION_PATCH;
    const uint32_t major = lib_version / 10000, minor = lib_version / 100 % 100;
    if (major != KPS_VERSION_MAJOR) return 0;
    if (KPS_VERSION_MAJOR == 0 && minor != KPS_VERSION_MINOR) return 0;
    return lib_version >= header;
}

static int fail(const KpsApi *api, const char *what, KpsStatus st) {
    char msg[1024];
    api->last_error_message(msg, sizeof msg);
    fprintf(stderr, "plugin_host: %s failed: %s: %s\n", what, api->status_name(st), msg);
    return 1;
}

static int32_t progress(uint32_t iteration, double residual, double energy, void *user_data) {
    unsigned *calls = (unsigned *)user_data;
    ++*calls;
    if (iteration % 25 == 0) fprintf(stderr, "  iteration %u: residual %.3e, energy %.6g N mm\n", iteration, residual, energy);
    return 0;
}

static int deploy(const KpsApi *api, const char *design_path, const char *obj_path) {
    KpsDesign *design = NULL;
    KpsScene *scene = NULL;
    KpsSceneInfo info;
    KpsSolveOptions opts;
    KpsSolveReport rep;
    unsigned calls = 0;
    int rc = 1;
    KpsStatus st = api->design_from_file(design_path, &design);
    if (st != KPS_OK) return fail(api, "kps_design_from_file", st);
    st = api->scene_new(design, &scene);
    if (st != KPS_OK) { rc = fail(api, "kps_scene_new", st); goto out; }
    st = api->scene_info(scene, &info);
    if (st != KPS_OK) { rc = fail(api, "kps_scene_info", st); goto out; }
    printf("design %s: %zu vertices, %zu triangles, %zu rods, %zu junctions\n", design_path, info.vertices,
           info.triangles, info.rods, info.junctions);
    st = api->solve_options_default(&opts);
    if (st != KPS_OK) { rc = fail(api, "kps_solve_options_default", st); goto out; }
    opts.progress = progress;
    opts.user_data = &calls;
    st = api->scene_solve(scene, &opts, &rep);
    printf("solve: %s after %u iterations (%u progress calls) in %.3f s: residual %.2e, energy %.6g N mm, %s\n",
           api->status_name(st), rep.iterations, calls, rep.seconds, rep.residual, rep.energy,
           rep.stable ? "stable" : "NOT stable");
    if (st != KPS_OK) { rc = fail(api, "kps_scene_solve", st); goto out; }
    st = api->scene_write_obj(scene, obj_path);
    if (st != KPS_OK) { rc = fail(api, "kps_scene_write_obj", st); goto out; }
    printf("wrote %s\n", obj_path);
    rc = rep.stable ? 0 : 1;
out:
    api->scene_free(scene); /* NULL is a no-op */
    api->design_free(design);
    return rc;
}

int main(int argc, char **argv) {
    const char *lib_path = argc > 1 && argv[1][0] != '\0' ? argv[1] : KPS_SONAME;
    const char *design_path = argc > 2 ? argv[2] : "designs/disk-cross.json";
    const char *obj_path = argc > 3 ? argv[3] : "deployed.obj";
    KpsApi api;
    uint32_t v;
    int rc;
    void *lib = dlopen(lib_path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "plugin_host: cannot load %s: %s\n", lib_path, dlerror());
        return 2;
    }
    if (!load_api(lib, &api)) {
        dlclose(lib);
        return 2;
    }
    v = api.version();
    printf("loaded %s: kps %s (%u); header %d.%d.%d\n", lib_path, api.version_string(), v, KPS_VERSION_MAJOR,
           KPS_VERSION_MINOR, KPS_VERSION_PATCH);
    if (!compatible(v)) {
        fprintf(stderr, "plugin_host: library version %s is not compatible with header %d.%d.%d\n",
                api.version_string(), KPS_VERSION_MAJOR, KPS_VERSION_MINOR, KPS_VERSION_PATCH);
        dlclose(lib);
        return 3;
    }
    rc = deploy(&api, design_path, obj_path);
    /* Every handle is freed; unloading the Rust library is then safe. */
    dlclose(lib);
    return rc;
}
