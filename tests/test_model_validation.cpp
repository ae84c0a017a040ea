// `tremor validate-model` (src/model_validation/validation) and `tremor collapse --hold-out`: synthetic
// campaigns whose "DEM" profiles are the closure's own solution on a fine grid, so the
// validation must find (almost) no error with the true calibration and a clear one with a
// perturbed calibration; plus the choice of points, the held-out bookkeeping and the reports.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "src/analysis/profiles.hpp"
#include "src/analysis/report.hpp"
#include "src/collapse/campaign.hpp"
#include "src/collapse/collapse.hpp"
#include "src/config/config.hpp"
#include "src/h5/reader.hpp"
#include "src/model/model_command.hpp"
#include "src/model_validation/validation.hpp"
#include "tests/support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace tremor;
using namespace tremor::model;
using tremor::testing::TempDir;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Close to what the quick campaign gives (mu_g = 0.5).
collapse::Closure true_closure() {
  collapse::Closure c;
  c.ok = true;
  c.friction = 0.5;
  c.alpha = 0.18;
  c.alpha_error = 0.03;
  c.F_coefficients = {-0.78, 0.51, 0.024};
  c.I_range = {1e-4, 0.1};
  c.c = 0.19;
  c.c_error = 0.01;
  c.b = 1.45;
  c.b_error = 0.01;
  c.T0_prefactor = 0.0016;
  c.T0_prefactor_error = 0.002;
  c.T0_exponent = 0.7;
  c.T0_exponent_error = 0.15;
  c.z0 = 3.0;
  c.z0_error = 0.6;
  return c;
}

struct SyntheticPoint {
  double gamma = 0, amplitude = 0, pressure = 1e-3, wall_speed = 0.015, gap = 9.0, friction = 0.5;
};

analysis::Profile profile(const std::string& name, std::vector<double> value, double relative_error) {
  analysis::Profile p;
  p.name = name;
  p.unit = "1";
  p.error.resize(value.size());
  for (std::size_t k = 0; k < value.size(); ++k) p.error[k] = relative_error * std::abs(value[k]);
  p.value = std::move(value);
  return p;
}

// DIR/analysis.h5 holding the closure's solution (2001 grid nodes unless told) at layer centres
// z = 0.5, 1.5, ... inside the gap, as a DEM run would report it.
// `reported_theta0_factor` scales the wall fit's Theta0 written to analysis.h5 (an
// extrapolation that misses the wall value).
void write_point(const fs::path& dir, const SyntheticPoint& pt, const fs::path& calibration,
                 double reported_theta0_factor = 1.0, std::size_t grid_points = 2001) {
  fs::create_directories(dir);
  ModelCommand m;
  m.calibration = calibration.string();
  m.gamma = pt.gamma;
  m.amplitude = pt.amplitude;
  m.pressure = pt.pressure;
  m.wall_speed = pt.wall_speed;
  m.height = pt.gap;
  m.points = grid_points;
  const ModelPrediction p = predict(read_calibration(calibration.string()), m);

  analysis::Analysis a;
  a.run_path = (dir / "run.h5").string();
  a.pressure = pt.pressure;
  a.density = 1;
  a.L = 7;
  a.area = 49;
  a.layer_thickness = 1;
  a.z_origin = 0;
  a.wall_diameter = 1;
  a.amplitude = pt.amplitude;
  a.vibration_gamma = pt.gamma;
  a.frequency = pt.gamma > 0 ? std::sqrt(pt.gamma * pt.pressure / pt.amplitude) / (2 * kPi) : 0.0;
  a.wall_speed = pt.wall_speed;
  a.mu_wall = {p.state.mu_wall, 0.01 * p.state.mu_wall};
  a.gap = {pt.gap, 0.01};
  std::vector<double> theta, I, u, mu, fabric;
  for (double z = 0.5; z + 0.5 <= pt.gap; z += 1.0) {
    a.z.push_back(z);
    a.bulk.push_back(1);
    a.bulk_layers.push_back(a.z.size() - 1);
    // Nearest node of the fine grid (spacing gap/2000): a "measurement" independent of the
    // validation's own interpolation on its coarser grid.
    const auto j = static_cast<std::size_t>(std::lround(z / pt.gap * static_cast<double>(grid_points - 1)));
    theta.push_back(p.state.theta[j]);
    I.push_back(p.state.inertial_number[j]);
    u.push_back(p.velocity[j]);
    mu.push_back(p.state.mu_wall);
    fabric.push_back(0.1);
  }
  for (double target : {2.0, 4.0, 6.0}) {
    analysis::PaperLayer layer;
    layer.target = target;
    layer.layer = static_cast<std::size_t>(target - 0.5);
    layer.z = a.z[layer.layer];
    layer.bulk = true;
    a.paper_layers.push_back(layer);
  }
  a.profiles = {profile("mu", mu, 0.01),
                profile("I", I, 0.02),
                profile("Theta", theta, 0.03),
                profile("u_x", u, 0.01),
                profile("a_c", fabric, 0.01),
                profile("a_n", fabric, 0.01),
                profile("a_t", fabric, 0.01),
                profile("mu_fabric", mu, 0.0),
                profile("sigma_zz_over_p", std::vector<double>(a.z.size(), 1.0), 0.0),
                profile("sigma_xz_over_mu_wall_p", std::vector<double>(a.z.size(), 1.0), 0.0)};
  if (p.theta0) {
    // The wall fit as `tremor analyze` would report it, with the closure's own wall value (its
    // z0 is not used by the tests).
    a.exponential.ok = true;
    a.exponential.names = {"Theta0", "z0"};
    a.exponential.values = {reported_theta0_factor * *p.theta0, 3.0};
    a.exponential.covariance = {1e-6 * *p.theta0 * *p.theta0, 0.0, 0.0, 1e-4};
  } else {
    a.exponential.message = "no vibration (synthetic)";
  }
  a.T0_reference = std::pow(2 * kPi * a.frequency * pt.amplitude, 2);
  analysis::write_analysis_file(a, (dir / "analysis.h5").string());
}

