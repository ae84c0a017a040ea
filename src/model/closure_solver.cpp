// Finite-difference Newton solver of the closure (docs/model.md, "Discretisation").
#include "src/model/closure_solver.hpp"

#include <Eigen/SparseCore>
#include <Eigen/SparseLU>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace tremor::model {
namespace {

using Index = Eigen::Index;
using Vector = Eigen::VectorXd;
using SparseMatrix = Eigen::SparseMatrix<double>;

// Updates below this (same measure as the tolerance) are taken whole, without asking the
// residual to fall: Newton is then in its quadratic regime and the residual may sit at
// rounding level.
constexpr double kSmallUpdate = 1e-6;
constexpr double kSmallestDamping = 1.0 / (1 << 30);
// A transient step that fails is split in halves, at most this many times (2^8 substeps).
constexpr int kMaxStepHalvings = 8;

void check_problem(const ClosureLaw& law, const ClosureProblem& p) {
  if (p.points < 3) throw std::invalid_argument(fmt::format("the grid needs at least 3 points, got {}", p.points));
  if (!(std::isfinite(p.height) && p.height > 0))
    throw std::invalid_argument(fmt::format("the height H = {} must be > 0", p.height));
  if (p.wall_theta && !(std::isfinite(*p.wall_theta) && *p.wall_theta > 0))
    throw std::invalid_argument(fmt::format("the wall temperature Theta0 = {} must be > 0", *p.wall_theta));
  if (!(law.z0 > 0 && law.source_prefactor > 0 && law.source_exponent > 0))
    throw std::invalid_argument("the closure needs z0 > 0, c > 0 and a > 0");
  if (!(p.newton.tolerance > 0 && p.newton.max_iterations > 0))
    throw std::invalid_argument("Newton's method needs a tolerance > 0 and max_iterations > 0");
  if (!p.prescribed_I) {
    if (!(p.wall_inertial_number >= law.friction.I_min() && p.wall_inertial_number <= law.friction.I_max()))
      throw std::invalid_argument(fmt::format("I_wall = {} must lie in the range of F, I in [{}, {}]",
                                              p.wall_inertial_number, law.friction.I_min(), law.friction.I_max()));
  }
}

// The discrete system R(u) = 0 for u = (Theta_0 .. Theta_{n-1}[, ln mu_wall]).
class System {
 public:
  System(const ClosureLaw& law, const ClosureProblem& problem)
      : law_(law),
        problem_(problem),
        nodes_(static_cast<Index>(problem.points)),
        coupled_(!problem.prescribed_I),
        h_(problem.height / static_cast<double>(problem.points - 1)),
        k_(law.z0 * law.z0 / (h_ * h_)) {
    z_.resize(problem.points);
    for (std::size_t j = 0; j < problem.points; ++j) z_[j] = static_cast<double>(j) * h_;
    z_.back() = problem.height;
    extra_.assign(problem.points, 0.0);
    if (problem.extra_source)
      for (std::size_t j = 0; j < problem.points; ++j) extra_[j] = problem.extra_source(z_[j]);
    if (!coupled_) {
      prescribed_.resize(problem.points);
      for (std::size_t j = 0; j < problem.points; ++j) {
        prescribed_[j] = problem.prescribed_I(z_[j]);
        if (!(std::isfinite(prescribed_[j]) && prescribed_[j] >= 0))
          throw std::invalid_argument(fmt::format("the prescribed I({}) = {} must be >= 0", z_[j], prescribed_[j]));
      }
    }
    wall_theta_ = problem.wall_theta.value_or(0.0);
    // Theta scale for the velocity row of the residual (the other rows are in Theta units).
    const double plateau =
        law.source_prefactor *
        std::pow(coupled_ ? problem.wall_inertial_number : *std::max_element(prescribed_.begin(), prescribed_.end()),
                 law.source_exponent);
    theta_scale_ = std::max(plateau, wall_theta_);
    if (!(theta_scale_ > 0)) theta_scale_ = 1;
    old_theta_ = Vector::Zero(nodes_);
  }

  Index size() const { return nodes_ + (coupled_ ? 1 : 0); }
  bool coupled() const { return coupled_; }
  const std::vector<double>& z() const { return z_; }
  double plateau_at(std::size_t j) const {
    const double I = coupled_ ? problem_.wall_inertial_number : prescribed_[j];
    return law_.source_prefactor * std::pow(I, law_.source_exponent);
  }

