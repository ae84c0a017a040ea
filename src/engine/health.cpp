#include "src/engine/health.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <utility>

#include <fmt/format.h>

#include "src/engine/simulation.hpp"
#include "src/files/atomic_write.hpp"
#include "src/h5/writer.hpp"

namespace tremor {

namespace {

using namespace h5;

std::string vec(const double* v) { return fmt::format("({:.6g}, {:.6g}, {:.6g})", v[0], v[1], v[2]); }

const char* type_name(int type) {
  switch (type) {
    case bottom_wall_grain:
      return "bottom-wall";
    case top_wall_grain:
      return "top-wall";
    default:
      return "free";
  }
}

template <class DeviceViewType>
using HostCopy = decltype(Kokkos::create_mirror_view_and_copy(HostSpace(), std::declval<const DeviceViewType&>()));

// Host copies of the grains and the candidate pairs, only made when a check has failed.
// Indices are those of the state; begin/end and pair_begin/pair_end bound the system's.
struct HostSnapshot {
  explicit HostSnapshot(const CheckedSystem& c) {
    const Grains& g = c.state->grains;
    begin = c.slice.grain_begin;
    end = c.slice.grain_end;
    pair_begin = c.slice.pair_begin;
    pair_end = c.slice.pair_end;
    id_offset = c.slice.id_offset;
    x = Kokkos::create_mirror_view_and_copy(HostSpace(), g.position);
    v = Kokkos::create_mirror_view_and_copy(HostSpace(), g.velocity);
    w = Kokkos::create_mirror_view_and_copy(HostSpace(), g.omega);
    f = Kokkos::create_mirror_view_and_copy(HostSpace(), g.force);
    t = Kokkos::create_mirror_view_and_copy(HostSpace(), g.torque);
    radius = Kokkos::create_mirror_view_and_copy(HostSpace(), g.radius);
    mass = Kokkos::create_mirror_view_and_copy(HostSpace(), g.mass);
    id_ = Kokkos::create_mirror_view_and_copy(HostSpace(), g.id);
    type = Kokkos::create_mirror_view_and_copy(HostSpace(), g.type);
    first = Kokkos::create_mirror_view_and_copy(HostSpace(), c.list->first);
    second = Kokkos::create_mirror_view_and_copy(HostSpace(), c.list->second);
    pair_force = Kokkos::create_mirror_view_and_copy(HostSpace(), c.pair_forces());
    L = c.state->params_host(c.slice.system).L;
    walls = c.walls;
  }

  int id(int i) const { return id_(i) - id_offset; }  // the id the grain has alone
  bool finite(int i) const {
    for (int a = 0; a < 3; ++a)
      if (!std::isfinite(x(i, a)) || !std::isfinite(v(i, a)) || !std::isfinite(w(i, a)) || !std::isfinite(f(i, a)) ||
          !std::isfinite(t(i, a)))
        return false;
    return true;
  }
  double overlap(int p) const {
    const int i = first(p), j = second(p);
    const double dx = minimum_image(x(i, 0) - x(j, 0), L), dy = minimum_image(x(i, 1) - x(j, 1), L),
                 dz = x(i, 2) - x(j, 2);
    const double rs = radius(i) + radius(j);
    return (rs - std::sqrt(dx * dx + dy * dy + dz * dz)) / rs;
  }
  OffendingGrain grain(int i, std::string reason) const {
    OffendingGrain o;
    o.index = i - begin;
    o.id = id(i);
    o.type = type(i);
    o.radius = radius(i);
    o.mass = mass(i);
    for (int a = 0; a < 3; ++a) {
      o.position[a] = x(i, a);
      o.velocity[a] = v(i, a);
      o.omega[a] = w(i, a);
      o.force[a] = f(i, a);
      o.torque[a] = t(i, a);
    }
    o.reason = std::move(reason);
    return o;
  }