void write_closure(const fs::path& path, const collapse::Closure& c) {
  std::ofstream(path) << collapse::format_closure(c, path.parent_path().string());
}

// Points 0 (no vibration), 1 and 2 (vibrated), written from `truth`.
std::vector<SyntheticPoint> write_campaign(const fs::path& dir, const collapse::Closure& truth) {
  write_closure(dir / "truth.toml", truth);
  std::vector<SyntheticPoint> points(3);
  // Wall temperatures about 5 times the plateau c I^b, so the decay length matters.
  points[1].gamma = 10;
  points[1].amplitude = 0.1;
  points[2].gamma = 10;
  points[2].amplitude = 0.01;
  points[2].wall_speed = 0.005;
  std::ofstream index(dir / "index.csv");
  index << "point,dir,status,drive.gamma,drive.amplitude,contact.friction\n";
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::string name = "p" + std::to_string(i);
    write_point(dir / name, points[i], dir / "truth.toml");
    index << i << "," << name << ",done," << points[i].gamma << "," << points[i].amplitude << "," << points[i].friction
          << "\n";
  }
  return points;
}

ValidationCommand command_for(const fs::path& dir, const fs::path& calibration) {
  ValidationCommand c;
  c.campaign_dir = dir.string();
  c.calibration = calibration.string();
  return c;
}

const PointValidation& point(const ValidationReport& r, const std::string& dir) {
  for (const PointValidation& v : r.points)
    if (v.dir == dir) return v;
  throw std::runtime_error("no point " + dir);
}

}  // namespace

