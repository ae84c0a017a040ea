// `tremor model` (src/model): the closure solver against analytic and manufactured
// solutions with measured convergence orders, the transient, the coupled solve, the
// calibration reader's refusals and the reports.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstddef>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "src/config/config.hpp"
#include "src/model/calibration.hpp"
#include "src/model/closure_solver.hpp"
#include "src/model/friction_law.hpp"
#include "src/model/model_command.hpp"
#include "tests/support/temp_dir.hpp"

using namespace tremor;
using namespace tremor::model;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A frictional closure with a curved F (c2 != 0) that increases over I in [1e-7, 1], with
// d ln F/d ln I > a alpha there: mu of the homogeneous state Theta = c I^a increases with I
// (no velocity weakening, so the steady state is unique).
constexpr std::array<double, 3> kCurvedF = {0.3, 0.3, -0.005};
ClosureLaw curved_law(double alpha = 1.0 / 6.0) {
  return ClosureLaw{2.0, 30.0, 1.5, FrictionLaw(alpha, kCurvedF, 1e-7, 1.0)};
}

// ln I with ln F(ln I) = g, from the quadratic formula (independent of FrictionLaw's Newton).
double inverse_by_formula(const std::array<double, 3>& c, double g) {
  if (c[2] == 0) return (g - c[0]) / c[1];
  const double disc = c[1] * c[1] - 4 * c[2] * (c[0] - g);
  return 2 * (g - c[0]) / (c[1] + std::sqrt(disc));  // the root on the increasing branch
}

double max_abs_error(const ClosureState& s, const std::function<double(double)>& exact) {
  double e = 0;
  for (std::size_t j = 0; j < s.z.size(); ++j) e = std::max(e, std::abs(s.theta[j] - exact(s.z[j])));
  return e;
}

// Observed orders log2(e_N / e_2N) of a sequence of errors on grids halving h.
std::vector<double> orders(const std::vector<double>& errors) {
  std::vector<double> out;
  for (std::size_t i = 1; i < errors.size(); ++i) out.push_back(std::log2(errors[i - 1] / errors[i]));
  return out;
}

// Grids of 20, 40, 80, 160 intervals.
const std::vector<std::size_t> kGrids = {21, 41, 81, 161};

void expect_second_order(const std::vector<double>& errors, const char* what) {
  const std::vector<double> p = orders(errors);
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_NEAR(p[i], 2.0, 0.1) << what << ": order between grids " << i << " and " << i + 1 << ", errors " << errors[i]
                                << " -> " << errors[i + 1];
  }
  std::printf("%s: errors", what);
  for (double e : errors) std::printf(" %.3e", e);
  std::printf("; orders");
  for (double o : p) std::printf(" %.3f", o);
  std::printf("\n");
}

// ---- FrictionLaw --------------------------------------------------------------------------

TEST(FrictionLaw, InverseRoundTripsAndRefusesOutOfRange) {
  const FrictionLaw F(1.0 / 6.0, kCurvedF, 1e-7, 1.0);
  for (double I : {1e-7, 3e-6, 1e-3, 0.2, 1.0}) {
    const auto x = F.inverse_ln_I(F.ln_F(std::log(I)));
    ASSERT_TRUE(x.has_value());
    EXPECT_NEAR(std::exp(*x) / I, 1.0, 1e-13) << I;
    EXPECT_NEAR(*x, inverse_by_formula(F.coefficients(), F.ln_F(std::log(I))), 1e-12);
  }
  EXPECT_FALSE(F.inverse_ln_I(F.ln_F_max() + 1e-6).has_value());
  EXPECT_FALSE(F.inverse_ln_I(F.ln_F_min() - 1e-6).has_value());
  EXPECT_FALSE(F.inverse_ln_I(std::nan("")).has_value());
  EXPECT_NEAR(F.mu(1e-3, 1e-2), std::exp(F.ln_F(std::log(1e-3))) * std::pow(1e-2, -1.0 / 6.0), 1e-15);
  // Decreasing somewhere in the range: refused.
  EXPECT_THROW(FrictionLaw(0.1, {0.0, 0.25, 0.05}, 1e-7, 1.0), std::invalid_argument);
}

// ---- the linear problem (prescribed, uniform I) --------------------------------------------

struct LinearCase {
  double z0 = 2, c = 1.0, a = 1.5, I = 1e-2, H = 10, theta0 = 0.2;
  double plateau() const { return c * std::pow(I, a); }
};

ClosureProblem linear_problem(const LinearCase& k, std::size_t points, TopBoundary top, bool vibrated = true) {
  ClosureProblem p;
  p.height = k.H;
  p.points = points;
  if (vibrated) p.wall_theta = k.theta0;
  p.top = top;
  const double I = k.I;
  p.prescribed_I = [I](double) { return I; };
  p.newton.tolerance = 1e-13;
  return p;
}

ClosureLaw linear_law(const LinearCase& k) { return ClosureLaw{k.z0, k.c, k.a, FrictionLaw(0.0, {0, 1, 0}, 1e-8, 1)}; }

TEST(ClosureSteady, ZeroFluxTopMatchesCoshSolutionToSecondOrder) {
  const LinearCase k;
  const double P = k.plateau();
  auto exact = [&](double z) { return P + (k.theta0 - P) * std::cosh((k.H - z) / k.z0) / std::cosh(k.H / k.z0); };
  std::vector<double> errors;
  for (std::size_t n : kGrids) {
    const SteadySolution s = solve_steady(linear_law(k), linear_problem(k, n, TopBoundary::zero_flux));
    EXPECT_LE(s.newton_iterations, 2);  // linear: one step, one to confirm
    EXPECT_TRUE(std::isnan(s.mu_wall));
    errors.push_back(max_abs_error(s, exact));
  }
  expect_second_order(errors, "Dirichlet / zero flux, cosh");
  EXPECT_LT(errors.back() / k.theta0, 1e-4);
  // For H >> z0 the finite-H correction vanishes: the exponential of the paper.
  LinearCase wide = k;
  wide.H = 40;
  const SteadySolution s = solve_steady(linear_law(wide), linear_problem(wide, 801, TopBoundary::zero_flux));
  const double err = max_abs_error(s, [&](double z) { return P + (wide.theta0 - P) * std::exp(-z / wide.z0); });
  EXPECT_LT(err / wide.theta0, 1e-4);
}