  int begin = 0, end = 0, pair_begin = 0, pair_end = 0, id_offset = 0;
  double L = 1;
  WallState walls;
  // The host copy keeps the device view's layout (LayoutLeft on CUDA), so its type comes
  // from create_mirror_view_and_copy rather than a plain View<double*[3], HostSpace>.
  HostCopy<DeviceView<double*[3]>> x, v, w, f, t, pair_force;
  Kokkos::View<double*, HostSpace> radius, mass;
  Kokkos::View<int*, HostSpace> id_, type, first, second;
};

}  // namespace

std::string BlowUp::summary() const {
  std::string s = fmt::format(
      "run stopped by the health check in the {} phase at step {} ({} steps of the phase, "
      "t = {:.6g}): {}",
      phase, step, phase_step, time, condition);
  for (const OffendingGrain& g : grains)
    s +=
        fmt::format("\n  grain id {} ({}, R = {:.4g}): {}; x = {}, v = {}, omega = {}, F = {}", g.id, type_name(g.type),
                    g.radius, g.reason, vec(g.position), vec(g.velocity), vec(g.omega), vec(g.force));
  if (!contacts.empty()) s += fmt::format("\n  {} contacts of these grains in blowup.h5", contacts.size());
  return s;
}

HealthMonitor::HealthMonitor(const Config& config)
    : config_(config.check),
      ke_floor_(std::max(config.grains.count, 1) * config.derived.pressure),
      free_grains_(config.grains.count) {}

void HealthMonitor::start_phase(const char* phase, double reference_gap, bool lower_gap_bound) {
  phase_ = phase;
  reference_gap_ = reference_gap;
  lower_gap_bound_ = lower_gap_bound;
  last_ke_ = -1;
}

CheckedSystem checked_system(Simulation& sim) {
  CheckedSystem c;
  c.state = &sim.state();
  c.list = &sim.neighbors().contacts();
  c.slice = whole_slice(sim.state(), sim.neighbors().contacts());
  c.step = sim.step();
  c.skin = sim.neighbors().skin();
  c.skin_overruns = sim.neighbors().skin_overruns();
  c.largest_overrun = sim.neighbors().largest_overrun();
  c.pair_forces = [&sim] { return sim.pair_forces(); };
  c.kernels = sim.kernels();
  return c;
}

std::optional<BlowUp> HealthMonitor::check(Simulation& sim, std::int64_t phase_step, const double* kinetic_energy) {
  if (!config_.enabled) return std::nullopt;
  CheckedSystem c = checked_system(sim);
  sim.neighbors().reset_overruns();
  c.walls = sim.walls();
  return check(c, phase_step, kinetic_energy);
}

std::optional<BlowUp> HealthMonitor::check(const CheckedSystem& sys, std::int64_t phase_step,
                                           const double* kinetic_energy) {
  if (!config_.enabled) return std::nullopt;
  ++checks_;
  const HealthCounts counts = with_kernel_set(sys.kernels, [&](auto tag) {
    return check_health<typename decltype(tag)::type::execution_space>(*sys.state, *sys.list,
                                                                       HealthLimits{config_.max_overlap}, sys.slice);
  });
  const std::int64_t overruns = sys.skin_overruns;
  const double overrun = sys.largest_overrun;
  const WallState& w = sys.walls;
  const double gap = w.z_top - w.z_bottom;

  std::vector<std::string> conditions;
  if (counts.non_finite > 0)
    conditions.push_back(
        fmt::format("{:.0f} grains with a non-finite position, velocity, angular velocity, force "
                    "or torque",
                    counts.non_finite));
  if (counts.overlapping > 0)
    conditions.push_back(
        fmt::format("{:.0f} pairs overlap by more than check.max_overlap = {:.3g} of their mean "
                    "diameter (largest {:.3g})",
                    counts.overlapping, config_.max_overlap, counts.max_overlap));
  if (counts.outside > 0)
    conditions.push_back(fmt::format("{:.0f} free grains are not between the walls (z_bottom = {:.6g}, z_top = {:.6g})",
                                     counts.outside, w.z_bottom, w.z_top));
  if (overruns > 0)
    conditions.push_back(
        fmt::format("a grain moved {:.3g} d since the last neighbour-list build, more than the skin "
                    "{:.3g} d, between two rebuild checks ({} times since the last health check)",
                    overrun, sys.skin, overruns));
  if (!std::isfinite(gap) || !std::isfinite(w.vz_top) || !std::isfinite(w.vx_top))
    conditions.push_back(
        fmt::format("non-finite wall state (z_top = {}, z_bottom = {}, vz_top = {})", w.z_top, w.z_bottom, w.vz_top));
  else if (gap > config_.gap_max * reference_gap_ || gap <= 0 ||
           (lower_gap_bound_ && gap < config_.gap_min * reference_gap_))
    conditions.push_back(
        fmt::format("the wall gap z_top - z_bottom = {:.6g} d left its range [{:.6g}, {:.6g}] d "
                    "(check.gap_min, gap_max times {:.6g} d at the start of the {} phase)",
                    gap, lower_gap_bound_ ? config_.gap_min * reference_gap_ : 0.0, config_.gap_max * reference_gap_,
                    reference_gap_, phase_));
  if (kinetic_energy != nullptr) {
    const double ke = *kinetic_energy;
    const double base = std::max(last_ke_, ke_floor_);
    if (!std::isfinite(ke)) {
      conditions.push_back(fmt::format("non-finite kinetic energy {}", ke));
    } else if (last_ke_ >= 0 && ke > config_.ke_jump * base) {
      conditions.push_back(
          fmt::format("the kinetic energy jumped from {:.4g} to {:.4g} within one thermo interval, "
                      "more than check.ke_jump = {:.3g} times max(previous, N p d^3 = {:.4g})",
                      last_ke_, ke, config_.ke_jump, ke_floor_));
    }
    last_ke_ = ke;
  }
  if (conditions.empty()) return std::nullopt;
  std::string condition = conditions.front();
  for (std::size_t k = 1; k < conditions.size(); ++k) condition += "; " + conditions[k];
  BlowUp b = describe(sys, phase_step, condition, counts);
  if (b.grains.empty()) {
    // No grain is at fault by itself (a kinetic-energy jump, a grain that outran the skin,
    // the walls): the fastest grains are the likely culprits.
    const HostSnapshot h(sys);
    std::vector<int> order(static_cast<std::size_t>(h.end - h.begin));
    std::iota(order.begin(), order.end(), h.begin);
    auto speed2 = [&](int i) { return h.v(i, 0) * h.v(i, 0) + h.v(i, 1) * h.v(i, 1) + h.v(i, 2) * h.v(i, 2); };
    const std::size_t k = std::min<std::size_t>(5, order.size());
    std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k), order.end(),
                      [&](int a, int c) { return speed2(a) > speed2(c); });
    for (std::size_t r = 0; r < k; ++r)
      b.grains.push_back(
          h.grain(order[r], fmt::format("speed {:.4g} d/t (among the fastest)", std::sqrt(speed2(order[r])))));
  }
  return b;
}

