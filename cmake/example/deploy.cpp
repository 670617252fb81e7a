// A C++17 host of kps through the installed wrapper kps.hpp (RAII owners, exceptions, a
// progress lambda). Loads a design, builds its scene, solves for the deployed equilibrium,
// checks it is stable and optionally writes an OBJ.
//   usage: kps_cpp_deploy DESIGN.json [OUT.obj]
#include <kps.hpp>

#include <algorithm>
#include <cstdio>

int main(int argc, char **argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s DESIGN.json [OUT.obj]\n", argv[0]);
        return 2;
    }
    if (kps::version() != kps::header_version) {
        std::fprintf(stderr, "kps: header %u and library %u (%s) disagree\n", kps::header_version, kps::version(),
                     kps_version_string());
        return 1;
    }
    try {
        kps::Scene scene(kps::Design::from_file(argv[1]));
        KpsSceneInfo info = scene.info();
        uint32_t last = 0;
        KpsSolveReport rep = scene.solve(kps::solve_options(), [&](uint32_t it, double, double) {
            last = it;
            return false;  // true would cancel
        });
        std::vector<double> xyz = scene.positions();
        double zmin = xyz.at(2), zmax = xyz.at(2);
        for (std::size_t i = 0; i < info.vertices; ++i) {
            zmin = std::min(zmin, xyz[3 * i + 2]);
            zmax = std::max(zmax, xyz[3 * i + 2]);
        }
        std::printf("kps %s (C++17): %zu vertices, %zu triangles: %s after %u iterations (last callback %u), "
                    "residual %.2e, height %.3f mm, %s\n",
                    kps_version_string(), info.vertices, info.triangles, kps_status_name(rep.status),
                    rep.iterations, last, rep.residual, zmax - zmin, rep.stable ? "stable" : "NOT stable");
        if (!rep.stable) return 1;
        if (argc > 2) {
            scene.write_obj(argv[2]);
            std::printf("wrote %s\n", argv[2]);
        }
    } catch (const kps::Error &e) {
        std::fprintf(stderr, "%s\n", e.what());
        return 1;
    }
    return 0;
}