  // Backward Euler: (Theta - old) * mass is subtracted from the right-hand side, mass = 1/(B dt).
  void set_time_step(double mass, const Vector& old_theta) {
    mass_ = mass;
    old_theta_ = old_theta;
  }
  void set_wall_theta(double theta0) { wall_theta_ = theta0; }
  double wall_theta() const { return wall_theta_; }

  // I(z_j) and its derivatives; false (with a reason) if Theta_j <= 0 or mu Theta^alpha leaves F's range.
  struct NodeShear {
    double I = 0, dI_dtheta = 0, dI_dy = 0;
  };
  bool shear_at(std::size_t j, double theta, double y, NodeShear& out) const {
    if (!coupled_) {
      out = {prescribed_[j], 0, 0};
      return true;
    }
    if (!(theta > 0)) {
      failure_ = fmt::format("Theta({}) = {} is not positive", z_[j], theta);
      return false;
    }
    const double alpha = law_.friction.alpha();
    const double target = y + alpha * std::log(theta);
    const std::optional<double> x = law_.friction.inverse_ln_I(target);
    if (!x) {
      failure_ = fmt::format(
          "mu_wall Theta^alpha = {:.6g} at z = {:.6g} is outside the range of F, [{:.6g}, {:.6g}] "
          "(I in [{}, {}])",
          std::exp(target), z_[j], std::exp(law_.friction.ln_F_min()), std::exp(law_.friction.ln_F_max()),
          law_.friction.I_min(), law_.friction.I_max());
      return false;
    }
    const double I = std::exp(*x);
    const double inverse_slope = 1 / law_.friction.slope(*x);
    out = {I, I * inverse_slope * alpha / theta, I * inverse_slope};
    return true;
  }

  // The slip of one wall and its derivatives (Theta_wall > 0 is checked by shear_at first).
  struct Slip {
    double I = 0, dI_dy = 0, dI_dtheta = 0;
  };
  static Slip slip_at(const std::array<double, 3>& g, double y, double theta_wall) {
    const double I = std::exp(g[0] + g[1] * y + g[2] * std::log(theta_wall));
    return {I, g[1] * I, g[2] * I / theta_wall};
  }
  double total_slip(const Vector& theta, double y) const {
    if (!law_.slip) return 0;
    return slip_at(law_.slip->bottom, y, theta(0)).I + slip_at(law_.slip->top, y, theta(nodes_ - 1)).I;
  }