TEST(ClosureSteady, EquilibriumTopMatchesSinhSolutionToSecondOrder) {
  const LinearCase k;
  const double P = k.plateau();
  auto exact = [&](double z) { return P + (k.theta0 - P) * std::sinh((k.H - z) / k.z0) / std::sinh(k.H / k.z0); };
  std::vector<double> errors;
  for (std::size_t n : kGrids) {
    const SteadySolution s = solve_steady(linear_law(k), linear_problem(k, n, TopBoundary::equilibrium));
    EXPECT_NEAR(s.theta.back(), P, 1e-15);
    errors.push_back(max_abs_error(s, exact));
  }
  expect_second_order(errors, "Dirichlet / equilibrium, sinh");
}

TEST(ClosureSteady, NoVibrationGivesThePlateauEverywhere) {
  const LinearCase k;
  const SteadySolution s = solve_steady(linear_law(k), linear_problem(k, 41, TopBoundary::zero_flux, false));
  for (double t : s.theta) EXPECT_NEAR(t / k.plateau(), 1.0, 1e-12);
}

// ---- manufactured solutions with the coupled shear source -----------------------------------

struct Manufactured {
  ClosureLaw law = curved_law();
  double mu_wall = 0.3, H = 10;
  std::function<double(double)> theta, theta_zz;  // Theta_m and its second derivative
  bool vibrated = true;

  double inertial(double z) const {
    const double g = std::log(mu_wall) + law.friction.alpha() * std::log(theta(z));
    return std::exp(inverse_by_formula(law.friction.coefficients(), g));
  }
  // (1/H) integral I_m dz by composite Simpson (20000 intervals: exact to rounding here).
  double mean_inertial() const {
    const int n = 20000;
    double sum = inertial(0) + inertial(H);
    for (int i = 1; i < n; ++i) sum += (i % 2 == 1 ? 4 : 2) * inertial(H * i / n);
    return sum * (H / n) / 3 / H;
  }
  ClosureProblem problem(std::size_t points) const {
    ClosureProblem p;
    p.height = H;
    p.points = points;
    if (vibrated) p.wall_theta = theta(0);
    p.wall_inertial_number = mean_inertial();
    // Forcing that makes Theta_m exact: s = -(z0^2 Theta_m'' - Theta_m + c I_m^a).
    const Manufactured copy = *this;
    p.extra_source = [copy](double z) {
      const double z0 = copy.law.z0;
      return -(z0 * z0 * copy.theta_zz(z) - copy.theta(z) +
               copy.law.source_prefactor * std::pow(copy.inertial(z), copy.law.source_exponent));
    };
    p.newton.tolerance = 1e-13;
    return p;
  }
};

void check_manufactured(const Manufactured& m, const char* what) {
  std::vector<double> theta_errors, mu_errors;
  for (std::size_t n : kGrids) {
    const SteadySolution s = solve_steady(m.law, m.problem(n));
    double e = 0;
    for (std::size_t j = 0; j < s.z.size(); ++j) e = std::max(e, std::abs(s.theta[j] / m.theta(s.z[j]) - 1));
    theta_errors.push_back(e);
    mu_errors.push_back(std::abs(s.mu_wall / m.mu_wall - 1));
  }
  expect_second_order(theta_errors, (std::string(what) + ", Theta").c_str());
  expect_second_order(mu_errors, (std::string(what) + ", mu_wall").c_str());
  EXPECT_LT(theta_errors.back(), 1e-3);
}

TEST(ClosureSteady, ManufacturedSolutionWithShearSourceVibrated) {
  Manufactured m;
  const double P = 1e-3, theta0 = 0.05, ell = 1.3, q = 5e-4, H = m.H;
  m.theta = [=](double z) {
    return P + (theta0 - P) * std::cosh((H - z) / ell) / std::cosh(H / ell) + q * (1 - std::cos(kPi * z / H));
  };
  m.theta_zz = [=](double z) {
    return (theta0 - P) * std::cosh((H - z) / ell) / std::cosh(H / ell) / (ell * ell) +
           q * (kPi / H) * (kPi / H) * std::cos(kPi * z / H);
  };
  // The shear source is comparable to Theta in the bulk, so the coupling matters.
  const double source_bulk = m.law.source_prefactor * std::pow(m.inertial(H), m.law.source_exponent);
  EXPECT_GT(source_bulk / m.theta(H), 0.1);
  check_manufactured(m, "manufactured, vibrated");
}

TEST(ClosureSteady, ManufacturedSolutionWithShearSourceZeroFluxBothWalls) {
  Manufactured m;
  m.vibrated = false;
  const double P = 2e-3, H = m.H;
  m.theta = [=](double z) { return P * (1 + 0.5 * std::cos(kPi * z / H)); };
  m.theta_zz = [=](double z) { return -P * 0.5 * (kPi / H) * (kPi / H) * std::cos(kPi * z / H); };
  check_manufactured(m, "manufactured, zero flux");
}

// ---- coupled solve ----------------------------------------------------------------------------

TEST(ClosureCoupled, AlphaZeroGivesUniformIAndTheLinearSolution) {
  ClosureLaw law = curved_law(0.0);
  law.source_prefactor = 1.0;
  const double I_wall = 1e-2, theta0 = 0.2, H = 10, z0 = law.z0;
  const double P = std::pow(I_wall, 1.5);
  auto exact = [&](double z) { return P + (theta0 - P) * std::cosh((H - z) / z0) / std::cosh(H / z0); };
  std::vector<double> errors;
  for (std::size_t n : kGrids) {
    ClosureProblem p;
    p.height = H;
    p.points = n;
    p.wall_theta = theta0;
    p.wall_inertial_number = I_wall;
    p.newton.tolerance = 1e-13;
    const SteadySolution s = solve_steady(law, p);
    for (double I : s.inertial_number) EXPECT_NEAR(I / I_wall, 1.0, 1e-12);
    EXPECT_NEAR(s.mu_wall / std::exp(law.friction.ln_F(std::log(I_wall))), 1.0, 1e-12);
    errors.push_back(max_abs_error(s, exact));
  }
  expect_second_order(errors, "coupled, alpha = 0");
}