TEST(ModelValidation, TheTrueCalibrationReproducesItsOwnProfiles) {
  TempDir tmp("tremor_test_validation");
  collapse::Closure truth = true_closure();
  write_campaign(tmp.path(), truth);
  truth.held_out = {"p0", "p1", "p2"};
  write_closure(tmp.path() / "closure.toml", truth);
  const ValidationReport r = validate_model(command_for(tmp.path(), tmp.path() / "closure.toml"));
  EXPECT_NE(r.selection.find("held out"), std::string::npos) << r.selection;
  ASSERT_EQ(r.points.size(), 3u);
  EXPECT_EQ(r.solved, 3u);
  for (const PointValidation& v : r.points) {
    ASSERT_TRUE(v.ok) << v.dir << ": " << v.message;
    EXPECT_TRUE(v.held_out);
    // Both are the same closure; the 201-node solve differs from the 2001-node one by its
    // discretisation error (second order, ~1e-5 relative here) plus the interpolation.
    EXPECT_LT(std::abs(v.mu_wall_relative_error), 1e-4) << v.dir;
    EXPECT_LT(v.theta_rms_log_error, 2e-3) << v.dir;
    EXPECT_LT(v.velocity_rms_error, 1e-3) << v.dir;
    EXPECT_EQ(v.z.size(), 9u);  // z = 0.5 .. 8.5 in a gap of 9
    EXPECT_EQ(v.model_z.size(), 201u);
    EXPECT_DOUBLE_EQ(v.model_z.back(), v.gap.value);
  }
  EXPECT_FALSE(point(r, "p0").vibrated);
  EXPECT_TRUE(point(r, "p1").vibrated);
  EXPECT_LT(r.mean_abs_mu_wall_error, 1e-4);
  // Each half alone, fed with the other's "measured" field, also reproduces the profiles; what
  // is left is the layers' sampling (Theta and I known at the layer centres only, held constant
  // over the half layer next to each wall).
  for (const PointValidation& v : r.points) {
    ASSERT_TRUE(v.rheology_ok) << v.dir << ": " << v.rheology_message;
    ASSERT_TRUE(v.temperature_ok) << v.dir << ": " << v.temperature_message;
    EXPECT_LT(std::abs(v.rheology_mu_wall_relative_error), 5e-3) << v.dir;
    EXPECT_LT(v.rheology_velocity_rms_error, 5e-3) << v.dir;
    EXPECT_LT(v.temperature_theta_rms_log_error, 5e-3) << v.dir;
    EXPECT_EQ(v.rheology_u.size(), v.z.size());
    EXPECT_EQ(v.temperature_theta.size(), v.z.size());
  }
}

TEST(ModelValidation, TheFlowDiagnosticsDescribeTheProfiles) {
  TempDir tmp("tremor_test_validation");
  const collapse::Closure truth = true_closure();
  write_campaign(tmp.path(), truth);
  write_closure(tmp.path() / "closure.toml", truth);
  const ValidationReport r = validate_model(command_for(tmp.path(), tmp.path() / "closure.toml"));
  // No vibration: the homogeneous state, sheared uniformly without slip (u = v z/H, H = 9).
  const PointValidation& still = point(r, "p0");
  ASSERT_TRUE(still.flow_ok);
  EXPECT_NEAR(still.bottom_slip, 0.5 / 9.0, 1e-3);
  EXPECT_NEAR(still.top_slip, 0.5 / 9.0, 1e-3);
  EXPECT_NEAR(still.z_half_speed, 4.5, 1e-2);
  EXPECT_NEAR(still.bulk_I_ratio, 1.0, 1e-3);
  EXPECT_NEAR(still.bulk_theta_over_source, 1.0, 1e-3);
  EXPECT_NEAR(still.homogeneous_mu / still.mu_wall_dem.value, 1.0, 1e-3);
  const double ln_I = std::log(still.bulk_I);
  EXPECT_NEAR(still.degeneracy_slope,
              truth.F_coefficients[1] + 2 * truth.F_coefficients[2] * ln_I - truth.b * truth.alpha, 1e-12);
  EXPECT_LE(r.homogeneous_mu_min, still.mu_wall_dem.value);
  EXPECT_GE(r.homogeneous_mu_max, still.mu_wall_dem.value);
  // Vibrated: the wall's heat lifts the bulk above the shear source, so the friction falls
  // below the homogeneous state's and the shear gathers near the hot wall.
  for (const char* dir : {"p1", "p2"}) {
    const PointValidation& v = point(r, dir);
    ASSERT_TRUE(v.flow_ok) << dir;
    EXPECT_GT(v.bulk_theta_over_source, 1.05) << dir;
    EXPECT_LT(v.mu_wall_dem.value / v.homogeneous_mu, 1.0) << dir;
    EXPECT_LT(v.z_half_speed, 4.5) << dir;
    EXPECT_LT(v.bulk_I_ratio, 1.0) << dir;
  }
  const std::string json = format_validation_json(r);
  EXPECT_NE(json.find("\"degeneracy_slope\""), std::string::npos);
  EXPECT_NE(format_validation_table(r).find("mu_hom"), std::string::npos);
}

