// The C++17 wrapper include/kps.hpp, built with -Wall -Wextra -Werror -Wpedantic: owners,
// exceptions, callbacks (cancel, an exception thrown inside), the queries, modes, an edit and
// the stretch compensation, each checked against what the C API says or a quantity computed
// here.
//   usage: test_cpp <repo-root>
#include <kps.hpp>

#include "check.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace {

std::string root;

std::string path(const char *rel) { return root + "/" + rel; }

void designs_and_errors() {
    g_context = "kps::Design";
    kps::Design d = kps::Design::from_file(path("designs/disk-cross.json"));
    CHECK(static_cast<bool>(d));
    std::string json = d.to_json();
    CHECK(!json.empty() && json.back() == '}');
    kps::Design e = kps::Design::from_json(json);  // round trip
    CHECK(e.parameters() == d.parameters());
    size_t q = d.control_point_count();
    CHECK(q > 0 && 4 * q == d.parameters().size());
    auto [x, y] = d.control_point(0);
    e.set_control_point(0, x + 0.5, y);
    CHECK(std::fabs(e.control_point(0).first - (x + 0.5)) < 1e-12 && e.control_point(0).second == y);
    // Moves transfer ownership; a moved-from owner is empty (freeing nothing twice).
    kps::Design moved = std::move(e);
    CHECK(!e && moved);
    kps::Design c = moved.clone();
    CHECK(c.parameters() == moved.parameters());
    // A failing call throws kps::Error with the status, the function and the message.
    bool threw = false;
    try {
        kps::Design::from_json("{\"kps\": 1,");
    } catch (const kps::Error &err) {
        threw = true;
        CHECK(err.status() == KPS_ERROR_PARSE);
        CHECK(err.function() == "kps_design_from_json");
        CHECK(err.message().find("JSON") != std::string::npos);
        CHECK(std::string(err.what()).find("KPS_ERROR_PARSE") != std::string::npos);
    }
    CHECK(threw);
    threw = false;
    try {
        d.control_point(q);
    } catch (const kps::Error &err) {
        threw = err.status() == KPS_ERROR_INVALID_ARGUMENT;
    }
    CHECK(threw);
}