ClosureCalibration test_calibration() {
  ClosureCalibration c;
  c.alpha = {1.0 / 6.0, 0.01};
  c.F_coefficients = kCurvedF;
  c.I_range = {1e-6, 1e-1};
  c.c = {30.0, 1.0};
  c.b = {1.5, 0.05};
  c.T0_prefactor = {1.0, 0.1};
  c.T0_exponent = {1.0, 0.05};
  c.z0 = {2.0, 0.2};
  return c;
}

ModelCommand vibrated_command() {
  ModelCommand c;
  c.calibration = "test";
  c.gamma = 10;
  c.amplitude = 0.01;
  c.pressure = 1e-4;
  c.height = 12;
  c.wall_speed = 1e-3 * 12 * 1e-2;  // I_wall = 1e-3 at p~ = 1e-4 (sqrt(p) = 1e-2)
  c.points = 121;
  return c;
}

TEST(ClosureCoupled, MuWallReproducesTheWallSpeedAndTheProfileIsConsistent) {
  const ClosureCalibration cal = test_calibration();
  const ModelCommand command = vibrated_command();
  const ModelPrediction p = predict(cal, command);
  ASSERT_TRUE(p.theta0.has_value());
  EXPECT_NEAR(*p.theta0, command.amplitude * command.gamma, 1e-15);  // s = 1, k = 1: Theta0 = A~ Gamma
  EXPECT_NEAR(p.wall_inertial_number, 1e-3, 1e-15);
  EXPECT_NEAR(p.state.theta.front(), *p.theta0, 1e-15);
  // Re-invert I from mu_wall and Theta with the quadratic formula and integrate: v(H) = V.
  const FrictionLaw F(cal.alpha.value, cal.F_coefficients, 1e-7, 1);
  std::vector<double> rate(p.state.z.size());
  for (std::size_t j = 0; j < rate.size(); ++j) {
    const double g = std::log(p.state.mu_wall) + cal.alpha.value * std::log(p.state.theta[j]);
    rate[j] = std::exp(inverse_by_formula(cal.F_coefficients, g)) * std::sqrt(command.pressure);
    EXPECT_NEAR(F.mu(p.state.inertial_number[j], p.state.theta[j]) / p.state.mu_wall, 1.0, 1e-12);
  }
  const double v_top = cumulative_trapezoid(p.state.z, rate).back();
  EXPECT_NEAR(v_top / command.wall_speed, 1.0, 1e-10);
  EXPECT_NEAR(p.velocity.back() / command.wall_speed, 1.0, 1e-10);
  EXPECT_EQ(p.velocity.front(), 0.0);
  // Physics: vibration raises Theta near the wall, so I is larger there and mu_wall falls
  // below the no-vibration value.
  EXPECT_GT(p.state.inertial_number.front(), 5 * p.state.inertial_number.back());
  ModelCommand quiet = command;
  quiet.gamma = 0;
  const ModelPrediction q = predict(cal, quiet);
  EXPECT_FALSE(q.theta0.has_value());
  for (double I : q.state.inertial_number) EXPECT_NEAR(I / 1e-3, 1.0, 1e-10);
  EXPECT_LT(p.state.mu_wall, q.state.mu_wall);
  // Giving I_wall instead of v: the same solution.
  ModelCommand by_I = command;
  by_I.wall_speed = 0;
  by_I.inertial_number = 1e-3;
  EXPECT_NEAR(predict(cal, by_I).state.mu_wall / p.state.mu_wall, 1.0, 1e-12);
}

TEST(ClosureCoupled, StrongVibrationConverges) {
  const ClosureCalibration cal = test_calibration();
  ModelCommand command = vibrated_command();
  command.amplitude = 1.0;  // Theta0 = 10
  command.extrapolate = 1;
  const ModelPrediction p = predict(cal, command);
  EXPECT_NEAR(p.state.theta.front(), 10.0, 1e-12);
  EXPECT_NEAR(p.velocity.back() / command.wall_speed, 1.0, 1e-10);
  std::printf("Theta0 = 10: mu_wall %.6f, Newton %d iterations, %d continuation steps\n", p.state.mu_wall,
              p.steady->newton_iterations, p.steady->continuation_steps);
}

TEST(ClosureCoupled, ContinuationFromTheNoVibrationStateFindsTheSameSolution) {
  const ClosureCalibration cal = test_calibration();
  ModelCommand command = vibrated_command();
  const ModelPrediction direct = predict(cal, command);
  ASSERT_EQ(direct.steady->continuation_steps, 0);
  ASSERT_GT(direct.steady->newton_iterations, 4);
  // Too few iterations for the direct solve from the initial guess, enough for small steps.
  command.max_iterations = 4;
  const ModelPrediction continued = predict(cal, command);
  EXPECT_GT(continued.steady->continuation_steps, 1);
  EXPECT_NEAR(continued.state.mu_wall / direct.state.mu_wall, 1.0, 1e-10);
  for (std::size_t j = 0; j < direct.state.theta.size(); ++j)
    EXPECT_NEAR(continued.state.theta[j] / direct.state.theta[j], 1.0, 1e-9);
}

TEST(ClosureCoupled, FailuresAreClearErrors) {
  const ClosureLaw law = curved_law();
  ClosureProblem p;
  p.height = 10;
  p.points = 41;
  p.wall_theta = 0.05;
  p.wall_inertial_number = 1e-3;
  p.newton.max_iterations = 1;
  p.newton.tolerance = 1e-14;
  try {
    solve_steady(law, p);
    FAIL() << "expected a ClosureError";
  } catch (const ClosureError& e) {
    EXPECT_NE(std::string(e.what()).find("did not converge"), std::string::npos) << e.what();
  }
  // A narrow range of F: the wall temperature needs I beyond it.
  ClosureLaw narrow = law;
  narrow.friction = FrictionLaw(1.0 / 6.0, kCurvedF, 5e-4, 2e-3);
  p.newton.max_iterations = 50;
  p.wall_theta = 10;
  try {
    solve_steady(narrow, p);
    FAIL() << "expected a ClosureError";
  } catch (const ClosureError& e) {
    EXPECT_NE(std::string(e.what()).find("range of F"), std::string::npos) << e.what();
  }
}