TEST(ModelValidation, AWrongDecayLengthShowsInTheVibratedProfilesOnly) {
  TempDir tmp("tremor_test_validation");
  write_campaign(tmp.path(), true_closure());
  collapse::Closure wrong = true_closure();
  wrong.z0 = 1.5;  // half the true decay length
  write_closure(tmp.path() / "closure.toml", wrong);
  const ValidationReport r = validate_model(command_for(tmp.path(), tmp.path() / "closure.toml"));
  ASSERT_EQ(r.solved, 3u);
  // Without vibration the state is homogeneous and z0 does not enter.
  EXPECT_LT(point(r, "p0").theta_rms_log_error, 2e-3);
  EXPECT_LT(std::abs(point(r, "p0").mu_wall_relative_error), 1e-4);
  for (const char* dir : {"p1", "p2"}) {
    EXPECT_GT(point(r, dir).theta_rms_log_error, 0.1) << dir;
    EXPECT_GT(std::abs(point(r, dir).mu_wall_relative_error), 1e-3) << dir;
    // The diagnostics put the error where it is: in the temperature equation, not in F.
    EXPECT_GT(point(r, dir).temperature_theta_rms_log_error, 0.1) << dir;
    EXPECT_LT(std::abs(point(r, dir).rheology_mu_wall_relative_error), 0.02) << dir;
  }
}

TEST(ModelValidation, AWrongFrictionLawShowsInTheRheologyAlone) {
  TempDir tmp("tremor_test_validation");
  write_campaign(tmp.path(), true_closure());
  collapse::Closure wrong = true_closure();
  wrong.F_coefficients[0] += 0.2;  // F 22% too high at every I
  write_closure(tmp.path() / "closure.toml", wrong);
  const ValidationReport r = validate_model(command_for(tmp.path(), tmp.path() / "closure.toml"));
  ASSERT_EQ(r.points.size(), 3u);
  for (const PointValidation& v : r.points) {
    ASSERT_TRUE(v.rheology_ok) << v.dir << ": " << v.rheology_message;
    // mu_wall Theta^alpha = F(I) with the DEM's Theta and the same mean I: mu_wall scales with F.
    EXPECT_NEAR(v.rheology_mu_wall_relative_error, std::exp(0.2) - 1, 0.02) << v.dir;
    // The temperature equation does not contain F: its error stays at the sampling level.
    EXPECT_LT(v.temperature_theta_rms_log_error, 0.02) << v.dir;
  }
  EXPECT_NE(format_validation_table(r).find("rheology alone"), std::string::npos);
}

TEST(ModelValidation, ChoosesPointsAndSaysWhenTheCheckIsInSample) {
  TempDir tmp("tremor_test_validation");
  write_campaign(tmp.path(), true_closure());
  write_closure(tmp.path() / "closure.toml", true_closure());  // nothing held out
  ValidationCommand c = command_for(tmp.path(), tmp.path() / "closure.toml");
  ValidationReport r = validate_model(c);
  EXPECT_EQ(r.points.size(), 3u);
  EXPECT_NE(r.selection.find("in-sample"), std::string::npos) << r.selection;
  for (const PointValidation& v : r.points) EXPECT_FALSE(v.held_out);

  c.points = {"2", "p0"};  // a point number and a directory
  r = validate_model(c);
  ASSERT_EQ(r.points.size(), 2u);
  EXPECT_EQ(r.points[0].dir, "p0");
  EXPECT_EQ(r.points[1].dir, "p2");

  c.points = {"7"};
  EXPECT_THROW(validate_model(c), ConfigError);

  // A calibration of another grain friction skips the points, with a note.
  collapse::Closure other = true_closure();
  other.friction = 0.1;
  write_closure(tmp.path() / "other.toml", other);
  r = validate_model(command_for(tmp.path(), tmp.path() / "other.toml"));
  EXPECT_TRUE(r.points.empty());
  bool noted = false;
  for (const std::string& n : r.notes) noted = noted || n.find("mu_g = 0.5") != std::string::npos;
  EXPECT_TRUE(noted);
}

TEST(ModelValidation, APointOutsideTheRangeOfFIsReportedNotThrown) {
  TempDir tmp("tremor_test_validation");
  write_campaign(tmp.path(), true_closure());
  collapse::Closure narrow = true_closure();
  narrow.I_range = {1e-4, 3e-2};  // points 0 and 1 have I_wall = 0.015/(9 sqrt(1e-3)) = 0.053, point 2 0.018
  write_closure(tmp.path() / "closure.toml", narrow);
  const ValidationReport r = validate_model(command_for(tmp.path(), tmp.path() / "closure.toml"));
  ASSERT_EQ(r.points.size(), 3u);
  EXPECT_FALSE(point(r, "p0").ok);
  EXPECT_NE(point(r, "p0").message.find("F's range"), std::string::npos) << point(r, "p0").message;
  EXPECT_TRUE(point(r, "p2").ok) << point(r, "p2").message;
  EXPECT_EQ(r.failed, 2u);
  EXPECT_EQ(r.solved, 1u);
  EXPECT_NE(format_validation_table(r).find("not solved"), std::string::npos);
}

