#pragma once
// The run-time health check of `tremor run` (docs/robustness.md). At every output event the
// engine calls HealthMonitor::check before it writes anything; a failed check becomes a
// BlowUp: the condition, the step, the offending grains with their state and contacts. The
// engine then prints it, writes DIR/blowup.h5 (write_blowup_dump) and the last good
// checkpoint, and exits with kExitBlowUp.
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/check/health.hpp"
#include "kernels/kernel_set.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/state/system_slice.hpp"
#include "src/config/config.hpp"

namespace tremor {

class Simulation;

inline constexpr int kExitBlowUp = 3;  // process exit status of a run stopped by the check

struct OffendingGrain {
  int index = 0;  // in the state's current order
  int id = 0;     // permanent id (as in packing files and snapshots)
  int type = 0;   // GrainType
  double radius = 0, mass = 0;
  double position[3] = {0, 0, 0}, velocity[3] = {0, 0, 0}, omega[3] = {0, 0, 0};
  double force[3] = {0, 0, 0}, torque[3] = {0, 0, 0};
  std::string reason;  // what is wrong with it
};

struct OffendingContact {
  int id_first = 0, id_second = 0;  // permanent ids
  double overlap = 0;               // (R_i + R_j - r) / (R_i + R_j), the fraction of the mean diameter
  double force[3] = {0, 0, 0};      // on first from second, last evaluation
};

struct BlowUp {
  std::string phase;                       // "preparation" or "shear"
  std::int64_t step = 0;                   // simulation steps since the run (or the resumed run) started
  std::int64_t phase_step = 0;             // steps of this phase
  double time = 0;                         // drive clock
  std::string condition;                   // one line: the check that tripped, with the numbers
  std::vector<OffendingGrain> grains;      // at most kMaxReported
  std::vector<OffendingContact> contacts;  // of those grains (touching or not yet apart)
  std::string summary() const;             // the message printed to stderr (several lines)

  static constexpr std::size_t kMaxReported = 16;
};

// Thrown by the engine after it has written the dump and the last good checkpoint.
class BlowUpError : public std::runtime_error {
 public:
  explicit BlowUpError(const std::string& what) : std::runtime_error(what) {}
};

// What the check reads of one system: a lone Simulation (checked_system) or one system of
// an ensemble (src/engine/run_system.hpp).
struct CheckedSystem {
  const State* state = nullptr;
  const ContactList* list = nullptr;
  SystemSlice slice;
  WallState walls;
  std::int64_t step = 0;  // steps the system has taken (BlowUp::step)
  double skin = 0;
  std::int64_t skin_overruns = 0;  // since the last check (NeighborList::skin_overruns)
  double largest_overrun = 0;
  std::function<DeviceView<double* [3]>()> pair_forces;  // every listed pair's force, on a failed check
  KernelSetName kernels = default_kernel_set();          // whose execution space runs the check
};
// A lone simulation's: everything but the walls (the check downloads them).
CheckedSystem checked_system(Simulation& sim);

class HealthMonitor {
 public:
  explicit HealthMonitor(const Config& config);

  // A new phase: the gap (z_top - z_bottom) its wall range is relative to. In preparation
  // only the upper bound applies (the packing is being compressed).
  void start_phase(const char* phase, double reference_gap, bool lower_gap_bound);

  // Checks the state now (positions, velocities, forces, walls; the kinetic energy if
  // `kinetic_energy` is given, i.e. at a thermo row). nullopt when healthy.
  // The simulation's skin overruns are reset.
  std::optional<BlowUp> check(Simulation& sim, std::int64_t phase_step, const double* kinetic_energy);
  // The same for any system; the caller resets the overruns it counted.
  std::optional<BlowUp> check(const CheckedSystem& system, std::int64_t phase_step, const double* kinetic_energy);

  bool enabled() const { return config_.enabled; }
  std::int64_t checks() const { return checks_; }

 private:
  BlowUp describe(const CheckedSystem& system, std::int64_t phase_step, const std::string& condition,
                  const HealthCounts& counts) const;

  CheckConfig config_;
  double ke_floor_ = 0;  // N p d^3: a kinetic energy every sheared packing stays far below
  int free_grains_ = 0;
  const char* phase_ = "preparation";
  double reference_gap_ = 0;
  bool lower_gap_bound_ = false;
  double last_ke_ = -1;  // of the previous thermo row of this phase (< 0: none yet)
  std::int64_t checks_ = 0;
};

// DIR/blowup.h5: the BlowUp as HDF5 (docs/robustness.md). Written atomically.
void write_blowup_dump(const std::string& path, const BlowUp& blowup);

}  // namespace tremor
