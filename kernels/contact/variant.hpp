#pragma once
// Kernel variants: work that a scene does not need, dropped at compile time. The variant is
// chosen once per run (Simulation, from the scene: with_kernel_variant below) and the step
// kernels are templates on it, so no inner loop branches on it (docs/performance.md,
// "Specialised variants"). KernelVariant<Law> alone is the general path, which every scene
// can run; tests and the benchmark force it to compare (Simulation, KernelChoice::general).
#include "kernels/contact/hooke_history.hpp"
#include "kernels/kernel_set.hpp"  // TypeTag

namespace tremor {

// Law: the contact law (HookeHistory<Mode, Friction>).
// Angular = false (frictionless laws only): no tangential history update, no torque term,
//   no predicted R w, no torque scatter and no rotational kick. The torques stay zero and the
//   angular velocities keep their values, as in the general path, where they get zero
//   torques; the stored history is left as the general path leaves it.
// Monodisperse: the free grains share one radius and one mass and the wall grains one
//   radius, in a one-system state: R_i + R_j and m_eff are launch constants for the two
//   pair classes (free-free, free-wall) instead of four loads and a division per pair.
template <class Law, bool Angular = true, bool Monodisperse = false>
struct KernelVariant {
  using law = Law;
  static constexpr bool angular = Angular;
  static constexpr bool monodisperse = Monodisperse;
  static_assert(Angular || !Law::friction, "only a frictionless law can skip the angular work");
};

// The variant of a template argument of the step functions: a bare contact law means the
// general kernels (what advance<Law> always did).
template <class T>
struct variant_of {
  using type = KernelVariant<T>;
};
template <class Law, bool Angular, bool Monodisperse>
struct variant_of<KernelVariant<Law, Angular, Monodisperse>> {
  using type = KernelVariant<Law, Angular, Monodisperse>;
};
template <class T>
using variant_of_t = typename variant_of<T>::type;

// The launch constants of the monodisperse variant, found once from the state
// (Simulation: uniform_grains()). Grains [0, wall_end) are the wall grains (one system,
// blocks bottom wall, top wall, free), so a pair is free-wall iff either index is below it.
struct UniformGrains {
  bool uniform = false;
  int wall_end = 0;
  double free_radius = 0, wall_radius = 0;
  double free_inv_mass = 0;  // the wall grains' is 0
};

// What the scene lets the kernels skip; with_kernel_variant turns it into a KernelVariant.
struct VariantFlags {
  bool angular = true;        // false: a frictionless scene, angular work skipped
  bool monodisperse = false;  // UniformGrains::uniform
};

// Calls f(TypeTag<Law>{}) with the law for this damping mode and friction setting.
template <class F>
decltype(auto) with_contact_law(Damping mode, bool friction, F&& f) {
  if (mode == Damping::restitution) {
    if (friction) return f(TypeTag<HookeHistory<Damping::restitution, true>>{});
    return f(TypeTag<HookeHistory<Damping::restitution, false>>{});
  }
  if (friction) return f(TypeTag<HookeHistory<Damping::lammps, true>>{});
  return f(TypeTag<HookeHistory<Damping::lammps, false>>{});
}

namespace detail {
template <class Law, bool Angular, class F>
void with_monodisperse(bool monodisperse, F& f) {
  if (monodisperse)
    f(TypeTag<KernelVariant<Law, Angular, true>>{});
  else
    f(TypeTag<KernelVariant<Law, Angular, false>>{});
}
}  // namespace detail

// The one dispatch: calls f(TypeTag<KernelVariant<...>>{}) for this law and these flags.
// flags.angular is ignored with friction (a frictional law needs the angular work).
template <class F>
void with_kernel_variant(Damping mode, bool friction, const VariantFlags& flags, F&& f) {
  with_contact_law(mode, friction, [&](auto law_tag) {
    using Law = typename decltype(law_tag)::type;
    if constexpr (Law::friction) {
      detail::with_monodisperse<Law, true>(flags.monodisperse, f);
    } else {
      if (flags.angular)
        detail::with_monodisperse<Law, true>(flags.monodisperse, f);
      else
        detail::with_monodisperse<Law, false>(flags.monodisperse, f);
    }
  });
}

}  // namespace tremor