TEST(ModelValidation, ReportsAndFile) {
  TempDir tmp("tremor_test_validation");
  write_campaign(tmp.path(), true_closure());
  write_closure(tmp.path() / "closure.toml", true_closure());
  const ValidationReport r = validate_model(command_for(tmp.path(), tmp.path() / "closure.toml"));
  const std::string json = format_validation_json(r);
  EXPECT_NE(json.find("\"format\": \"tremor-validation\""), std::string::npos);
  EXPECT_NE(json.find("\"dir\": \"p1\""), std::string::npos);
  const std::string table = format_validation_table(r);
  EXPECT_NE(table.find("p2"), std::string::npos);
  const fs::path h5 = tmp.path() / "validation.h5";
  write_validation_file(r, h5.string());
  h5::H5Reader reader;
  reader.file_name = h5.string();
  h5::open_hdf5_file(reader, h5.string());
  const std::vector<double> theta = reader.read_shaped("/points/p1/theta_model", {9}, "[9]");
  for (std::size_t k = 0; k < theta.size(); ++k) EXPECT_DOUBLE_EQ(theta[k], point(r, "p1").theta_model[k]);
  EXPECT_EQ(reader.root_string_attribute("format").value_or(""), "tremor-validation");
}

TEST(CollapseFitTemperature, RecoversZ0AndCFromTheClosuresOwnProfiles) {
  // The closure's profiles (z0 = 3, c = 0.19) with a second no-vibration point for the source
  // fit: the temperature equation fitted to them, each run with its own I(z) and wall value,
  // gives back z0 and c (to the sampling of the layers and the fit's 61-node grid).
  TempDir tmp("tremor_test_validation");
  const collapse::Closure truth = true_closure();
  write_campaign(tmp.path(), truth);
  SyntheticPoint slow;
  slow.wall_speed = 0.004;
  write_point(tmp.path() / "p3", slow, tmp.path() / "truth.toml");
  std::ofstream(tmp.path() / "index.csv", std::ios::app) << "3,p3,done,0,0,0.5\n";
  collapse::CollapseSettings settings;
  settings.fit_temperature = true;
  settings.bootstrap = 0;
  const collapse::CollapseResult r = collapse::analyze_campaign(collapse::read_campaign(tmp.path().string()), settings);
  ASSERT_TRUE(r.temperature_fit.ok) << r.temperature_fit.message;
  EXPECT_EQ(r.temperature_fit.number("runs"), 4.0);
  EXPECT_NEAR(r.temperature_fit.estimate("z0").value / truth.z0, 1.0, 0.03);
  EXPECT_NEAR(r.temperature_fit.estimate("c").value / truth.c, 1.0, 0.05);
  EXPECT_LT(r.temperature_fit.number("rms"), 0.02);
}

