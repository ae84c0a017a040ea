#pragma once
// The heat-equation closure of physics.md section 5 in one dimension between the walls:
//   dTheta/dt = D d2Theta/dz2 - B Theta + A_s I(z)^a,   z in [0, H] (z in d from the vibrating wall),
// divided by B: (1/B) dTheta/dt = z0^2 Theta'' - Theta + c I^a with z0^2 = D/B, c = A_s/B.
// Coupled with mu(I, Theta) = F(I) Theta^(-alpha) and the uniform shear stress of steady
// simple shear (mu(z) = mu_wall), so I(z) = F^(-1)(mu_wall Theta(z)^alpha), and mu_wall is
// fixed by the mean of I over the gap (the top-wall speed). Second-order finite
// differences on a uniform grid, Newton's method with Eigen's sparse LU for the steady
// state, backward Euler with a Newton solve per step for the transient. docs/model.md
// gives the equations, the boundary conditions and the convergence criterion.
#include <array>
#include <cstddef>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>
#include <vector>

#include "src/model/friction_law.hpp"

namespace tremor::model {

// The solver failed (Newton did not converge, I left F's range, singular Jacobian);
// the message says where and why.
class ClosureError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Slip at the walls: the grains next to a wall slide over it by u_s = I_s d sqrt(p/rho),
// ln I_s = g0 + g1 ln mu_wall + g2 ln Theta(wall), with Theta(wall) the closure's Theta at
// that wall (docs/model.md, "Wall slip").
struct SlipLaw {
  std::array<double, 3> bottom{};  // the vibrating wall, z = 0
  std::array<double, 3> top{};     // the sheared wall, z = H
};

// The closure's constitutive numbers in the units of the model (d, t_p).
struct ClosureLaw {
  double z0 = 1;                 // sqrt(D/B) [d]
  double source_prefactor = 1;   // c = A_s/B
  double source_exponent = 1.5;  // a
  FrictionLaw friction{0.0, std::array<double, 3>{0.0, 1.0, 0.0}, 1e-6, 1.0};
  std::optional<SlipLaw> slip = std::nullopt;  // none: no slip, u(0) = 0 and u(H) = v
};

// Condition at the sheared (top) wall z = H.
enum class TopBoundary {
  zero_flux,    // dTheta/dz = 0: the sheared wall neither heats nor cools the flow (default)
  equilibrium,  // Theta(H) = c I(H)^a: the local homogeneous-shear value
};

struct NewtonSettings {
  // Converged when the last Newton update satisfies max_j |dTheta_j| / Theta_j <= tolerance
  // and |d ln mu_wall| <= tolerance.
  double tolerance = 1e-10;
  int max_iterations = 50;
};

struct ClosureProblem {
  double height = 10;        // H [d]
  std::size_t points = 201;  // grid nodes z_j = j H / (points - 1), both walls included (>= 3)
  // Theta(0) = wall_theta at the vibrating wall; none (no vibration): dTheta/dz = 0 at z = 0.
  std::optional<double> wall_theta;
  TopBoundary top = TopBoundary::zero_flux;
  // Coupled mode: I_wall = v d / (H sqrt(p/rho)) (> 0) = ((1/H) integral of I(z) dz plus the
  // slip I_s at both walls times d/H, with a slip law).
  double wall_inertial_number = 1e-3;
  // If set, I(z) is prescribed and there is no coupling (no mu_wall): the linear problem,
  // for tests and for studies of the temperature equation alone.
  std::function<double(double z)> prescribed_I;
  // If set, added to the right-hand side z0^2 Theta'' - Theta + c I^a (a forcing for
  // manufactured solutions; not in the equilibrium condition at the top wall).
  std::function<double(double z)> extra_source;
  NewtonSettings newton;
};

struct ClosureState {
  std::vector<double> z;                                      // [d]
  std::vector<double> theta;                                  // Theta(z_j)
  std::vector<double> inertial_number;                        // I(z_j)
  double mu_wall = std::numeric_limits<double>::quiet_NaN();  // NaN when I is prescribed
  // The slip at each wall as I_s (u_s = I_s d sqrt(p/rho)); 0 without a slip law.
  double slip_bottom = 0, slip_top = 0;
};

struct SteadySolution : ClosureState {
  int newton_iterations = 0;   // in the last (or only) Newton solve
  int continuation_steps = 0;  // 0: solved directly from the initial guess
  double last_update = 0;      // the convergence measure of the last iteration
};

// The steady state. Throws ClosureError when it cannot be found, std::invalid_argument for
// an ill-posed problem (points < 3, H <= 0, Theta0 <= 0, I_wall outside F's range, ...).
SteadySolution solve_steady(const ClosureLaw& law, const ClosureProblem& problem);

struct TransientSettings {
  double rate = 1;  // B, in the inverse of the unit of dt and t_end
  double dt = 0.1;  // time step; rounded down so that a whole number of steps ends at t_end
  double t_end = 10;
  // Theta at t = 0 on the grid; empty: the no-vibration state c I^a (I = I_wall, or the
  // prescribed I(z)). A wall temperature then takes effect from the first step.
  std::vector<double> initial_theta;
  std::size_t max_frames = 201;  // Theta(z) profiles kept, evenly spaced in steps, both ends included
};

struct TransientSolution {
  ClosureState final_state;
  std::vector<double> time;     // t_n for n = 0..steps
  std::vector<double> mu_wall;  // mu_wall(t_n) (NaN when I is prescribed)
  std::vector<double> frame_time;
  std::vector<std::vector<double>> frame_theta;
  double dt = 0;              // the step used
  int newton_iterations = 0;  // over all steps
};

// Backward Euler from the initial state to t_end; mu_wall follows Theta instantaneously
// (uniform stress at every instant). Throws ClosureError naming the time of a failed step.
TransientSolution solve_transient(const ClosureLaw& law, const ClosureProblem& problem,
                                  const TransientSettings& settings);

// integral_0^{z_j} f dz by the trapezoidal rule, for every node (first element 0).
std::vector<double> cumulative_trapezoid(const std::vector<double>& z, const std::vector<double>& f);

}  // namespace tremor::model