BlowUp HealthMonitor::describe(const CheckedSystem& sys, std::int64_t phase_step, const std::string& condition,
                               const HealthCounts& counts) const {
  const HostSnapshot h(sys);
  BlowUp b;
  b.phase = phase_;
  b.step = sys.step;
  b.phase_step = phase_step;
  b.time = h.walls.time;
  b.condition = condition;
  std::set<int> reported;
  auto report = [&](int i, std::string reason) {
    if (b.grains.size() >= BlowUp::kMaxReported || !reported.insert(i).second) return;
    b.grains.push_back(h.grain(i, std::move(reason)));
  };
  for (int i = h.begin; i < h.end && counts.non_finite > 0; ++i)
    if (!h.finite(i)) report(i, "non-finite state");
  for (int p = h.pair_begin; p < h.pair_end && counts.overlapping > 0; ++p) {
    const double o = h.overlap(p);
    if (o > config_.max_overlap) {
      report(h.first(p), fmt::format("overlaps grain id {} by {:.3g} of the mean diameter", h.id(h.second(p)), o));
      report(h.second(p), fmt::format("overlaps grain id {} by {:.3g} of the mean diameter", h.id(h.first(p)), o));
    }
  }
  for (int i = h.begin; i < h.end && counts.outside > 0; ++i)
    if (h.type(i) == free_grain && !(h.x(i, 2) > h.walls.z_bottom && h.x(i, 2) < h.walls.z_top))
      report(i, fmt::format("outside the walls (z = {:.6g})", h.x(i, 2)));
  // Every candidate pair of a reported grain.
  for (int p = h.pair_begin; p < h.pair_end; ++p) {
    if (reported.count(h.first(p)) == 0 && reported.count(h.second(p)) == 0) continue;
    const double o = h.overlap(p);
    if (!(o > 0) && std::isfinite(o)) continue;  // apart: not a contact
    OffendingContact c;
    c.id_first = h.id(h.first(p));
    c.id_second = h.id(h.second(p));
    c.overlap = o;
    for (int a = 0; a < 3; ++a) c.force[a] = h.pair_force(p, a);
    b.contacts.push_back(c);
  }
  return b;
}

