// A C++17 host of the kps C API: RAII ownership of the handles, exceptions for errors.
// Loads a design, builds its scene, solves for the deployed equilibrium, checks it is stable
// and optionally writes an OBJ.
//   usage: kps_cpp_deploy DESIGN.json [OUT.obj]
#include <kps.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

struct Error : std::runtime_error {
    KpsStatus status;
    Error(const char *what, KpsStatus st) : std::runtime_error(message(what, st)), status(st) {}
    static std::string message(const char *what, KpsStatus st) {
        std::string msg(kps_last_error_message(nullptr, 0), '\0');  // size includes the NUL
        kps_last_error_message(msg.data(), msg.size());
        if (!msg.empty()) msg.pop_back();
        return std::string(what) + ": " + kps_status_name(st) + ": " + msg;
    }
};

void check(KpsStatus st, const char *what) {
    if (st != KPS_OK) throw Error(what, st);
}

struct DesignFree { void operator()(KpsDesign *d) const { kps_design_free(d); } };
struct SceneFree { void operator()(KpsScene *s) const { kps_scene_free(s); } };
using Design = std::unique_ptr<KpsDesign, DesignFree>;
using Scene = std::unique_ptr<KpsScene, SceneFree>;

Design load(const std::string &path) {
    KpsDesign *d = nullptr;
    check(kps_design_from_file(path.c_str(), &d), "kps_design_from_file");
    return Design(d);
}

Scene make_scene(const Design &d) {
    KpsScene *s = nullptr;
    check(kps_scene_new(d.get(), &s), "kps_scene_new");
    return Scene(s);
}

}  // namespace

int main(int argc, char **argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s DESIGN.json [OUT.obj]\n", argv[0]);
        return 2;
    }
    constexpr uint32_t header_version = KPS_VERSION_MAJOR * 10000 + KPS_VERSION_MINOR * 100 + KPS_VERSION_PATCH;
    if (kps_version() != header_version) {
        std::fprintf(stderr, "kps: header %u and library %u (%s) disagree\n", header_version, kps_version(),
                     kps_version_string());
        return 1;
    }
    try {
        Design design = load(argv[1]);
        Scene scene = make_scene(design);
        KpsSceneInfo info{};
        check(kps_scene_info(scene.get(), &info), "kps_scene_info");

        KpsSolveOptions opts{};
        check(kps_solve_options_default(&opts), "kps_solve_options_default");
        KpsSolveReport rep{};
        check(kps_scene_solve(scene.get(), &opts, &rep), "kps_scene_solve");

        std::vector<double> xyz(3 * info.vertices);
        check(kps_scene_positions(scene.get(), xyz.data(), xyz.size()), "kps_scene_positions");
        double zmin = xyz.at(2), zmax = xyz.at(2);
        for (std::size_t i = 0; i < info.vertices; ++i) {
            zmin = std::min(zmin, xyz[3 * i + 2]);
            zmax = std::max(zmax, xyz[3 * i + 2]);
        }
        std::printf("kps %s (C++17): %zu vertices, %zu triangles: %s after %u iterations, residual %.2e, "
                    "height %.3f mm, %s\n",
                    kps_version_string(), info.vertices, info.triangles, kps_status_name(rep.status),
                    rep.iterations, rep.residual, zmax - zmin, rep.stable ? "stable" : "NOT stable");
        if (!rep.stable) return 1;
        if (argc > 2) {
            check(kps_scene_write_obj(scene.get(), argv[2]), "kps_scene_write_obj");
            std::printf("wrote %s\n", argv[2]);
        }
    } catch (const Error &e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
    return 0;
}