void scenes_callbacks_and_edits() {
    g_context = "kps::Scene";
    kps::Design d = kps::Design::from_file(path("designs/disk-cross.json"));
    kps::Scene s(d);
    KpsSceneInfo info = s.info();
    // Cancel from the callback: CANCELLED, reported without throwing by try_solve.
    uint32_t calls = 0;
    kps::SolveOutcome cancelled = s.try_solve(kps::solve_options(), [&](uint32_t it, double, double) {
        ++calls;
        return it >= 2;
    });
    CHECK(cancelled.status == KPS_ERROR_CANCELLED && calls == 3);
    // An exception inside the callback cancels the call and is rethrown after it.
    bool rethrown = false;
    try {
        s.solve(kps::solve_options(), [](uint32_t, double, double) -> bool { throw std::logic_error("host"); });
    } catch (const std::logic_error &) {
        rethrown = true;
    }
    CHECK(rethrown);
    // The scene still solves to a stable equilibrium afterwards.
    double last_energy = 0.0;
    KpsSolveReport r = s.solve(kps::solve_options(), [&](uint32_t, double, double e) {
        last_energy = e;
        return false;
    });
    CHECK(r.stable && r.residual <= 1e-9 && last_energy == r.energy);
    // progress_info: a fraction for a bar, never decreasing, 1 at the converged end.
    {
        kps::Scene fresh(d);
        std::vector<double> fr;
        uint32_t phase_end = 99;
        fresh.solve(kps::solve_options(), {}, [&](const KpsProgress &p) {
            fr.push_back(p.fraction);
            phase_end = p.phase;
            return false;
        });
        bool mono = !fr.empty();
        for (size_t i = 1; i < fr.size(); ++i) mono = mono && fr[i] >= fr[i - 1];
        CHECK(mono && fr.back() == 1.0 && phase_end == KPS_PHASE_FINAL);
    }
    std::vector<double> x = s.positions();
    CHECK(x.size() == 3 * info.vertices);
    CHECK(s.layout_positions().size() == 2 * info.vertices);
    std::vector<uint32_t> tri = s.triangles();
    CHECK(tri.size() == 3 * info.triangles);
    uint32_t v0 = s.control_point_vertex(0);
    std::vector<uint32_t> rod0 = s.rod_vertices(0);
    CHECK(!rod0.empty() && v0 < info.vertices);
    CHECK(s.design().parameters() == d.parameters());

    g_context = "kps::Modes";
    kps::Modes m = s.modes(3);
    std::vector<double> sv = m.singular_values();
    CHECK(m.count() == 3 && sv.size() == 3 && sv[0] >= sv[1] && sv[1] >= sv[2] && sv[2] > 0.0);
    CHECK(m.shape(0, info.vertices).size() == 3 * info.vertices);
    // S (column-major, 3V × P) times mode 0's parameter direction is its shape change.
    std::vector<double> S = s.sensitivity();
    std::vector<double> dp = m.parameters(0, info.parameters);
    std::vector<double> dx = m.shape(0, info.vertices);
    double err = 0.0, norm = 0.0;
    for (size_t i = 0; i < 3 * info.vertices; ++i) {
        double v = 0.0;
        for (size_t j = 0; j < info.parameters; ++j) v += S[i + 3 * info.vertices * j] * dp[j];
        err = std::fmax(err, std::fabs(v - dx[i]));
        norm = std::fmax(norm, std::fabs(dx[i]));
    }
    CHECK(norm > 0.0 && err <= 1e-8 * norm);

    g_context = "kps::Edit";
    kps::Edit e(s);
    std::vector<uint32_t> goal_v{v0};
    std::vector<double> goal{x[3 * v0], x[3 * v0 + 1], x[3 * v0 + 2] + 1.0};
    e.set_goal(goal_v, goal, {1.0});
    auto [x_star, tr] = e.target();
    CHECK(x_star.size() == 3 * info.vertices && std::fabs(tr.initial_error - 1.0) < 1e-9);
    CHECK(e.target_parameters().size() == info.parameters);
    s.write_obj("cpp_target.obj", x_star);  // the mesh at the target's positions
    s.write_obj_solids("cpp_solids.obj");
    s.write_stl("cpp_solids.stl");
    bool short_refused = false;
    try {
        s.write_obj("cpp_target.obj", std::vector<double>(3));
    } catch (const kps::Error &err) {
        short_refused = err.status() == KPS_ERROR_BUFFER_TOO_SMALL;
    }
    CHECK(short_refused);
    KpsResultOptions o = kps::result_options();
    o.max_iterations = 10;
    uint32_t sqp = 0;
    kps::ResultOutcome res = e.try_result(o, [&](uint32_t, double) {
        ++sqp;
        return false;
    });
    std::vector<double> x1 = s.positions();
    double after = std::sqrt(std::pow(goal[0] - x1[3 * v0], 2) + std::pow(goal[1] - x1[3 * v0 + 1], 2) +
                             std::pow(goal[2] - x1[3 * v0 + 2], 2));
    CHECK(sqp >= 1 && res.report.status == res.status);
    CHECK(std::fabs(res.report.goal_distance_after - after) <= 1e-9 && after <= 1.0);
    CHECK(res.ok() || !res.message.empty());
    bool threw = false;
    try {
        e.set_goal({v0}, {0.0}, {1.0});
    } catch (const kps::Error &err) {
        threw = err.status() == KPS_ERROR_INVALID_ARGUMENT;
    }
    CHECK(threw);
    printf("C++ wrapper: %zu vertices, solve %u iterations, edit result %s: goal 1.000 -> %.4f mm\n", info.vertices,
           r.iterations, kps_status_name(res.status), after);
}

void compensation() {
    g_context = "kps::Scene::compensate_stretch";
    kps::Scene s(kps::Design::from_file(path("designs/disk-cross.json")));
    s.solve();
    auto [c, rep] = s.compensate_stretch(1.36);
    CHECK(static_cast<bool>(c) && rep.status == KPS_OK);
    CHECK(rep.resolved_compensated <= rep.resolved_uncompensated);
    CHECK(c.to_json().find("\"stretch\": 1.36") != std::string::npos);
}

void states() {
    g_context = "kps::Scene::find_states";
    kps::Scene s(kps::Design::from_file(path("designs/elastica.json")));
    s.solve();
    KpsStateSearchOptions o = kps::state_search_options();
    o.probes = 2;
    KpsStateSearchReport rep = s.find_states(o);
    // The pinned elastica has one stable shape (it turns freely about its pins' line).
    CHECK(rep.probes == 2 && rep.solved == 2 && rep.current == 2 && rep.states == 0);
    bool threw = false;
    try {
        s.found_state(0);
    } catch (const kps::Error &err) {
        threw = err.status() == KPS_ERROR_INVALID_ARGUMENT;
    }
    CHECK(threw);
}

}  // namespace

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s <repo-root>\n", argv[0]);
        return 2;
    }
    root = argv[1];
    CHECK(kps::version() == kps::header_version);
    try {
        designs_and_errors();
        scenes_callbacks_and_edits();
        compensation();
        states();
    } catch (const std::exception &ex) {
        fprintf(stderr, "uncaught: %s\n", ex.what());
        CHECK(false);
    }
    return check_summary();
}