  // Residual (and Jacobian if `jacobian` is non-null); false if u is not admissible.
  bool evaluate(const Vector& u, Vector& residual, SparseMatrix* jacobian) const {
    const Index n = nodes_;
    const double y = coupled_ ? u(n) : 0.0;
    const double c = law_.source_prefactor, a = law_.source_exponent;
    residual.resize(size());
    std::vector<Eigen::Triplet<double>> entries;
    if (jacobian != nullptr) entries.reserve(static_cast<std::size_t>(5 * n + 2));
    const double row_scale = 1 / (1 + 2 * k_ + mass_);
    double integral = 0, d_integral_dy = 0;
    for (Index j = 0; j < n; ++j) {
      const auto node = static_cast<std::size_t>(j);
      NodeShear shear;
      if (!shear_at(node, u(j), y, shear)) return false;
      const double source = c * std::pow(shear.I, a);
      // d(c I^a)/dX = a c I^(a-1) dI/dX; written with source/I to stay finite at I = 0.
      const double dsource_dI = shear.I > 0 ? a * source / shear.I : 0.0;
      const double trapezoid_weight = (j == 0 || j == n - 1) ? 0.5 * h_ : h_;
      integral += trapezoid_weight * shear.I;
      d_integral_dy += trapezoid_weight * shear.dI_dy;
      if (coupled_ && jacobian != nullptr) {
        entries.emplace_back(
            n, j,
            theta_scale_ * trapezoid_weight * shear.dI_dtheta / (problem_.height * problem_.wall_inertial_number));
      }

      const bool dirichlet_bottom = j == 0 && problem_.wall_theta.has_value();
      const bool equilibrium_top = j == n - 1 && problem_.top == TopBoundary::equilibrium;
      if (dirichlet_bottom) {
        residual(j) = u(j) - wall_theta_;
        if (jacobian != nullptr) entries.emplace_back(j, j, 1.0);
        continue;
      }
      if (equilibrium_top) {
        residual(j) = u(j) - source;
        if (jacobian != nullptr) {
          entries.emplace_back(j, j, 1.0 - dsource_dI * shear.dI_dtheta);
          if (coupled_) entries.emplace_back(j, n, -dsource_dI * shear.dI_dy);
        }
        continue;
      }
      // z0^2 Theta'' with the three-point stencil; at a zero-flux wall the mirror node
      // Theta_{-1} = Theta_1 (or Theta_n = Theta_{n-2}) keeps second order.
      double laplacian = 0;
      double d_left = 0, d_right = 0;
      if (j == 0) {
        laplacian = 2 * (u(1) - u(0));
        d_right = 2;
      } else if (j == n - 1) {
        laplacian = 2 * (u(j - 1) - u(j));
        d_left = 2;
      } else {
        laplacian = u(j - 1) - 2 * u(j) + u(j + 1);
        d_left = d_right = 1;
      }
      residual(j) = row_scale * (k_ * laplacian - u(j) + source + extra_[node] - mass_ * (u(j) - old_theta_(j)));
      if (jacobian != nullptr) {
        entries.emplace_back(j, j, row_scale * (-2 * k_ - 1 - mass_ + dsource_dI * shear.dI_dtheta));
        if (d_left != 0) entries.emplace_back(j, j - 1, row_scale * k_ * d_left);
        if (d_right != 0) entries.emplace_back(j, j + 1, row_scale * k_ * d_right);
        if (coupled_) entries.emplace_back(j, n, row_scale * dsource_dI * shear.dI_dy);
      }
    }
    if (coupled_) {
      const double scale = theta_scale_ / (problem_.height * problem_.wall_inertial_number);
      double slip = 0, d_slip_dy = 0, d_slip_bottom = 0, d_slip_top = 0;
      if (law_.slip) {
        // I_s = exp(g0 + g1 y + g2 ln Theta_wall) at each wall, times d = 1.
        const Slip bottom = slip_at(law_.slip->bottom, y, u(0)), top = slip_at(law_.slip->top, y, u(n - 1));
        slip = bottom.I + top.I;
        d_slip_dy = bottom.dI_dy + top.dI_dy;
        d_slip_bottom = bottom.dI_dtheta;
        d_slip_top = top.dI_dtheta;
      }
      residual(n) = scale * (integral + slip - problem_.height * problem_.wall_inertial_number);
      if (jacobian != nullptr) {
        entries.emplace_back(n, n, scale * (d_integral_dy + d_slip_dy));
        if (law_.slip) {
          entries.emplace_back(n, 0, scale * d_slip_bottom);
          entries.emplace_back(n, n - 1, scale * d_slip_top);
        }
      }
    }
    if (jacobian != nullptr) {
      jacobian->resize(size(), size());
      jacobian->setFromTriplets(entries.begin(), entries.end());
    }
    return true;
  }

  // Mean of I over the gap for ln mu_wall = y; NaN if not admissible.
  double mean_I(const Vector& theta, double y) const {
    double integral = 0;
    for (Index j = 0; j < nodes_; ++j) {
      NodeShear shear;
      if (!shear_at(static_cast<std::size_t>(j), theta(j), y, shear)) return std::nan("");
      integral += ((j == 0 || j == nodes_ - 1) ? 0.5 * h_ : h_) * shear.I;
    }
    return (integral + total_slip(theta, y)) / problem_.height;
  }

  // ln mu_wall that gives I_wall for this Theta (bisection; mean I increases with mu_wall).
  std::optional<double> matching_y(const Vector& theta) const {
    const double alpha = law_.friction.alpha();
    double lo = -1e300, hi = 1e300;
    for (Index j = 0; j < nodes_; ++j) {
      if (!(theta(j) > 0)) {
        failure_ = fmt::format("Theta({}) = {} is not positive", z_[static_cast<std::size_t>(j)], theta(j));
        return std::nullopt;
      }
      lo = std::max(lo, law_.friction.ln_F_min() - alpha * std::log(theta(j)));
      hi = std::min(hi, law_.friction.ln_F_max() - alpha * std::log(theta(j)));
    }
    const double target = problem_.wall_inertial_number;
    if (lo > hi || !(mean_I(theta, lo) <= target) || !(mean_I(theta, hi) >= target)) {
      failure_ =
          fmt::format("Theta(z) from {:.6g} to {:.6g} with I_wall = {} needs I outside the range of F, I in [{}, {}]",
                      theta.minCoeff(), theta.maxCoeff(), target, law_.friction.I_min(), law_.friction.I_max());
      return std::nullopt;
    }
    for (int i = 0; i < 200 && hi - lo > 1e-15 * (1 + std::abs(lo)); ++i) {
      const double mid = 0.5 * (lo + hi);
      if (mean_I(theta, mid) < target)
        lo = mid;
      else
        hi = mid;
    }
    return 0.5 * (lo + hi);
  }