TEST(CollapseFitTemperature, FittedWallValuesRecoverTheWallTemperatureTheExtrapolationMissed) {
  // The analyses report Theta0 at 1.6 times the closure's wall value (as an exponential fit
  // through a profile that the shear source lifts would): with the reported values the fitted
  // (z0, c) and the wall relation are off; with --wall-values fitted each run's wall value is
  // fitted too, and the wall relation is fitted to those.
  TempDir tmp("tremor_test_validation");
  const collapse::Closure truth = true_closure();
  write_closure(tmp.path() / "truth.toml", truth);
  std::vector<SyntheticPoint> points(6);
  points[1].wall_speed = 0.004;
  for (std::size_t i = 2; i < points.size(); ++i) {
    points[i].gamma = i % 2 == 0 ? 10.0 : 30.0;
    points[i].amplitude = i < 4 ? 0.1 : 0.02;
  }
  std::ofstream index(tmp.path() / "index.csv");
  index << "point,dir,status,drive.gamma,drive.amplitude,contact.friction\n";
  for (std::size_t i = 0; i < points.size(); ++i) {
    write_point(tmp.path() / ("p" + std::to_string(i)), points[i], tmp.path() / "truth.toml", 1.6);
    index << i << ",p" << i << ",done," << points[i].gamma << "," << points[i].amplitude << ",0.5\n";
  }
  index.close();
  collapse::CollapseSettings settings;
  settings.fit_temperature = true;
  settings.bootstrap = 0;
  const collapse::CollapseResult reported =
      collapse::analyze_campaign(collapse::read_campaign(tmp.path().string()), settings);
  ASSERT_TRUE(reported.temperature_fit.ok) << reported.temperature_fit.message;
  EXPECT_GT(reported.temperature_fit.number("rms"), 0.05);
  settings.wall_values = "fitted";
  const collapse::CollapseResult r = collapse::analyze_campaign(collapse::read_campaign(tmp.path().string()), settings);
  ASSERT_TRUE(r.temperature_fit.ok) << r.temperature_fit.message;
  EXPECT_EQ(r.temperature_fit.number("fitted_wall_values"), 4.0);
  EXPECT_NEAR(r.temperature_fit.estimate("z0").value / truth.z0, 1.0, 0.03);
  EXPECT_NEAR(r.temperature_fit.estimate("c").value / truth.c, 1.0, 0.05);
  EXPECT_LT(r.temperature_fit.number("rms"), 0.02);
  for (std::size_t i = 0; i < r.campaign.runs.size(); ++i) {
    const collapse::RunInfo& run = r.campaign.runs[i];
    if (!run.vibrated) {
      EXPECT_TRUE(std::isnan(r.theta0_equation[i])) << run.point;
      continue;
    }
    // Theta0 = rho T0 / p with T0 = k ((A 2 pi f)^2)^s, (A 2 pi f)^2 = Gamma p A / (rho d).
    const double theta0 =
        truth.T0_prefactor * std::pow(run.gamma * run.pressure * run.amplitude, truth.T0_exponent) / run.pressure;
    EXPECT_NEAR(r.theta0_equation[i] / theta0, 1.0, 0.03) << run.point;
    EXPECT_NEAR(run.theta0.value / theta0, 1.6, 1e-9) << run.point;
  }
  // The wall relation from the fitted values has the closure's exponent and prefactor.
  ASSERT_TRUE(r.T0.ok) << r.T0.message;
  EXPECT_NE(r.T0.message.find("--wall-values fitted"), std::string::npos) << r.T0.message;
  EXPECT_NEAR(r.T0.estimate("exponent").value, truth.T0_exponent, 0.02);
  EXPECT_NEAR(r.T0.estimate("prefactor").value / truth.T0_prefactor, 1.0, 0.1);
  ASSERT_TRUE(r.closure.ok) << r.closure.message;
  EXPECT_NEAR(r.closure.T0_exponent, truth.T0_exponent, 0.02);
  EXPECT_NEAR(r.closure.z0 / truth.z0, 1.0, 0.03);
  // The reported extrapolations still drive the exponential-fit wall relation without the option.
  ASSERT_TRUE(reported.T0.ok);
  EXPECT_NEAR(reported.T0.estimate("prefactor").value / truth.T0_prefactor, 1.6, 0.05);
}