// ---- transient ----------------------------------------------------------------------------------

TEST(ClosureTransient, ConvergesToTheSteadyState) {
  const ClosureLaw law = curved_law();
  ClosureProblem p;
  p.height = 10;
  p.points = 81;
  p.wall_theta = 0.05;
  p.wall_inertial_number = 1e-3;
  const SteadySolution steady = solve_steady(law, p);
  TransientSettings t;
  t.rate = 1;
  t.dt = 0.5;
  t.t_end = 200;
  const TransientSolution run = solve_transient(law, p, t);
  double d = 0;
  for (std::size_t j = 0; j < steady.theta.size(); ++j)
    d = std::max(d, std::abs(run.final_state.theta[j] / steady.theta[j] - 1));
  EXPECT_LT(d, 1e-7);
  EXPECT_NEAR(run.final_state.mu_wall / steady.mu_wall, 1.0, 1e-8);
  EXPECT_EQ(run.time.size(), 401u);
  EXPECT_DOUBLE_EQ(run.time.back(), 200.0);
  // Starting from the no-vibration state, mu_wall falls as the wall heats the flow.
  EXPECT_GT(run.mu_wall.front(), run.mu_wall.back());
  EXPECT_LE(run.frame_theta.size(), t.max_frames);
  EXPECT_DOUBLE_EQ(run.frame_time.back(), 200.0);

  // A wall 1e6 times hotter than the initial state (steps are halved where Newton fails).
  ClosureProblem hot = p;
  hot.wall_theta = 1000.0;
  const SteadySolution hot_steady = solve_steady(law, hot);
  t.dt = 1;
  t.t_end = 60;
  const TransientSolution hot_run = solve_transient(law, hot, t);
  EXPECT_NEAR(hot_run.final_state.mu_wall / hot_steady.mu_wall, 1.0, 1e-8);
  EXPECT_NEAR(hot_run.final_state.theta.back() / hot_steady.theta.back(), 1.0, 1e-7);
}

TEST(ClosureTransient, BackwardEulerIsExactOnADiscreteModeAndFirstOrderInTime) {
  // Uniform prescribed I, Dirichlet / zero flux: sin(kappa z) with kappa H = pi/2 is an
  // exact eigenvector of the discrete operator, decay rate B (1 + z0^2 (4/h^2) sin^2(kappa h/2)).
  const LinearCase k;
  const ClosureProblem p = linear_problem(k, 41, TopBoundary::zero_flux);
  const SteadySolution steady = solve_steady(linear_law(k), p);
  const double h = k.H / 40, kappa = kPi / (2 * k.H), B = 0.7, eps = 0.01;
  const double lambda = B * (1 + k.z0 * k.z0 * 4 / (h * h) * std::pow(std::sin(kappa * h / 2), 2));
  TransientSettings t;
  t.rate = B;
  t.t_end = 2.0;
  t.initial_theta = steady.theta;
  for (std::size_t j = 0; j < steady.z.size(); ++j) t.initial_theta[j] += eps * std::sin(kappa * steady.z[j]);
  std::vector<double> errors;
  for (double dt : {0.1, 0.05, 0.025, 0.0125}) {
    t.dt = dt;
    const TransientSolution run = solve_transient(linear_law(k), p, t);
    const double steps = std::round(t.t_end / dt);
    const double amplitude_be = eps * std::pow(1 + lambda * dt, -steps);
    double e_be = 0, e_exact = 0;
    for (std::size_t j = 0; j < steady.z.size(); ++j) {
      const double mode = std::sin(kappa * steady.z[j]);
      e_be = std::max(e_be, std::abs(run.final_state.theta[j] - steady.theta[j] - amplitude_be * mode));
      e_exact = std::max(
          e_exact, std::abs(run.final_state.theta[j] - steady.theta[j] - eps * std::exp(-lambda * t.t_end) * mode));
    }
    EXPECT_LT(e_be, 1e-13) << dt;
    errors.push_back(e_exact);
  }
  const std::vector<double> p_dt = orders(errors);
  std::printf("backward Euler, errors in time:");
  for (double e : errors) std::printf(" %.3e", e);
  std::printf("; orders");
  for (double o : p_dt) std::printf(" %.3f", o);
  std::printf("\n");
  for (double o : p_dt) EXPECT_NEAR(o, 1.0, 0.1);
}

// ---- the calibration file -------------------------------------------------------------------

const char* kGoodCalibration = R"(format = "tremor-closure"
format_version = 1
[rheology]
alpha = 0.1667
alpha_error = 0.01
F_coefficients = [-0.5, 0.25, 0.005]
I_range = [1e-4, 1e-1]
[source]
c = 1.0
c_error = 0.1
b = 1.5
b_error = 0.05
[wall]
T0_prefactor = 1.0
T0_prefactor_error = 0.1
T0_exponent = 1
T0_exponent_error = 0.05
z0 = 2.0
z0_error = 0.2
[provenance]
campaign = "quick"
)";

