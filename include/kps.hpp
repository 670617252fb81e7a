// kps.hpp — header-only C++17 wrapper of the kps C API (include/kps.h).
//
// Owners are move-only (Design, Scene, Modes, Edit) and free their handle on destruction; a
// failing call throws kps::Error carrying the status, the C function and the library's
// message. Callbacks are std::function (return true to cancel); an exception thrown by a
// callback cancels the call and is rethrown after it returns, so no exception crosses the
// C library. Arrays are std::vector, 3 doubles per vertex as in the C API.
//
//   kps::Design d = kps::Design::from_file("designs/disk-cross.json");
//   kps::Scene s(d);
//   KpsSolveReport r = s.solve();
//   std::vector<double> xyz = s.positions();
//
// An Edit refers to its Scene (as in the C API): keep the scene alive while the edit is used.
#ifndef KPS_HPP
#define KPS_HPP

#include <kps.h>

#include <cstdint>
#include <exception>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace kps {

// A failed kps call: status(), function() and the library's message in what().
class Error : public std::runtime_error {
  public:
    Error(KpsStatus status, std::string function, const std::string &message)
        : std::runtime_error(function + ": " + kps_status_name(status) + ": " + message),
          status_(status), function_(std::move(function)), message_(message) {}
    KpsStatus status() const noexcept { return status_; }
    const std::string &function() const noexcept { return function_; }
    // The library's message alone (what() also names the function and the status).
    const std::string &message() const noexcept { return message_; }

  private:
    KpsStatus status_;
    std::string function_;
    std::string message_;
};

// This thread's last error message.
inline std::string last_error_message() {
    std::string msg(kps_last_error_message(nullptr, 0), '\0');  // the size counts the NUL
    if (msg.empty()) return msg;
    kps_last_error_message(msg.data(), msg.size());
    msg.pop_back();
    return msg;
}

// Throw kps::Error unless `st` is KPS_OK.
inline void check(KpsStatus st, const char *function) {
    if (st != KPS_OK) throw Error(st, function, last_error_message());
}

// The library's version as MAJOR*10000 + MINOR*100 + PATCH, and the header's.
inline uint32_t version() { return kps_version(); }
constexpr uint32_t header_version = KPS_VERSION_MAJOR * 10000 + KPS_VERSION_MINOR * 100 + KPS_VERSION_PATCH;

// Solve progress: (iteration, residual, energy) → true cancels.
using SolveProgress = std::function<bool(uint32_t, double, double)>;
// Result progress: (iteration, objective) → true cancels.
using ResultProgress = std::function<bool(uint32_t, double)>;
// Solve progress with the phase and a fraction-done estimate (KpsProgress) → true cancels.
using SolveProgressInfo = std::function<bool(const KpsProgress &)>;

namespace detail {

template <class F> struct Callback {
    F *fn;
    std::exception_ptr error;
};

// Both solve callbacks share `user_data`: one struct holds either.
struct SolveCallbacks {
    const SolveProgress *plain;
    const SolveProgressInfo *info;
    std::exception_ptr error;
};

inline int32_t solve_plain_trampoline(uint32_t it, double residual, double energy, void *user) {
    auto *cb = static_cast<SolveCallbacks *>(user);
    if (cb->error) return 1;
    try {
        return (*cb->plain)(it, residual, energy) ? 1 : 0;
    } catch (...) {
        cb->error = std::current_exception();
        return 1;
    }
}

inline int32_t solve_info_trampoline(const KpsProgress *p, void *user) {
    auto *cb = static_cast<SolveCallbacks *>(user);
    if (cb->error) return 1;
    try {
        return (*cb->info)(*p) ? 1 : 0;
    } catch (...) {
        cb->error = std::current_exception();
        return 1;
    }
}

inline int32_t result_trampoline(uint32_t it, double objective, void *user) {
    auto *cb = static_cast<Callback<ResultProgress> *>(user);
    try {
        return (*cb->fn)(it, objective) ? 1 : 0;
    } catch (...) {
        cb->error = std::current_exception();
        return 1;
    }
}

// Move-only owner of a C handle freed by `Free`.
template <class T, KpsStatus (*Free)(T *)> class Handle {
  public:
    Handle() = default;
    explicit Handle(T *p) noexcept : p_(p) {}
    Handle(const Handle &) = delete;
    Handle &operator=(const Handle &) = delete;
    Handle(Handle &&o) noexcept : p_(std::exchange(o.p_, nullptr)) {}
    Handle &operator=(Handle &&o) noexcept {
        if (this != &o) {
            reset();
            p_ = std::exchange(o.p_, nullptr);
        }
        return *this;
    }
    ~Handle() { reset(); }
    T *get() const noexcept { return p_; }
    explicit operator bool() const noexcept { return p_ != nullptr; }
    // Give up ownership (the caller frees the handle with the C API).
    T *release() noexcept { return std::exchange(p_, nullptr); }

  protected:
    void reset() noexcept {
        if (p_) Free(p_);
        p_ = nullptr;
    }
    T *p_ = nullptr;
};

}  // namespace detail