void write_blowup_dump(const std::string& path, const BlowUp& b) {
  files::write_atomically(path, "blow-up dump", [&](const std::string& tmp) {
    disable_hdf5_error_printing();
    H5Writer w(tmp, path);  // messages name the final file, which write_atomically renames tmp to
    w.attribute("/", "format", std::string("tremor-blowup"));
    w.attribute("/", "format_version", std::int64_t{1});
    w.attribute("/", "phase", b.phase);
    w.attribute("/", "step", b.step);
    w.attribute("/", "phase_step", b.phase_step);
    w.attribute("/", "time", b.time);
    w.attribute("/", "condition", b.condition);
    {
      w.group("/grains");
      const auto n = static_cast<hsize_t>(b.grains.size());
      std::vector<std::int64_t> id, type, index;
      std::vector<double> radius, mass, x, v, omega, f, t;
      std::string reasons;
      for (const OffendingGrain& o : b.grains) {
        id.push_back(o.id);
        type.push_back(o.type);
        index.push_back(o.index);
        radius.push_back(o.radius);
        mass.push_back(o.mass);
        for (int a = 0; a < 3; ++a) {
          x.push_back(o.position[a]);
          v.push_back(o.velocity[a]);
          omega.push_back(o.omega[a]);
          f.push_back(o.force[a]);
          t.push_back(o.torque[a]);
        }
        reasons += o.reason + "\n";
      }
      w.dataset("/grains/id", id);
      w.dataset("/grains/type", type);
      w.dataset("/grains/index", index);
      w.dataset("/grains/radius", radius);
      w.dataset("/grains/mass", mass);
      w.dataset("/grains/position", x, {n, 3});
      w.dataset("/grains/velocity", v, {n, 3});
      w.dataset("/grains/omega", omega, {n, 3});
      w.dataset("/grains/force", f, {n, 3});
      w.dataset("/grains/torque", t, {n, 3});
      w.string_dataset("/grains/reason", reasons);
    }
    {
      w.group("/contacts");
      const auto n = static_cast<hsize_t>(b.contacts.size());
      std::vector<std::int64_t> a_id, b_id;
      std::vector<double> overlap, force;
      for (const OffendingContact& c : b.contacts) {
        a_id.push_back(c.id_first);
        b_id.push_back(c.id_second);
        overlap.push_back(c.overlap);
        for (int a = 0; a < 3; ++a) force.push_back(c.force[a]);
      }
      w.dataset("/contacts/id_first", a_id);
      w.dataset("/contacts/id_second", b_id);
      w.dataset("/contacts/overlap", overlap);
      w.dataset("/contacts/force", force, {n, 3});
    }
    w.close();
  });
}

}  // namespace tremor
