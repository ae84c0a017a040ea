#pragma once
// Hookean contact with tangential history and Coulomb friction (physics.md section 2;
// equations in docs/physics.md next to this evaluator). The tangential part follows LAMMPS
// pair gran/hooke/history (dampflag 1): the history displacement grows by v_t dt, is
// projected onto the current tangent plane, and is reset on sliding so that
// k_t xi + m_eff gamma_t v_t equals the capped force.
#include "kernels/contact/hooke_params.hpp"
#include "kernels/types.hpp"

namespace tremor {

// What one contact exerts on grain i (the partner j gets -force).
struct ContactForce {
  Vec3 force;         // total force on i
  Vec3 torque_term;   // n x F_t: torque on i is -R_i (n x F_t), on j likewise -R_j (n x F_t)
  double normal = 0;  // signed normal force along n (positive = repulsive)
};

template <Damping Mode, bool Friction = true>
struct HookeHistory {
  static constexpr bool friction = Friction;
  HookeHistoryParams params;

  // Normal damping coefficient eta_n = m_eff gamma_n for a pair of effective mass m_eff.
  KOKKOS_INLINE_FUNCTION double normal_damping(double meff) const {
    if constexpr (Mode == Damping::restitution) {
      return params.damping * math::sqrt(params.kn * meff);
    } else {
      return params.damping * meff;
    }
  }

  // delta: x_i - x_j (minimum image); rsq = |delta|^2 with 0 < r < R_i + R_j.
  // vrel = v_i - v_j; wsum = R_i w_i + R_j w_j. shear: history, updated in place.
  KOKKOS_INLINE_FUNCTION ContactForce evaluate(const Vec3& delta, double rsq, double radsum, const Vec3& vrel,
                                               const Vec3& wsum, double meff, double dt, Vec3& shear) const {
    return evaluate_damped(delta, rsq, radsum, vrel, wsum, normal_damping(meff), dt, shear);
  }

  // evaluate() with eta_n = normal_damping(m_eff) given: the host pair kernel's SIMD batches
  // compute it in their own loop (kernels/contact/detail/pair_batch.hpp).
  KOKKOS_INLINE_FUNCTION ContactForce evaluate_damped(const Vec3& delta, double rsq, double radsum, const Vec3& vrel,
                                                      const Vec3& wsum, double eta_n, double dt, Vec3& shear) const {
    const double r = math::sqrt(rsq);
    const double rinv = 1.0 / r;
    const Vec3 n = delta * rinv;
    const double vn = dot(vrel, n);
    const double fn = params.kn * (radsum - r) - eta_n * vn;  // along n, on i
    ContactForce out;
    out.normal = fn;
    out.force = n * fn;
    if constexpr (Friction) {
      // relative tangential velocity at the contact point
      const Vec3 vt = vrel - n * vn - cross(wsum, n);
      shear += vt * dt;
      shear -= n * dot(shear, n);  // keep the history in the current tangent plane
      const double eta_t = eta_n * params.gammat_over_gamman;
      Vec3 ft = -(shear * params.kt + vt * eta_t);
      const double ft_max = params.friction * math::fabs(fn);
      const double ftsq = norm2(ft);
      // Without a branch, so that a loop over pairs vectorises (the host pair kernel,
      // kernels/contact/detail/pair_batch.hpp): every quantity is computed and the sliding
      // ones selected. Sticking, scale = 1 and ft * 1 is ft exactly; the square root only
      // ever sees ftsq > 0 or 1, so nothing divides by zero.
      const bool slide = ftsq > ft_max * ft_max;
      const double capped = ft_max / math::sqrt(slide ? ftsq : 1.0);
      const double scale = slide ? capped : 1.0;
      // sliding: the history becomes the one that gives exactly the capped force
      const Vec3 reset = (shear + vt * (eta_t / params.kt)) * scale - vt * (eta_t / params.kt);
      shear = Vec3{slide ? reset.x : shear.x, slide ? reset.y : shear.y, slide ? reset.z : shear.z};
      ft = ft * scale;
      out.force += ft;
      out.torque_term = cross(n, ft);
    }
    return out;
  }

  // The force evaluate_damped() returned, rebuilt from the history it left in `shear`
  // (already grown by v_t dt, projected and, on sliding, reset): the normal part is
  // recomputed, the tangential part is -(k_t shear + eta_t v_t). For a sticking contact
  // that is the same expression on the same numbers, so bit for bit the force of the step;
  // for a sliding one the reset history gives the capped force up to rounding.
  KOKKOS_INLINE_FUNCTION Vec3 force_from_history(const Vec3& delta, double rsq, double radsum, const Vec3& vrel,
                                                 const Vec3& wsum, double eta_n, const Vec3& shear) const {
    const double r = math::sqrt(rsq);
    const double rinv = 1.0 / r;
    const Vec3 n = delta * rinv;
    const double vn = dot(vrel, n);
    const double fn = params.kn * (radsum - r) - eta_n * vn;
    Vec3 force = n * fn;
    if constexpr (Friction) {
      const Vec3 vt = vrel - n * vn - cross(wsum, n);
      const double eta_t = eta_n * params.gammat_over_gamman;
      force += -(shear * params.kt + vt * eta_t);
    }
    return force;
  }
};

}  // namespace tremor