  ClosureState state(const Vector& u) const {
    ClosureState s;
    s.z = z_;
    s.theta.resize(problem_.points);
    s.inertial_number.resize(problem_.points);
    const double y = coupled_ ? u(nodes_) : 0.0;
    for (std::size_t j = 0; j < problem_.points; ++j) {
      s.theta[j] = u(static_cast<Index>(j));
      NodeShear shear;
      if (!shear_at(j, s.theta[j], y, shear)) throw ClosureError("closure state outside F's range: " + failure_);
      s.inertial_number[j] = shear.I;
    }
    if (coupled_) {
      s.mu_wall = std::exp(y);
      if (law_.slip) {
        s.slip_bottom = slip_at(law_.slip->bottom, y, s.theta.front()).I;
        s.slip_top = slip_at(law_.slip->top, y, s.theta.back()).I;
      }
    }
    return s;
  }

  const std::string& failure() const { return failure_; }
  void set_failure(std::string text) const { failure_ = std::move(text); }

 private:
  const ClosureLaw& law_;
  const ClosureProblem& problem_;
  Index nodes_;
  bool coupled_;
  double h_, k_;
  std::vector<double> z_, extra_, prescribed_;
  double wall_theta_ = 0, theta_scale_ = 1, mass_ = 0;
  Vector old_theta_;
  mutable std::string failure_;
};

struct NewtonOutcome {
  bool converged = false;
  int iterations = 0;
  double last_update = 0;
};

// The convergence measure of an update: max relative change of Theta, change of ln mu_wall.
double update_size(const System& system, const Vector& u, const Vector& step) {
  double size = 0;
  const Index nodes = system.coupled() ? u.size() - 1 : u.size();
  for (Index j = 0; j < nodes; ++j) size = std::max(size, std::abs(step(j)) / std::max(std::abs(u(j)), 1e-300));
  if (system.coupled()) size = std::max(size, std::abs(step(nodes)));
  return size;
}

// Damped Newton from u (changed in place); the reason of a failure is in system.failure().
NewtonOutcome newton(const System& system, Vector& u, const NewtonSettings& settings) {
  NewtonOutcome out;
  system.set_failure("");
  Vector residual, trial_residual;
  SparseMatrix jacobian;
  Eigen::SparseLU<SparseMatrix, Eigen::COLAMDOrdering<int>> lu;
  bool pattern_known = false;
  if (!system.evaluate(u, residual, &jacobian)) return out;
  for (out.iterations = 1; out.iterations <= settings.max_iterations; ++out.iterations) {
    if (!pattern_known) {
      lu.analyzePattern(jacobian);
      pattern_known = true;
    }
    lu.factorize(jacobian);
    if (lu.info() != Eigen::Success) {
      system.set_failure("the Jacobian is singular (" + lu.lastErrorMessage() + ")");
      return out;
    }
    const Vector step = lu.solve(-residual);
    if (!step.allFinite()) {
      system.set_failure("the Newton step is not finite");
      return out;
    }
    const double full_size = update_size(system, u, step);
    const double norm = residual.norm();
    double damping = 1;
    Vector trial;
    system.set_failure("");
    for (;; damping *= 0.5) {
      if (damping < kSmallestDamping) {
        system.set_failure(fmt::format("the line search found no step that lowers the residual {} ({})", norm,
                                       system.failure().empty() ? "rounding" : system.failure()));
        return out;
      }
      trial = u + damping * step;
      if (!system.evaluate(trial, trial_residual, nullptr)) continue;
      if (full_size <= kSmallUpdate || trial_residual.norm() <= (1 - 1e-4 * damping) * norm) break;
    }
    out.last_update = damping * full_size;
    u = trial;
    if (!system.evaluate(u, residual, &jacobian)) return out;  // cannot happen: trial was admissible
    if (out.last_update <= settings.tolerance) {
      out.converged = true;
      return out;
    }
  }
  out.iterations = settings.max_iterations;
  system.set_failure(fmt::format("no convergence in {} iterations (last update {}, tolerance {})",
                                 settings.max_iterations, out.last_update, settings.tolerance));
  return out;
}

// Initial Theta: the analytic solution of the linear problem with the plateau c I^a.
Vector initial_theta(const System& system, const ClosureProblem& problem, double z0) {
  const auto n = static_cast<Index>(problem.points);
  Vector theta(n);
  const double H = problem.height;
  for (Index j = 0; j < n; ++j) {
    const auto node = static_cast<std::size_t>(j);
    const double z = system.z()[node];
    const double plateau = system.plateau_at(node);
    double value = plateau;
    if (problem.wall_theta) {
      const double shape = problem.top == TopBoundary::zero_flux
                               ? std::exp(-z / z0) * (1 + std::exp(-2 * (H - z) / z0)) / (1 + std::exp(-2 * H / z0))
                               : std::exp(-z / z0) * (1 - std::exp(-2 * (H - z) / z0)) / (1 - std::exp(-2 * H / z0));
      value = plateau + (system.wall_theta() - plateau) * shape;
    }
    // Keep the guess positive where a prescribed I vanishes.
    theta(j) = value > 0 ? value : std::max(system.wall_theta(), 1e-12) * 1e-6;
  }
  return theta;
}

// Builds the Newton start (Theta, ln mu_wall) for a Theta profile; false if outside F's range.
bool make_start(const System& system, const Vector& theta, Vector& u) {
  u.resize(system.size());
  u.head(theta.size()) = theta;
  if (!system.coupled()) return true;
  const std::optional<double> y = system.matching_y(theta);
  if (!y) return false;
  u(theta.size()) = *y;
  return true;
}

// The Newton start after the wall temperature changed: Theta_0 takes the new value (its row
// then holds from the start instead of being approached by damped steps) and mu_wall is
// matched again to I_wall; the unchanged state if that is not admissible.
Vector with_wall_value(const System& system, const Vector& u, const ClosureProblem& problem) {
  if (!problem.wall_theta) return u;
  Vector theta = u.head(static_cast<Index>(problem.points));
  theta(0) = system.wall_theta();
  Vector start;
  if (!make_start(system, theta, start)) return u;
  return start;
}

SteadySolution solution_from(const System& system, const Vector& u, const NewtonOutcome& outcome, int continuation) {
  SteadySolution s;
  static_cast<ClosureState&>(s) = system.state(u);
  s.newton_iterations = outcome.iterations;
  s.continuation_steps = continuation;
  s.last_update = outcome.last_update;
  return s;
}

}  // namespace