// Default options (the C defaults).
inline KpsSolveOptions solve_options() {
    KpsSolveOptions o{};
    check(kps_solve_options_default(&o), "kps_solve_options_default");
    return o;
}
inline KpsStateSearchOptions state_search_options() {
    KpsStateSearchOptions o{};
    check(kps_state_search_options_default(&o), "kps_state_search_options_default");
    return o;
}
inline KpsResultOptions result_options() {
    KpsResultOptions o{};
    check(kps_result_options_default(&o), "kps_result_options_default");
    return o;
}
inline KpsPrintOptions print_options() {
    KpsPrintOptions o{};
    check(kps_print_options_default(&o), "kps_print_options_default");
    return o;
}

// A design (control points, rods, widths, materials, fabric; docs/DESIGN_FORMAT.md).
class Design : public detail::Handle<KpsDesign, kps_design_free> {
  public:
    using Handle::Handle;
    static Design from_file(const std::string &path) {
        KpsDesign *d = nullptr;
        check(kps_design_from_file(path.c_str(), &d), "kps_design_from_file");
        return Design(d);
    }
    static Design from_json(std::string_view json) {
        KpsDesign *d = nullptr;
        check(kps_design_from_json(json.data(), json.size(), &d), "kps_design_from_json");
        return Design(d);
    }
    std::string to_json() const {
        size_t len = 0;
        check(kps_design_to_json(p_, nullptr, 0, &len), "kps_design_to_json");
        std::string s(len, '\0');
        check(kps_design_to_json(p_, s.data(), s.size(), &len), "kps_design_to_json");
        s.resize(len > 0 ? len - 1 : 0);  // drop the NUL
        return s;
    }
    Design clone() const {
        KpsDesign *d = nullptr;
        check(kps_design_clone(p_, &d), "kps_design_clone");
        return Design(d);
    }
    // p = (q₁x, q₁y, …, w_n…, w_b…): 4 per control point.
    std::vector<double> parameters() const {
        size_t n = 0;
        check(kps_design_parameter_count(p_, &n), "kps_design_parameter_count");
        std::vector<double> p(n);
        check(kps_design_get_parameters(p_, p.data(), n), "kps_design_get_parameters");
        return p;
    }
    void set_parameters(const std::vector<double> &p) {
        check(kps_design_set_parameters(p_, p.data(), p.size()), "kps_design_set_parameters");
    }
    size_t control_point_count() const {
        size_t n = 0;
        check(kps_design_control_point_count(p_, &n), "kps_design_control_point_count");
        return n;
    }
    // Control point i in the layout (mm).
    std::pair<double, double> control_point(size_t i) const {
        double xy[2] = {0.0, 0.0};
        check(kps_design_get_control_point(p_, i, xy), "kps_design_get_control_point");
        return {xy[0], xy[1]};
    }
    // Move control point i (validated: on error the design is unchanged).
    void set_control_point(size_t i, double x, double y) {
        check(kps_design_set_control_point(p_, i, x, y), "kps_design_set_control_point");
    }
    void set_stretch(double s) { check(kps_design_set_stretch(p_, s), "kps_design_set_stretch"); }
    void set_rod_ghost(size_t rod, bool ghost) { check(kps_design_set_rod_ghost(p_, rod, ghost), "kps_design_set_rod_ghost"); }
    void set_split(size_t point, bool split) { check(kps_design_set_split(p_, point, split), "kps_design_set_split"); }
    size_t insert_control_point(size_t rod, double t) {
        size_t out = 0;
        check(kps_design_insert_control_point(p_, rod, t, &out), "kps_design_insert_control_point");
        return out;
    }
    size_t split_rod(size_t rod, double t) {
        size_t out = 0;
        check(kps_design_split_rod(p_, rod, t, &out), "kps_design_split_rod");
        return out;
    }
    void remove_control_point(size_t point) { check(kps_design_remove_control_point(p_, point), "kps_design_remove_control_point"); }
    size_t add_rod(const std::vector<KpsRodPoint> &points, bool closed) {
        size_t out = 0;
        check(kps_design_add_rod(p_, points.data(), points.size(), closed, &out), "kps_design_add_rod");
        return out;
    }
    void remove_rod(size_t rod) { check(kps_design_remove_rod(p_, rod), "kps_design_remove_rod"); }
};

