#pragma once
// The parameters of the Hookean contact law (kernels/contact/hooke_history.hpp) and the
// formulas that derive them from a scene's keys. No Kokkos: the scene's validation
// (src/config) and the scene builder (src/scene) use the same formulas as the kernels.
#include <cmath>

#include "kernels/constants.hpp"

namespace tremor {

// Normal damping: "restitution" gives every pair the same e_n (eta_n scales with
// sqrt(k_n m_eff)); "lammps" one damping rate gamma_n (eta_n = gamma_n m_eff), as LAMMPS.
enum class Damping { restitution, lammps };

struct HookeHistoryParams {
  double kn = 1;              // normal stiffness
  double kt = 2.0 / 7.0;      // tangential stiffness
  // restitution mode: eta_n = damping * sqrt(kn m_eff) with damping = 2(-ln e)/sqrt(pi^2+ln^2 e),
  // which gives every pair the same e_n; lammps mode: eta_n = damping * m_eff (damping = gamma_n).
  double damping = 0;
  double gammat_over_gamman = 0.5;
  double friction = 0.5;      // mu_g
};

// Damping constant of the restitution mode: 2(-ln e)/sqrt(pi^2 + ln^2 e).
inline double restitution_damping(double e) {
  const double le = std::log(e);
  return 2.0 * (-le) / std::sqrt(pi * pi + le * le);
}

// Analytic contact time of a damped Hookean pair: pi / sqrt(w0^2 - gamma_n^2/4).
inline double contact_time(double kn, double gamma_n, double meff) {
  const double w0sq = kn / meff;
  return pi / std::sqrt(w0sq - 0.25 * gamma_n * gamma_n);
}

}  // namespace tremor
