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
template <class Law, bool Angular = true>
struct KernelVariant {
  using law = Law;
  static constexpr bool angular = Angular;
  static_assert(Angular || !Law::friction, "only a frictionless law can skip the angular work");
};

// The variant of a template argument of the step functions: a bare contact law means the
// general kernels (what advance<Law> always did).
template <class T>
struct variant_of {
  using type = KernelVariant<T>;
};
template <class Law, bool Angular>
struct variant_of<KernelVariant<Law, Angular>> {
  using type = KernelVariant<Law, Angular>;
};
template <class T>
using variant_of_t = typename variant_of<T>::type;

// What the scene lets the kernels skip; with_kernel_variant turns it into a KernelVariant.
struct VariantFlags {
  bool angular = true;  // false: a frictionless scene, angular work skipped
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

// The one dispatch: calls f(TypeTag<KernelVariant<...>>{}) for this law and these flags.
// flags.angular is ignored with friction (a frictional law needs the angular work).
template <class F>
void with_kernel_variant(Damping mode, bool friction, const VariantFlags& flags, F&& f) {
  with_contact_law(mode, friction, [&](auto law_tag) {
    using Law = typename decltype(law_tag)::type;
    if constexpr (Law::friction) {
      f(TypeTag<KernelVariant<Law, true>>{});
    } else {
      if (flags.angular)
        f(TypeTag<KernelVariant<Law, true>>{});
      else
        f(TypeTag<KernelVariant<Law, false>>{});
    }
  });
}

}  // namespace tremor