// Sensitivity modes of a scene (kps_scene_modes).
class Modes : public detail::Handle<KpsModes, kps_modes_free> {
  public:
    using Handle::Handle;
    size_t count() const {
        size_t k = 0;
        check(kps_modes_count(p_, &k), "kps_modes_count");
        return k;
    }
    std::vector<double> singular_values() const {
        std::vector<double> s(count());
        check(kps_modes_singular_values(p_, s.data(), s.size()), "kps_modes_singular_values");
        return s;
    }
    // Mode i's shape change (3 per vertex; `vertices` as in KpsSceneInfo) and parameters.
    std::vector<double> shape(size_t i, size_t vertices) const {
        std::vector<double> d(3 * vertices);
        check(kps_modes_shape(p_, i, d.data(), d.size()), "kps_modes_shape");
        return d;
    }
    std::vector<double> parameters(size_t i, size_t parameter_count) const {
        std::vector<double> d(parameter_count);
        check(kps_modes_parameters(p_, i, d.data(), d.size()), "kps_modes_parameters");
        return d;
    }
};

// The status and report of a solve that did not throw (Scene::try_solve).
struct SolveOutcome {
    KpsStatus status;
    KpsSolveReport report;
    bool ok() const noexcept { return status == KPS_OK; }
};

// A scene: the design's mesh, model and current state.
class Scene : public detail::Handle<KpsScene, kps_scene_free> {
  public:
    using Handle::Handle;
    explicit Scene(const Design &d) {
        check(kps_scene_new(d.get(), &p_), "kps_scene_new");
    }
    KpsSceneInfo info() const {
        KpsSceneInfo i{};
        check(kps_scene_info(p_, &i), "kps_scene_info");
        return i;
    }
    Design design() const {
        KpsDesign *d = nullptr;
        check(kps_scene_get_design(p_, &d), "kps_scene_get_design");
        return Design(d);
    }
    void set_design(const Design &d) { check(kps_scene_set_design(p_, d.get()), "kps_scene_set_design"); }
    void remesh() { check(kps_scene_remesh(p_), "kps_scene_remesh"); }

    // Solve for the equilibrium; throws on any status but KPS_OK (the report of a failed
    // solve is in try_solve's outcome).
    // `progress_info` gets the phase (coarse level k of n, support stage, final mesh) and an
    // estimate of the fraction done that never decreases (KpsProgress).
    KpsSolveReport solve(KpsSolveOptions options = solve_options(), const SolveProgress &progress = {},
                         const SolveProgressInfo &progress_info = {}) {
        SolveOutcome o = try_solve(options, progress, progress_info);
        if (!o.ok()) throw Error(o.status, "kps_scene_solve", last_error_message());
        return o.report;
    }
    // The same without throwing for the solve's own outcome (NOT_CONVERGED, CANCELLED, …);
    // an exception from a callback is rethrown.
    SolveOutcome try_solve(KpsSolveOptions options = solve_options(), const SolveProgress &progress = {},
                           const SolveProgressInfo &progress_info = {}) {
        detail::SolveCallbacks cb{&progress, &progress_info, nullptr};
        if (progress) options.progress = &detail::solve_plain_trampoline;
        if (progress_info) options.progress_info = &detail::solve_info_trampoline;
        if (progress || progress_info) options.user_data = &cb;
        SolveOutcome o{KPS_OK, KpsSolveReport{}};
        o.status = kps_scene_solve(p_, &options, &o.report);
        if (cb.error) std::rethrow_exception(cb.error);
        return o;
    }
    SolveOutcome step() {
        SolveOutcome o{KPS_OK, KpsSolveReport{}};
        o.status = kps_scene_step(p_, &o.report);
        return o;
    }