std::string replaced(const std::string& from, const std::string& to) {
  std::string text = kGoodCalibration;
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(Calibration, ReadsTheSharedFormat) {
  const tremor::testing::TempDir dir("tremor_test_model");
  const std::string path = dir.file("closure.toml");
  std::ofstream(path) << kGoodCalibration;
  const ClosureCalibration c = read_calibration(path);
  EXPECT_DOUBLE_EQ(c.alpha.value, 0.1667);
  EXPECT_DOUBLE_EQ(c.alpha.error, 0.01);
  EXPECT_DOUBLE_EQ(c.F_coefficients[2], 0.005);
  EXPECT_DOUBLE_EQ(c.I_range[1], 0.1);
  EXPECT_DOUBLE_EQ(c.T0_exponent.value, 1.0);  // an integer is a number
  EXPECT_DOUBLE_EQ(c.z0.error, 0.2);
  // Errors are optional.
  const ClosureCalibration d = parse_calibration(replaced("z0_error = 0.2\n", ""), "closure.toml");
  EXPECT_TRUE(std::isnan(d.z0.error));
}

TEST(Calibration, BadFilesNameTheKey) {
  struct Case {
    std::string from, to, expected;
  };
  const std::vector<Case> cases = {
      {"alpha = 0.1667\n", "", "rheology.alpha"},
      {"alpha = 0.1667", "alpha = -0.2", "rheology.alpha"},
      {"alpha_error = 0.01", "alpha_error = -0.01", "rheology.alpha_error"},
      {"c = 1.0", "c = \"one\"", "source.c"},
      {"c = 1.0", "c = 0", "source.c"},
      {"b = 1.5", "b = nan", "source.b"},
      {"z0 = 2.0", "z0 = -2.0", "wall.z0"},
      {"z0 = 2.0", "z00 = 2.0", "wall.z0"},  // missing z0 (z00 is reported unknown after)
      {"z0_error = 0.2", "z0_eror = 0.2", "wall.z0_eror"},
      {"T0_exponent = 1", "T0_exponent = 0", "wall.T0_exponent"},
      {"T0_prefactor = 1.0", "T0_prefactor = [1.0]", "wall.T0_prefactor"},
      {"F_coefficients = [-0.5, 0.25, 0.005]", "F_coefficients = [-0.5, 0.25]", "rheology.F_coefficients"},
      {"F_coefficients = [-0.5, 0.25, 0.005]", "F_coefficients = [-0.5, -0.25, 0.0]", "rheology.F_coefficients"},
      {"I_range = [1e-4, 1e-1]", "I_range = [1e-1, 1e-4]", "rheology.I_range"},
      {"I_range = [1e-4, 1e-1]", "I_range = [0, 1e-1]", "rheology.I_range"},
      {"format = \"tremor-closure\"", "format = \"tremor-analysis\"", "format"},
      {"format_version = 1", "format_version = 3", "format_version"},
      {"alpha = 0.1667\n", "form = \"log_quadratic\"\nalpha = 0.1667\n", "rheology.form"},  // version 1 has no form
      {"[provenance]", "[slip]\nbottom = [0, 1, 0]\ntop = [0, 1, 0]\n[provenance]", "slip"},
      {"format_version = 1", "format_version = 1\nextra = 3", "extra"},
      {"[source]", "source = 1\n[other]", "source"},
      {"[wall]", "[wal]", "[wall]"},
      {"alpha = 0.1667", "alpha = = 0.1667", "closure.toml:4"},
  };
  for (const Case& c : cases) {
    try {
      parse_calibration(replaced(c.from, c.to), "closure.toml");
      ADD_FAILURE() << "accepted: " << c.to;
    } catch (const ConfigError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(c.expected), std::string::npos) << c.to << " -> " << message;
      EXPECT_EQ(message.rfind("closure.toml", 0), 0u) << message;  // starts with the file
    }
  }
  // A range error carries the line of the key.
  try {
    parse_calibration(replaced("z0 = 2.0", "z0 = -2.0"), "closure.toml");
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("closure.toml:18:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_calibration("/nonexistent/closure.toml"), ConfigError);
}

// Version 2: the power-crossover F and the slip law.
const char* kCrossoverCalibration = R"(format = "tremor-closure"
format_version = 2
[rheology]
form = "power_crossover"
alpha = 0.2
F_prefactor = 0.5
F_exponent_small = 0.3
F_exponent_large = 0.6
F_crossover_I = 0.01
I_range = [1e-5, 1e-1]
[source]
c = 0.2
b = 1.5
[wall]
T0_prefactor = 0.01
T0_exponent = 1
z0 = 2.0
[slip]
bottom = [-1.0, 2.0, 0.5]
top = [-3.0, 1.0, 0.0]
)";

TEST(Calibration, ReadsTheCrossoverFormAndTheSlip) {
  const ClosureCalibration c = parse_calibration(kCrossoverCalibration, "closure.toml");
  EXPECT_EQ(c.format_version, 2);
  EXPECT_EQ(c.form, FrictionForm::power_crossover);
  EXPECT_DOUBLE_EQ(c.F_crossover.prefactor, 0.5);
  EXPECT_DOUBLE_EQ(c.F_crossover.exponent_small, 0.3);
  EXPECT_DOUBLE_EQ(c.F_crossover.exponent_large, 0.6);
  EXPECT_DOUBLE_EQ(c.F_crossover.crossover_I, 0.01);
  ASSERT_TRUE(c.slip.has_value());
  EXPECT_DOUBLE_EQ(c.slip->bottom[1], 2.0);
  EXPECT_DOUBLE_EQ(c.slip->top[0], -3.0);
  // Version 2 without the new keys is the version-1 content.
  std::string plain = kGoodCalibration;
  plain.replace(plain.find("format_version = 1"), 18, "format_version = 2");
  const ClosureCalibration d = parse_calibration(plain, "closure.toml");
  EXPECT_EQ(d.form, FrictionForm::log_quadratic);
  EXPECT_FALSE(d.slip.has_value());

  struct Case {
    std::string from, to, expected;
  };
  const std::vector<Case> cases = {
      {"form = \"power_crossover\"", "form = \"cubic\"", "rheology.form"},
      {"F_exponent_small = 0.3", "F_exponent_small = -0.1", "rheology.F_exponent_small"},
      {"F_exponent_large = 0.6", "F_exponent_large = 0", "rheology.F_exponent_large"},
      {"F_crossover_I = 0.01", "F_crossover_I = 0", "rheology.F_crossover_I"},
      {"F_prefactor = 0.5\n", "", "rheology.F_prefactor"},
      {"F_prefactor = 0.5", "F_prefactor = 0.5\nF_coefficients = [0, 1, 0]", "rheology.F_coefficients"},
      {"bottom = [-1.0, 2.0, 0.5]", "bottom = [-1.0, 2.0]", "slip.bottom"},
      {"top = [-3.0, 1.0, 0.0]\n", "", "slip.top"},
      {"top = [-3.0, 1.0, 0.0]", "top = [-3.0, 1.0, 0.0]\nmiddle = 1", "slip.middle"},
  };
  for (const Case& k : cases) {
    std::string text = kCrossoverCalibration;
    const auto at = text.find(k.from);
    ASSERT_NE(at, std::string::npos) << k.from;
    text.replace(at, k.from.size(), k.to);
    try {
      parse_calibration(text, "closure.toml");
      ADD_FAILURE() << "accepted: " << k.to;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(k.expected), std::string::npos) << k.to << " -> " << e.what();
    }
  }
}

