#pragma once
// Walls (physics.md section 3): the bottom wall follows z_b(t) = z_b0 + A sin(2 pi f t);
// the top wall is a rigid body free in z (mass M_top, load -p L^2 plus the grains'
// contact forces) moving in x at the imposed speed. Wall grains carry the wall's motion.
//
// The per-system work here (the wall states and the sums of the wall grains' forces) is a
// few operations per system (a few hundred adds for the forces): the portable forms launch
// one work item (or team) per system; the host-tuned ones run it in the calling thread,
// since an OpenMP launch would cost more (kernels/launch.hpp).
#include <type_traits>

#include "kernels/kernel_set.hpp"
#include "kernels/launch.hpp"
#include "kernels/state/state.hpp"

namespace tremor {

// Total contact force of the grains on each wall, per system, into state.walls: one team
// per wall, a team reduction over its grains.
template <class Space>
void reduce_wall_forces(Portable<Space>, const State& state) {
  using Team = Kokkos::TeamPolicy<Space>;
  auto params = state.params;
  auto walls = state.walls;
  auto f = state.grains.force;
  Kokkos::parallel_for(
      "tremor::wall_forces", Team(2 * state.systems, Kokkos::AUTO),
      KOKKOS_LAMBDA(const typename Team::member_type& team) {
        const int s = team.league_rank() / 2;
        const bool top = team.league_rank() % 2 == 1;
        const SystemParams& sp = params(s);
        const int b = top ? sp.top_begin : sp.bottom_begin;
        const int e = top ? sp.top_end : sp.bottom_end;
        double sum[3];
        for (int a = 0; a < 3; ++a) {
          double r = 0;
          Kokkos::parallel_reduce(
              Kokkos::TeamThreadRange(team, b, e), [&](int i, double& acc) { acc += f(i, a); }, r);
          sum[a] = r;
        }
        Kokkos::single(Kokkos::PerTeam(team), [&]() {
          double* out = top ? walls(s).force_top : walls(s).force_bottom;
          for (int a = 0; a < 3; ++a) out[a] = sum[a];
        });
      });
}

// The same in the calling thread, in grain order from zero (as the team reduction adds them
// with one thread per team on a host).
inline void reduce_wall_forces(HostTuned, const State& state) {
  static_assert(std::is_same<typename DeviceView<double* [3]>::array_layout, Kokkos::LayoutRight>::value ||
                    !host_tuned_kernels_available,
                "the host sum indexes forces as 3 i + c");
  const double* f = state.grains.force.data();
  const SystemParams* params = state.params.data();
  WallState* walls = state.walls.data();
  for (int s = 0; s < state.systems; ++s) {
    for (const bool top : {false, true}) {
      const int b = top ? params[s].top_begin : params[s].bottom_begin;
      const int e = top ? params[s].top_end : params[s].bottom_end;
      double* out = top ? walls[s].force_top : walls[s].force_bottom;
      for (int a = 0; a < 3; ++a) {
        double r = 0;
        for (int i = b; i < e; ++i) r += f[3 * i + a];
        out[a] = r;
      }
    }
  }
}

// Net z force on the top wall: contact force, external load, gravity.
KOKKOS_INLINE_FUNCTION double top_wall_net_force(const SystemParams& sp, const WallState& ws) {
  return ws.force_top[2] - sp.pressure * sp.L * sp.L + sp.top_mass * sp.gravity[2];
}

// The per-system part of the walls' first half of velocity Verlet: advance the clock, the
// prescribed bottom wall and the top wall's z.
KOKKOS_INLINE_FUNCTION void wall_state_first_half(const SystemParams& sp, WallState& ws) {
  const double dt = sp.dt;
  ws.time += dt;
  const double phase = sp.omega_vib * ws.time;
  ws.z_bottom = ws.z_bottom_mean + sp.amplitude * math::sin(phase);
  ws.vz_bottom = sp.amplitude * sp.omega_vib * math::cos(phase);
  ws.vz_top += 0.5 * dt * top_wall_net_force(sp, ws) / sp.top_mass;
  ws.z_top += dt * ws.vz_top;
  const double gap = ws.z_top - ws.z_bottom_mean - sp.wall_diameter;
  if (gap > 0) ws.strain += ws.vx_top * dt / gap;
}

// The second half for the top wall, with the new contact force.
KOKKOS_INLINE_FUNCTION void wall_state_second_half(const SystemParams& sp, WallState& ws) {
  ws.vz_top += 0.5 * sp.dt * top_wall_net_force(sp, ws) / sp.top_mass;
}

namespace detail {
// update(params, walls) for every system's wall state: one work item per system...
template <class Space, class Update>
void update_wall_states(Portable<Space>, const State& state, const char* label, const Update& update) {
  auto params = state.params;
  auto walls = state.walls;
  Kokkos::parallel_for(
      label, Kokkos::RangePolicy<Space>(0, state.systems), KOKKOS_LAMBDA(int s) { update(params(s), walls(s)); });
}

// ... or in the calling thread.
template <class Update>
void update_wall_states(HostTuned, const State& state, const char*, const Update& update) {
  for (int s = 0; s < state.systems; ++s) update(state.params.data()[s], state.walls.data()[s]);
}

// The two halves as functors (a device lambda cannot take a host function's address).
struct WallStateFirstHalf {
  KOKKOS_INLINE_FUNCTION void operator()(const SystemParams& sp, WallState& ws) const { wall_state_first_half(sp, ws); }
};
struct WallStateSecondHalf {
  KOKKOS_INLINE_FUNCTION void operator()(const SystemParams& sp, WallState& ws) const {
    wall_state_second_half(sp, ws);
  }
};
}  // namespace detail

// wall_state_first_half for every system.
template <class Set>
void advance_wall_states_first_half(Set set, const State& state) {
  detail::update_wall_states(set, state, "tremor::walls_first_half", detail::WallStateFirstHalf{});
}

// How the grains of one wall move in the first half of a step, after
// advance_wall_states_first_half: the top wall's grains advance by dx in x, every wall
// grain gets height z and velocity v (the bottom wall's have dx = 0 and do not add it).
struct WallGrainMotion {
  double dx = 0, z = 0;
  Vec3 v;
};

// The motion of the grains of type t (a wall's).
KOKKOS_INLINE_FUNCTION WallGrainMotion wall_grain_motion(int t, const SystemParams& sp, const WallState& ws) {
  WallGrainMotion m;
  if (t == bottom_wall_grain) {
    m.z = ws.z_bottom;
    m.v = Vec3{0, 0, ws.vz_bottom};
  } else {
    m.dx = sp.dt * ws.vx_top;
    m.z = ws.z_top;
    // The wall's velocity predicted at t+dt, as the pair kernel predicts the free
    // grains' (kernels/contact/pair_forces.hpp); the second half sets the final one.
    m.v = Vec3{ws.vx_top, 0, ws.vz_top + 0.5 * sp.dt * top_wall_net_force(sp, ws) / sp.top_mass};
  }
  return m;
}

// Position and velocity of a wall grain (type t, not free) at x moved with its wall, after
// advance_wall_states_first_half.
KOKKOS_INLINE_FUNCTION void move_wall_grain(int t, const SystemParams& sp, const WallState& ws, Vec3& x, Vec3& v) {
  const WallGrainMotion m = wall_grain_motion(t, sp, ws);
  if (t != bottom_wall_grain) x.x += m.dx;
  x.z = m.z;
  v = m.v;
}

// Second half of velocity Verlet for the top wall (wall_state_second_half, every system);
// its grains then carry the wall's velocity at t+dt like every other grain.
template <class Set>
void advance_wall_states_second_half(Set set, const State& state) {
  detail::update_wall_states(set, state, "tremor::walls_second_half", detail::WallStateSecondHalf{});
}

// The top-wall grains' velocity at t+dt. Nothing inside a step reads it before the next
// first half overwrites it, so the step loop writes it once at the end of advance().
template <class Set>
void set_top_wall_grain_velocity(Set, const State& state) {
  auto walls = state.walls;
  const Grains& g = state.grains;
  auto v = g.velocity;
  auto type = g.type, sys = g.system;
  detail::step_for<Set>(
      "tremor::top_wall_grain_velocity", 0, g.count, KOKKOS_LAMBDA(int i) {
        if (type(i) == top_wall_grain) v(i, 2) = walls(sys(i)).vz_top;
      });
}

}  // namespace tremor