    // Reported positions (3 per vertex, the output frame), layout (2 per vertex), triangles.
    std::vector<double> positions() const {
        std::vector<double> x(3 * info().vertices);
        check(kps_scene_positions(p_, x.data(), x.size()), "kps_scene_positions");
        return x;
    }
    std::vector<double> layout_positions() const {
        std::vector<double> x(2 * info().vertices);
        check(kps_scene_layout_positions(p_, x.data(), x.size()), "kps_scene_layout_positions");
        return x;
    }
    std::vector<uint32_t> triangles() const {
        std::vector<uint32_t> t(3 * info().triangles);
        check(kps_scene_triangles(p_, t.data(), t.size()), "kps_scene_triangles");
        return t;
    }
    uint32_t control_point_vertex(size_t i) const {
        uint32_t v = 0;
        check(kps_scene_control_point_vertex(p_, i, &v), "kps_scene_control_point_vertex");
        return v;
    }
    std::vector<uint32_t> rod_vertices(size_t rod) const {
        size_t count = 0;
        check(kps_scene_rod_vertices(p_, rod, nullptr, 0, &count), "kps_scene_rod_vertices");
        std::vector<uint32_t> v(count);
        check(kps_scene_rod_vertices(p_, rod, v.data(), v.size(), &count), "kps_scene_rod_vertices");
        return v;
    }
    // S = dx/dp, column-major (3V × P): S[i + 3V·j] is coordinate i by parameter j.
    std::vector<double> sensitivity() {
        KpsSceneInfo i = info();
        std::vector<double> s(3 * i.vertices * i.parameters);
        check(kps_scene_sensitivity(p_, s.data(), 3 * i.vertices, i.parameters), "kps_scene_sensitivity");
        return s;
    }
    Modes modes(size_t k) {
        KpsModes *m = nullptr;
        check(kps_scene_modes(p_, k, &m), "kps_scene_modes");
        return Modes(m);
    }
    std::vector<double> field(uint32_t which) const {
        std::vector<double> v(info().vertices);
        check(kps_scene_field(p_, which, v.data(), v.size()), "kps_scene_field");
        return v;
    }
    KpsRodStrain rod_strain(size_t rod) const {
        KpsRodStrain r{};
        check(kps_scene_rod_strain(p_, rod, &r), "kps_scene_rod_strain");
        return r;
    }
    std::string design_report() const {
        size_t len = 0;
        check(kps_scene_design_report(p_, nullptr, 0, &len), "kps_scene_design_report");
        std::string s(len, '\0');
        check(kps_scene_design_report(p_, s.data(), s.size(), &len), "kps_scene_design_report");
        s.resize(len > 0 ? len - 1 : 0);
        return s;
    }
    // Other stable states of the design (kps_scene_find_states): the report, then
    // found_state(i) for i < report.states; adopt_state(i) switches (again: back).
    KpsStateSearchReport find_states(KpsStateSearchOptions options = state_search_options()) {
        KpsStateSearchReport r{};
        check(kps_scene_find_states(p_, &options, &r), "kps_scene_find_states");
        return r;
    }
    KpsFoundState found_state(uint32_t i) const {
        KpsFoundState f{};
        check(kps_scene_found_state(p_, i, &f), "kps_scene_found_state");
        return f;
    }
    void adopt_state(uint32_t i) { check(kps_scene_adopt_state(p_, i), "kps_scene_adopt_state"); }
    // The compensated design and its report; throws at the iteration limit and when no width
    // change helps, too (the C call's best design is freed then: use the C API to keep it).
    std::pair<Design, KpsStretchReport> compensate_stretch(double stretch) {
        KpsDesign *d = nullptr;
        KpsStretchReport r{};
        KpsStatus st = kps_scene_compensate_stretch(p_, stretch, &d, &r);
        Design owned(d);
        check(st, "kps_scene_compensate_stretch");
        return {std::move(owned), r};
    }
    void write_obj(const std::string &path) const { check(kps_scene_write_obj(p_, path.c_str()), "kps_scene_write_obj"); }
    // The mesh at other positions (3 per vertex: a target, a goal, a mode added to the shape).
    void write_obj(const std::string &path, const std::vector<double> &xyz) const {
        check(kps_scene_write_obj_positions(p_, xyz.data(), xyz.size(), path.c_str()), "kps_scene_write_obj_positions");
    }
    void write_ply(const std::string &path) const { check(kps_scene_write_ply(p_, path.c_str()), "kps_scene_write_ply"); }
    // The OBJ plus every printed rod as a solid (swept rectangle in its material frame).
    void write_obj_solids(const std::string &path) const {
        check(kps_scene_write_obj_solids(p_, path.c_str()), "kps_scene_write_obj_solids");
    }
    // Fabric triangles and rod solids as binary STL (mm).
    void write_stl(const std::string &path) const { check(kps_scene_write_stl(p_, path.c_str()), "kps_scene_write_stl"); }
    void write_svg_layout(const std::string &path) const {
        check(kps_scene_write_svg_layout(p_, path.c_str()), "kps_scene_write_svg_layout");
    }
    void write_print_paths(const std::string &path, const KpsPrintOptions &o = print_options()) const {
        check(kps_scene_write_print_paths(p_, &o, path.c_str()), "kps_scene_write_print_paths");
    }
};