SteadySolution solve_steady(const ClosureLaw& law, const ClosureProblem& problem) {
  check_problem(law, problem);
  System system(law, problem);
  Vector u;
  std::string first_failure;
  if (make_start(system, initial_theta(system, problem, law.z0), u)) {
    const NewtonOutcome outcome = newton(system, u, problem.newton);
    if (outcome.converged) return solution_from(system, u, outcome, 0);
  }
  first_failure = system.failure();
  if (!system.coupled() || !problem.wall_theta)
    throw ClosureError("the steady closure did not converge: " + first_failure);

  // Continuation from the homogeneous no-vibration state (Theta = c I_wall^a, an exact
  // solution) to the requested wall temperature, geometrically in Theta0.
  const double target = *problem.wall_theta;
  const double start = system.plateau_at(0);
  Vector theta = Vector::Constant(static_cast<Index>(problem.points), start);
  system.set_wall_theta(start);
  if (!make_start(system, theta, u)) throw ClosureError("the steady closure has no start: " + system.failure());
  double reached = 0, step = 0.25;
  int steps = 0;
  NewtonOutcome outcome;
  while (reached < 1) {
    const double next = std::min(1.0, reached + step);
    system.set_wall_theta(start * std::pow(target / start, next));
    Vector trial = with_wall_value(system, u, problem);
    outcome = newton(system, trial, problem.newton);
    ++steps;
    if (outcome.converged) {
      u = trial;
      reached = next;
      step = std::min(0.5, 1.5 * step);
    } else {
      step *= 0.5;
      if (step < 1e-3)
        throw ClosureError(fmt::format(
            "the steady closure did not converge at Theta0 = {} (from the initial guess: {}; continuation from the "
            "no-vibration state stalled at Theta0 = {}: {})",
            target, first_failure, start * std::pow(target / start, reached), system.failure()));
    }
  }
  return solution_from(system, u, outcome, steps);
}