TEST(Calibration, TheDrivePowerWallRelation) {
  std::string text = kCrossoverCalibration;
  const std::string from = "T0_prefactor = 0.01\nT0_exponent = 1\n";
  text.replace(text.find(from), from.size(),
               "form = \"drive_power\"\ntheta0_prefactor = 0.03\ntheta0_gamma_exponent = 0.1\n"
               "theta0_amplitude_exponent = 0.6\n");
  const ClosureCalibration c = parse_calibration(text, "closure.toml");
  EXPECT_EQ(c.wall_form, ClosureCalibration::WallForm::drive_power);
  // Theta0 = k Gamma^m A~^q, whatever p~ is.
  for (double p : {1e-5, 1e-4})
    EXPECT_NEAR(*wall_temperature(c, 30.0, 0.01, p), 0.03 * std::pow(30.0, 0.1) * std::pow(0.01, 0.6), 1e-15);
  EXPECT_FALSE(wall_temperature(c, 0.0, 0.01, 1e-4).has_value());
  std::string bad = text;
  bad.replace(bad.find("theta0_prefactor = 0.03"), 23, "theta0_prefactor = -1");
  EXPECT_THROW(parse_calibration(bad, "closure.toml"), ConfigError);
  bad = text;
  bad.replace(bad.find("form = \"drive_power\""), 20, "form = \"drive\"");
  try {
    parse_calibration(bad, "closure.toml");
    ADD_FAILURE() << "accepted wall.form = drive";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("wall.form"), std::string::npos) << e.what();
  }
}

TEST(Calibration, TheDrivePowerDecayLength) {
  std::string text = kCrossoverCalibration;
  const std::string from = "z0 = 2.0\n";
  text.replace(text.find(from), from.size(), "z0 = 2.0\nz0_gamma_exponent = -0.1\nz0_amplitude_exponent = 0.08\n");
  const ClosureCalibration c = parse_calibration(text, "closure.toml");
  ASSERT_TRUE(c.z0_drive_exponents.has_value());
  // z0 Gamma^m_z A~^q_z at a vibrated point, z0 itself without vibration.
  EXPECT_NEAR(decay_length(c, 30.0, 0.01), 2.0 * std::pow(30.0, -0.1) * std::pow(0.01, 0.08), 1e-14);
  EXPECT_DOUBLE_EQ(decay_length(c, 0.0, 0.01), 2.0);
  EXPECT_DOUBLE_EQ(decay_length(parse_calibration(kCrossoverCalibration, "closure.toml"), 30.0, 0.01), 2.0);
  // The prediction is the one of a constant z0 equal to that value.
  ModelCommand m;
  m.gamma = 30;
  m.amplitude = 0.01;
  m.pressure = 1e-4;
  m.inertial_number = 1e-2;
  m.height = 10;
  ClosureCalibration constant = c;
  constant.z0_drive_exponents.reset();
  constant.z0.value = decay_length(c, 30.0, 0.01);
  const ModelPrediction a = predict(c, m), b = predict(constant, m);
  EXPECT_DOUBLE_EQ(a.z0, constant.z0.value);
  EXPECT_DOUBLE_EQ(a.state.mu_wall, b.state.mu_wall);
  for (std::size_t j = 0; j < a.state.theta.size(); ++j) EXPECT_DOUBLE_EQ(a.state.theta[j], b.state.theta[j]);
  EXPECT_NE(format_model_table(m, a).find("z0 = "), std::string::npos);
  // Both exponents or none, and only in version 2.
  struct Bad {
    std::string from, to, expected;
  } cases[] = {{"z0_amplitude_exponent = 0.08\n", "", "wall.z0_gamma_exponent without wall.z0_amplitude_exponent"},
               {"z0_gamma_exponent = -0.1\n", "", "wall.z0_amplitude_exponent without wall.z0_gamma_exponent"},
               {"z0_gamma_exponent = -0.1", "z0_gamma_exponent = \"x\"", "wall.z0_gamma_exponent: expected a number"}};
  for (const Bad& k : cases) {
    std::string bad = text;
    bad.replace(bad.find(k.from), k.from.size(), k.to);
    try {
      parse_calibration(bad, "closure.toml");
      ADD_FAILURE() << "accepted: " << k.expected;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(k.expected), std::string::npos) << e.what();
    }
  }
  try {
    parse_calibration(replaced("z0 = 2.0\n", "z0 = 2.0\nz0_gamma_exponent = -0.1\nz0_amplitude_exponent = 0.08\n"),
                      "closure.toml");
    ADD_FAILURE() << "a version-1 file with z0 exponents was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("version 1 has a constant z0"), std::string::npos) << e.what();
  }
}