TEST(CollapseFitTemperature, TheDrivePowerDecayLengthRecoversItsLaw) {
  // The closure's profiles with z0 = 2 Gamma^-0.1 A~^0.1: each vibrated run's own z0 of the
  // temperature equation, and the law fitted to them, come back; the calibration written
  // reads back as format version 2 with that decay length.
  TempDir tmp("tremor_test_validation");
  collapse::Closure truth = true_closure();
  truth.z0 = 2.0;
  truth.has_z0_drive = true;
  truth.z0_gamma_exponent = -0.1;
  truth.z0_amplitude_exponent = 0.1;
  write_closure(tmp.path() / "truth.toml", truth);
  const ClosureCalibration truth_cal = read_calibration((tmp.path() / "truth.toml").string());
  std::vector<SyntheticPoint> points(6);
  points[1].wall_speed = 0.004;
  for (std::size_t i = 2; i < points.size(); ++i) {
    points[i].gamma = i % 2 == 0 ? 10.0 : 30.0;
    points[i].amplitude = i < 4 ? 0.05 : 0.01;
    points[i].wall_speed = 0.005;
  }
  std::ofstream index(tmp.path() / "index.csv");
  index << "point,dir,status,drive.gamma,drive.amplitude,contact.friction\n";
  for (std::size_t i = 0; i < points.size(); ++i) {
    // 401 nodes: the short decay lengths make the 2001-node solves slow, and h = 0.0225 d keeps
    // the discretisation error near 1e-4 relative.
    write_point(tmp.path() / ("p" + std::to_string(i)), points[i], tmp.path() / "truth.toml", 1.0, 401);
    index << i << ",p" << i << ",done," << points[i].gamma << "," << points[i].amplitude << ",0.5\n";
  }
  index.close();
  collapse::CollapseSettings settings;
  settings.fit_temperature = true;
  settings.z0_form = "drive_power";
  settings.bootstrap = 0;
  const collapse::CollapseResult r = collapse::analyze_campaign(collapse::read_campaign(tmp.path().string()), settings);
  ASSERT_TRUE(r.z0_drive.ok) << r.z0_drive.message;
  for (std::size_t i = 0; i < r.campaign.runs.size(); ++i) {
    const collapse::RunInfo& run = r.campaign.runs[i];
    if (!run.vibrated) continue;
    EXPECT_NEAR(r.z0_equation[i] / decay_length(truth_cal, run.gamma, run.amplitude), 1.0, 0.03) << run.point;
  }
  EXPECT_NEAR(r.z0_drive.estimate("gamma_exponent").value, -0.1, 0.03);
  EXPECT_NEAR(r.z0_drive.estimate("amplitude_exponent").value, 0.1, 0.03);
  EXPECT_NEAR(r.z0_drive.estimate("prefactor").value / 2.0, 1.0, 0.1);
  ASSERT_TRUE(r.closure.ok) << r.closure.message;
  const ClosureCalibration cal = parse_calibration(collapse::format_closure(r.closure, "c"), "closure.toml");
  EXPECT_EQ(cal.format_version, 2);
  ASSERT_TRUE(cal.z0_drive_exponents.has_value());
  EXPECT_NEAR(decay_length(cal, 30.0, 0.05) / decay_length(truth_cal, 30.0, 0.05), 1.0, 0.03);
  // It needs the temperature fit.
  settings.fit_temperature = false;
  EXPECT_THROW(collapse::analyze_campaign(collapse::read_campaign(tmp.path().string()), settings), ConfigError);
}

TEST(CollapseHoldOut, HeldOutPointsLeaveEveryFitAndAreListedInTheCalibration) {
  TempDir tmp("tremor_test_validation");
  write_campaign(tmp.path(), true_closure());
  const collapse::Campaign all = collapse::read_campaign(tmp.path().string());
  ASSERT_EQ(all.runs.size(), 3u);
  std::vector<std::string> held;
  const collapse::Campaign kept = collapse::without_points(all, {"1"}, held);
  ASSERT_EQ(kept.runs.size(), 2u);
  EXPECT_EQ(held, std::vector<std::string>{"p1"});
  EXPECT_EQ(kept.runs[0].dir, "p0");
  EXPECT_EQ(kept.runs[1].dir, "p2");
  // Every record of p1 went, the others point at their (renumbered) runs.
  std::size_t records_of_p2 = 0, records_of_p2_before = 0;
  for (const collapse::Record& rec : kept.records) {
    ASSERT_LT(rec.run, kept.runs.size());
    records_of_p2 += kept.runs[rec.run].dir == "p2" ? 1 : 0;
  }
  for (const collapse::Record& rec : all.records) records_of_p2_before += all.runs[rec.run].dir == "p2" ? 1 : 0;
  EXPECT_EQ(records_of_p2, records_of_p2_before);
  EXPECT_EQ(kept.records.size() + records_of_p2_before, all.records.size());
  EXPECT_THROW(collapse::without_points(all, {"p9"}, held), ConfigError);
  EXPECT_THROW(collapse::without_points(all, {"0", "1", "2"}, held), ConfigError);

  // The provenance round trip: format_closure writes it, read_provenance reads it.
  collapse::Closure c = true_closure();
  c.held_out = held;
  write_closure(tmp.path() / "closure.toml", c);
  const CalibrationProvenance p = read_provenance((tmp.path() / "closure.toml").string());
  EXPECT_TRUE(p.has_held_out);
  EXPECT_EQ(p.held_out, held);
  EXPECT_DOUBLE_EQ(p.friction, 0.5);
  EXPECT_EQ(p.campaign, tmp.path().string());
  // And `tremor model` still reads the file (the [provenance] table is ignored).
  EXPECT_NO_THROW(read_calibration((tmp.path() / "closure.toml").string()));
}