// The status and report of a result that did not throw (Edit::try_result).
struct ResultOutcome {
    KpsStatus status;
    KpsResultReport report;
    std::string message;  // the library's message when status ≠ KPS_OK
    bool ok() const noexcept { return status == KPS_OK; }
};

// An inverse-design edit session on a solved scene (kps_edit_*).
class Edit : public detail::Handle<KpsEdit, kps_edit_free> {
  public:
    using Handle::Handle;
    explicit Edit(Scene &s) : vertices_(s.info().vertices), parameters_(s.info().parameters) {
        check(kps_edit_new(s.get(), &p_), "kps_edit_new");
    }
    // Goal: vertices, their target positions (3 each, the frame of Scene::positions) and
    // soft-selection weights in [0, 1].
    void set_goal(const std::vector<uint32_t> &vertices, const std::vector<double> &xyz,
                  const std::vector<double> &weights) {
        if (xyz.size() != 3 * vertices.size() || weights.size() != vertices.size())
            throw Error(KPS_ERROR_INVALID_ARGUMENT, "kps::Edit::set_goal",
                        "xyz needs 3 and weights 1 value per vertex");
        check(kps_edit_set_goal(p_, vertices.data(), xyz.data(), weights.data(), vertices.size()), "kps_edit_set_goal");
    }
    // The first-order target x* (3 per vertex) and its report.
    std::pair<std::vector<double>, KpsTargetReport> target() {
        std::vector<double> x(3 * vertices_);
        KpsTargetReport r{};
        check(kps_edit_target(p_, x.data(), x.size(), &r), "kps_edit_target");
        return {std::move(x), r};
    }
    std::vector<double> target_parameters() const {
        std::vector<double> p(parameters_);
        check(kps_edit_target_parameters(p_, p.data(), p.size()), "kps_edit_target_parameters");
        return p;
    }
    KpsAdvanceReport advance(const KpsSolveOptions *options = nullptr) {
        KpsAdvanceReport r{};
        check(kps_edit_advance(p_, options, &r), "kps_edit_advance");
        return r;
    }
    // The nonlinear result (SQP); throws unless it converged (KPS_OK).
    KpsResultReport result(KpsResultOptions options = result_options(), const ResultProgress &progress = {}) {
        ResultOutcome o = try_result(options, progress);
        if (!o.ok()) throw Error(o.status, "kps_edit_result", o.message);
        return o.report;
    }
    // The same without throwing for the optimization's own outcome: NOT_CONVERGED comes with
    // the report (goal distances, `limits`) and the message; the scene is at the best iterate.
    ResultOutcome try_result(KpsResultOptions options = result_options(), const ResultProgress &progress = {}) {
        ResultProgress fn = progress;
        detail::Callback<ResultProgress> cb{&fn, nullptr};
        if (fn) {
            options.progress = &detail::result_trampoline;
            options.user_data = &cb;
        }
        ResultOutcome o{KPS_OK, KpsResultReport{}, {}};
        o.status = kps_edit_result(p_, &options, &o.report);
        if (o.status != KPS_OK) o.message = last_error_message();
        if (cb.error) std::rethrow_exception(cb.error);
        return o;
    }

  private:
    size_t vertices_ = 0;
    size_t parameters_ = 0;
};

}  // namespace kps

#endif  // KPS_HPP
