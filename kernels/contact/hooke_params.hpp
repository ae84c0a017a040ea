#pragma once
// The parameters of the Hookean contact law (kernels/contact/hooke_history.hpp), its damping
// modes and the formulas that derive them from a scene's keys (restitution -> damping,
// contact time). No Kokkos: the scene's validation (src/config), the scene builder
// (src/scene) and the kernels use these same formulas and the one Damping enum.
#include <cmath>
#include <limits>

#include "kernels/constants.hpp"

namespace tremor {

// Normal damping: "restitution" gives every pair the same e_n (eta_n scales with
// sqrt(k_n m_eff)); "lammps" one damping rate gamma_n (eta_n = gamma_n m_eff), as LAMMPS.
enum class Damping { restitution, lammps };

struct HookeHistoryParams {
  double kn = 1;          // normal stiffness
  double kt = 2.0 / 7.0;  // tangential stiffness
  // restitution mode: eta_n = damping * sqrt(kn m_eff) with damping = 2(-ln e)/sqrt(pi^2+ln^2 e),
  // which gives every pair the same e_n; lammps mode: eta_n = damping * m_eff (damping = gamma_n).
  double damping = 0;
  double gammat_over_gamman = 0.5;
  double friction = 0.5;  // mu_g
};

// Damping constant of the restitution mode: 2(-ln e)/sqrt(pi^2 + ln^2 e).
inline double restitution_damping(double e) {
  const double le = std::log(e);
  return 2.0 * (-le) / std::sqrt(pi * pi + le * le);
}

// A normal contact of effective mass m_eff under damping rate gamma_n (physics.md section
// 2): natural frequency w0 = sqrt(kn / m_eff), duration t_c = pi / sqrt(w0^2 - gamma_n^2/4)
// and restitution e = exp(-gamma_n t_c / 2); overdamped (w0^2 <= gamma_n^2/4): t_c = inf,
// e = 0. The scene's time step is t_c of its lightest pair times time.dt_over_tc
// (src/config), so the order of these operations is part of every run's bits.
struct NormalContact {
  double w0 = 0, gamma_n = 0, tc = 0, e = 0;
};

inline NormalContact normal_contact(double kn, double gamma_n, double meff) {
  NormalContact c;
  c.w0 = std::sqrt(kn / meff);
  c.gamma_n = gamma_n;
  const double w2 = c.w0 * c.w0 - 0.25 * gamma_n * gamma_n;
  if (w2 > 0) {
    c.tc = pi / std::sqrt(w2);
    c.e = std::exp(-0.5 * gamma_n * c.tc);
  } else {
    c.tc = std::numeric_limits<double>::infinity();  // overdamped: no rebound
    c.e = 0;
  }
  return c;
}

// gamma_n of a pair of effective mass m_eff in the restitution mode: w0 times
// restitution_damping(e), so that the pair rebounds with exactly e (the kernels' eta_n =
// m_eff gamma_n = restitution_damping(e) sqrt(kn m_eff), HookeHistory::normal_damping).
inline double restitution_gamma_n(double kn, double e, double meff) {
  return std::sqrt(kn / meff) * restitution_damping(e);
}

// The contact time t_c of normal_contact.
inline double contact_time(double kn, double gamma_n, double meff) { return normal_contact(kn, gamma_n, meff).tc; }

}  // namespace tremor