TEST(Calibration, TheVibratedBottomSlip) {
  std::string text = kCrossoverCalibration;
  const std::string from = "top = [-3.0, 1.0, 0.0]\n";
  text.replace(text.find(from), from.size(), from + "bottom_vibrated = [-2.0, 0.5, 0.2, 0.25]\n");
  const ClosureCalibration c = parse_calibration(text, "closure.toml");
  ASSERT_TRUE(c.slip_bottom_vibrated.has_value());
  // At a vibrated point the ln Gamma term joins g0; without vibration slip.bottom holds.
  const ClosureLaw vibrated = point_law(c, 0.0, 30.0, 0.01), still = point_law(c, 0.0, 0.0, 0.0);
  ASSERT_TRUE(vibrated.slip.has_value());
  EXPECT_DOUBLE_EQ(vibrated.slip->bottom[0], -2.0 + 0.25 * std::log(30.0));
  EXPECT_DOUBLE_EQ(vibrated.slip->bottom[1], 0.5);
  EXPECT_DOUBLE_EQ(vibrated.slip->bottom[2], 0.2);
  EXPECT_DOUBLE_EQ(vibrated.slip->top[0], -3.0);
  EXPECT_DOUBLE_EQ(still.slip->bottom[0], -1.0);
  // The prediction is the one of a calibration whose slip.bottom is the folded law.
  ModelCommand m;
  m.gamma = 30;
  m.amplitude = 0.01;
  m.pressure = 1e-4;
  m.inertial_number = 1e-2;
  m.height = 10;
  ClosureCalibration folded = c;
  folded.slip_bottom_vibrated.reset();
  folded.slip->bottom = vibrated.slip->bottom;
  const ModelPrediction a = predict(c, m), b = predict(folded, m);
  EXPECT_DOUBLE_EQ(a.state.mu_wall, b.state.mu_wall);
  EXPECT_DOUBLE_EQ(a.velocity.front(), b.velocity.front());
  std::string bad = text;
  bad.replace(bad.find(", 0.25]"), 7, "]");
  try {
    parse_calibration(bad, "closure.toml");
    ADD_FAILURE() << "accepted 3 numbers for slip.bottom_vibrated";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("slip.bottom_vibrated: expected an array of 4 numbers"), std::string::npos)
        << e.what();
  }
}

TEST(FrictionLawForms, PowerCrossoverHasItsTwoSlopesAndAnExactInverse) {
  const PowerCrossover p{0.5, 0.25, 0.5, 1e-2};
  const FrictionLaw F(0.2, p, 1e-8, 10.0);
  EXPECT_EQ(F.form(), FrictionForm::power_crossover);
  // ln F = ln k + s0 ln I + (s1 - s0) ln(1 + I/I_c), written out at three points.
  for (double I : {1e-7, 1e-2, 3.0}) {
    const double expected = std::log(0.5) + 0.25 * std::log(I) + 0.25 * std::log(1 + I / 1e-2);
    EXPECT_NEAR(F.ln_F(std::log(I)), expected, 1e-12) << I;
    EXPECT_NEAR(power_crossover_ln_F(p, std::log(I)), expected, 1e-12) << I;
  }
  EXPECT_NEAR(F.slope(std::log(1e-8)), 0.25, 1e-6);    // the small-I exponent
  EXPECT_NEAR(F.slope(std::log(1e-2)), 0.375, 1e-12);  // half way at I_c
  EXPECT_NEAR(F.slope(std::log(10.0)), 0.5, 1e-3);     // the large-I exponent
  for (double I : {2e-8, 1e-5, 1e-2, 0.7, 9.0}) {
    const auto x = F.inverse_ln_I(F.ln_F(std::log(I)));
    ASSERT_TRUE(x.has_value()) << I;
    EXPECT_NEAR(std::exp(*x) / I, 1.0, 1e-12) << I;
  }
  EXPECT_FALSE(F.inverse_ln_I(F.ln_F(std::log(20.0))).has_value());
  EXPECT_THROW(FrictionLaw(0.2, PowerCrossover{0.5, -0.1, 0.5, 1e-2}, 1e-8, 10.0), std::invalid_argument);
  EXPECT_THROW(FrictionLaw(0.2, PowerCrossover{0.0, 0.25, 0.5, 1e-2}, 1e-8, 10.0), std::invalid_argument);
}

TEST(ClosureSlip, TheHomogeneousStateSharesTheWallSpeedWithTheSlip) {
  // No vibration, zero flux at both walls: Theta = c I_b^a and I = I_b everywhere, and the
  // speed splits into the slip at both walls and the shear of the gap,
  //   H I_wall = H I_b + I_s(bottom) + I_s(top),  ln I_s = g0 + g1 ln mu + g2 ln Theta.
  ClosureLaw law = curved_law(1.0 / 6.0);
  law.slip = SlipLaw{{-2.0, 1.0, 0.3}, {-4.0, 0.5, 0.0}};
  ClosureProblem problem;
  problem.height = 10;
  problem.points = 101;
  problem.wall_inertial_number = 1e-3;
  const SteadySolution s = solve_steady(law, problem);
  const double I_b = s.inertial_number[50];
  const double theta = law.source_prefactor * std::pow(I_b, law.source_exponent);
  for (std::size_t j = 0; j < s.z.size(); ++j) {
    EXPECT_NEAR(s.inertial_number[j] / I_b, 1.0, 1e-9) << j;
    EXPECT_NEAR(s.theta[j] / theta, 1.0, 1e-9) << j;
  }
  EXPECT_NEAR(s.mu_wall, law.friction.mu(I_b, theta), 1e-12);
  const double bottom = std::exp(-2.0 + std::log(s.mu_wall) + 0.3 * std::log(theta));
  const double top = std::exp(-4.0 + 0.5 * std::log(s.mu_wall));
  EXPECT_NEAR(s.slip_bottom / bottom, 1.0, 1e-12);
  EXPECT_NEAR(s.slip_top / top, 1.0, 1e-12);
  EXPECT_NEAR((10 * I_b + bottom + top) / (10 * 1e-3), 1.0, 1e-10);
  EXPECT_GT(bottom + top, 0.05 * 10 * 1e-3);  // the slip is a real part of the speed here
  // Vibrated: the Newton system with the slip's row agrees with a continuation solve.
  problem.wall_theta = 30 * theta;
  const SteadySolution v = solve_steady(law, problem);
  double integral = 0;
  for (std::size_t j = 1; j < v.z.size(); ++j)
    integral += 0.5 * (v.z[j] - v.z[j - 1]) * (v.inertial_number[j] + v.inertial_number[j - 1]);
  EXPECT_NEAR((integral + v.slip_bottom + v.slip_top) / (10 * 1e-3), 1.0, 1e-9);
  EXPECT_NEAR(v.slip_bottom, std::exp(-2.0 + std::log(v.mu_wall) + 0.3 * std::log(30 * theta)), 1e-12);
  EXPECT_LT(v.mu_wall, s.mu_wall);  // the hot wall lowers the friction
}