namespace {

// A backward-Euler step of length dt from u (replaced by the new state); a step whose Newton
// solve fails is done as two half steps, down to `halvings` levels. False if that fails too.
bool advance(System& system, const ClosureProblem& problem, double rate, double dt, int halvings, Vector& u,
             int& iterations) {
  const auto n = static_cast<Index>(problem.points);
  system.set_time_step(1 / (rate * dt), u.head(n));
  Vector next = with_wall_value(system, u, problem);
  const NewtonOutcome outcome = newton(system, next, problem.newton);
  iterations += outcome.iterations;
  if (outcome.converged) {
    u = next;
    return true;
  }
  if (halvings == 0) return false;
  Vector half = u;
  if (!advance(system, problem, rate, 0.5 * dt, halvings - 1, half, iterations)) return false;
  if (!advance(system, problem, rate, 0.5 * dt, halvings - 1, half, iterations)) return false;
  u = half;
  return true;
}

}  // namespace

TransientSolution solve_transient(const ClosureLaw& law, const ClosureProblem& problem,
                                  const TransientSettings& settings) {
  check_problem(law, problem);
  if (!(settings.rate > 0 && settings.dt > 0 && settings.t_end > 0 && std::isfinite(settings.t_end)))
    throw std::invalid_argument("the transient needs rate > 0, dt > 0 and t_end > 0");
  System system(law, problem);
  const auto n = static_cast<Index>(problem.points);
  Vector theta(n);
  if (settings.initial_theta.empty()) {
    for (Index j = 0; j < n; ++j) theta(j) = system.plateau_at(static_cast<std::size_t>(j));
  } else {
    if (settings.initial_theta.size() != problem.points)
      throw std::invalid_argument(fmt::format("the initial Theta has {} values for {} grid points",
                                              settings.initial_theta.size(), problem.points));
    for (Index j = 0; j < n; ++j) theta(j) = settings.initial_theta[static_cast<std::size_t>(j)];
  }
  Vector u;
  if (!make_start(system, theta, u)) throw ClosureError("the initial state is not admissible: " + system.failure());

  const auto steps = static_cast<long>(std::ceil(settings.t_end / settings.dt - 1e-9));
  TransientSolution out;
  out.dt = settings.t_end / static_cast<double>(steps);
  const long stride = std::max(
      1L, static_cast<long>(std::ceil(static_cast<double>(steps) /
                                      static_cast<double>(std::max<std::size_t>(settings.max_frames, 2) - 1))));
  auto record = [&](long step) {
    const double t = static_cast<double>(step) * out.dt;
    out.time.push_back(t);
    out.mu_wall.push_back(system.coupled() ? std::exp(u(n)) : std::nan(""));
    if (step % stride == 0 || step == steps) {
      out.frame_time.push_back(t);
      out.frame_theta.emplace_back(u.data(), u.data() + n);
    }
  };
  record(0);
  for (long step = 1; step <= steps; ++step) {
    if (!advance(system, problem, settings.rate, out.dt, kMaxStepHalvings, u, out.newton_iterations))
      throw ClosureError(
          fmt::format("the transient step to t = {} did not converge, even in {} substeps (try a "
                      "smaller dt): {}",
                      static_cast<double>(step) * out.dt, 1 << kMaxStepHalvings, system.failure()));
    record(step);
  }
  out.final_state = system.state(u);
  return out;
}

std::vector<double> cumulative_trapezoid(const std::vector<double>& z, const std::vector<double>& f) {
  if (z.size() != f.size()) throw std::invalid_argument("cumulative_trapezoid: z and f differ in size");
  std::vector<double> out(z.size(), 0.0);
  for (std::size_t j = 1; j < z.size(); ++j) out[j] = out[j - 1] + 0.5 * (z[j] - z[j - 1]) * (f[j] + f[j - 1]);
  return out;
}

}  // namespace tremor::model