TEST(ModelCommand, OutOfRangeInputsNameTheOption) {
  const ClosureCalibration cal = test_calibration();
  struct Case {
    std::function<void(ModelCommand&)> change;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {[](ModelCommand& c) { c.pressure = 0; }, "--pressure"},
      {[](ModelCommand& c) { c.gamma = -1; }, "--gamma"},
      {[](ModelCommand& c) { c.amplitude = -0.1; }, "--amplitude"},
      {[](ModelCommand& c) { c.height = 0; }, "--height"},
      {[](ModelCommand& c) { c.points = 2; }, "--points"},
      {[](ModelCommand& c) { c.inertial_number = 1e-3; }, "--wall-speed / --inertial-number"},
      {[](ModelCommand& c) { c.wall_speed = 0; }, "--wall-speed / --inertial-number"},
      {[](ModelCommand& c) { c.wall_speed = 10; }, "--wall-speed"},
      {[](ModelCommand& c) {
         c.wall_speed = 0;
         c.inertial_number = 1e-8;
       },
       "--inertial-number"},
      {[](ModelCommand& c) { c.top_boundary = "hot"; }, "--top-bc"},
      {[](ModelCommand& c) { c.transient = true; }, "--t-end"},
      {[](ModelCommand& c) { c.t_end = 3; }, "--t-end"},
      {[](ModelCommand& c) {
         c.transient = true;
         c.t_end = 1;
         c.rate = 0;
       },
       "--rate"},
      {[](ModelCommand& c) { c.extrapolate = 11; }, "--extrapolate"},
  };
  for (const Case& c : cases) {
    ModelCommand command = vibrated_command();
    c.change(command);
    try {
      predict(cal, command);
      ADD_FAILURE() << "accepted, expected an error naming " << c.expected;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos) << e.what();
    }
  }
  // F increases over rheology.I_range but not over the range widened by --extrapolate.
  ClosureCalibration curved = cal;
  curved.F_coefficients[2] = -0.03;  // d ln F/d ln I = 0 at I = e^5
  ModelCommand wide = vibrated_command();
  wide.extrapolate = 4;
  try {
    predict(curved, wide);
    ADD_FAILURE() << "F decreasing in the extrapolated range accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("rheology.F_coefficients"), std::string::npos) << e.what();
  }
  ClosureCalibration bad = cal;
  bad.z0.value = 0;
  try {
    validate_calibration(bad);
    ADD_FAILURE() << "z0 = 0 accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("wall.z0"), std::string::npos);
  }
}

TEST(ModelCommand, WallRelationAndFrequency) {
  ClosureCalibration cal = test_calibration();
  cal.T0_prefactor.value = 2.0;
  cal.T0_exponent.value = 0.8;
  const double gamma = 30, amplitude = 0.05, p = 1e-3;
  const double f = vibration_frequency(gamma, amplitude, p);
  const double omega = 2 * kPi * f;
  EXPECT_NEAR(amplitude * omega * omega / p, gamma, 1e-12);  // Gamma = rho d A (2 pi f)^2 / p
  const double T0 = 2.0 * std::pow(std::pow(amplitude * omega, 2), 0.8);
  EXPECT_NEAR(*wall_temperature(cal, gamma, amplitude, p) / (T0 / p), 1.0, 1e-12);
  EXPECT_FALSE(wall_temperature(cal, 0, amplitude, p).has_value());
  EXPECT_FALSE(wall_temperature(cal, gamma, 0, p).has_value());
  EXPECT_TRUE(std::isnan(vibration_frequency(0, amplitude, p)));
}

TEST(ModelCommand, ReportsAndOutputFiles) {
  const ClosureCalibration cal = test_calibration();
  ModelCommand command = vibrated_command();
  command.points = 31;
  command.transient = true;
  command.t_end = 50;
  command.dt = 0.5;
  const ModelPrediction p = predict(cal, command);
  ASSERT_TRUE(p.steady.has_value());
  ASSERT_TRUE(p.transient.has_value());
  const std::string table = format_model_table(command, p);
  EXPECT_NE(table.find("mu_wall(t_end) = "), std::string::npos);
  EXPECT_NE(table.find("mu_wall_steady = "), std::string::npos);
  const std::string json = format_model_json(command, p);
  EXPECT_NE(json.find("\"mu_wall\": "), std::string::npos);
  EXPECT_NE(json.find("\"frame_mu_wall\": ["), std::string::npos);
  EXPECT_EQ(json.find("nan"), std::string::npos);

  const tremor::testing::TempDir dir("tremor_test_model");
  const std::string csv = dir.file("profile.csv");
  write_model_output(csv, command, p);
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "z,Theta,I,v,gammadot,mu");
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 31);

  const std::string h5 = dir.file("profile.h5");
  write_model_output(h5, command, p);
  const hid_t file = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  double mu = 0;
  const hid_t attr = H5Aopen(file, "mu_wall", H5P_DEFAULT);
  ASSERT_GE(attr, 0);
  H5Aread(attr, H5T_NATIVE_DOUBLE, &mu);
  H5Aclose(attr);
  EXPECT_DOUBLE_EQ(mu, p.state.mu_wall);
  const hid_t ds = H5Dopen2(file, "/transient/theta", H5P_DEFAULT);
  ASSERT_GE(ds, 0);
  const hid_t space = H5Dget_space(ds);
  hsize_t dims[2] = {0, 0};
  H5Sget_simple_extent_dims(space, dims, nullptr);
  EXPECT_EQ(dims[0], p.transient->frame_theta.size());
  EXPECT_EQ(dims[1], 31u);
  H5Sclose(space);
  H5Dclose(ds);
  H5Fclose(file);
  EXPECT_THROW(write_model_output(dir.file("profile.txt"), command, p), ConfigError);
}

}  // namespace
