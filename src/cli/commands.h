// The idisim commands: each as a function of its arguments (Run*, used by the command line and by
// the Python module, docs/python.md) and its CLI11 registration (Register*).
// SPDX-License-Identifier: MIT
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/errors.h"
#include "io/json.h"
#include "io/outputs.h"
#include "io/study_json.h"

namespace idisim::cli {

/// What a command produced, for callers other than the command line (the Python module): its
/// exit code (0 ok, 3 no usable result; input errors are thrown as idisim::Error, exit 2 on the
/// command line), the JSON documents and tables it wrote, by file name ("summary.json",
/// "trace.csv", ...), and the output directory.
struct CommandResult {
  int exit_code = 0;
  std::string out;
  std::map<std::string, io::Json> documents;
  std::map<std::string, io::CsvTable> tables;
};

/// `idisim init --template idi|di --bore-mm B ... --out DIR` (docs/init.md). The boundary and
/// the fuels are the template's where NaN.
struct InitArgs {
  std::string templ, out, name = "my-engine";
  double bore = 0, stroke = 0, rod = 0, cr = 0, speed = 0;
  double fuel = std::numeric_limits<double>::quiet_NaN();
  double p_intake = std::numeric_limits<double>::quiet_NaN();
  double t_intake = std::numeric_limits<double>::quiet_NaN();
  double p_exhaust = std::numeric_limits<double>::quiet_NaN();
  double full_load_fuel = std::numeric_limits<double>::quiet_NaN();
  bool force = false;
};
int RunInit(const InitArgs& args, CommandResult* result = nullptr);

/// `idisim synthesize MODEL --speed-rpm N --fuel-mg M --out TRACE.csv [...]`: the trace and
/// TRACE.set.json beside it.
struct SynthesizeArgs {
  std::string model, out, name;
  std::vector<std::string> sets;
  double speed_rpm = 0, fuel_mg = 0;
  int cycles = 10;
  double noise_bar = 0, scatter_pct = 0, peg_bar = 0, tdc_deg = 0, res_deg = 0.2;
  std::uint64_t seed = 1;
};
int RunSynthesize(const SynthesizeArgs& args, CommandResult* result = nullptr);

/// `idisim simulate MODEL --out DIR [--speed-rpm N] [--fuel-mg M] [--set ...] [--no-plot]`.
struct SimulateArgs {
  std::string model, out;
  std::vector<std::string> sets;  ///< "/json/pointer=value", as --set
  std::optional<double> speed_rpm, fuel_mg;
  bool no_plot = false;
  /// The fixed grid whatever numerics/step_tolerance says (an ensemble's runs: its finite
  /// differences must be smooth in the parameters).
  bool fixed_steps = false;
};
int RunSimulate(const SimulateArgs& args, CommandResult* result = nullptr);

/// `idisim transient SCENARIO --out DIR [--model F] [--cylinder-model F] [--set ...]`.
struct TransientArgs {
  std::string scenario, model, cylinder_model, out;
  std::vector<std::string> sets;
  bool per_degree = false, no_plot = false;
  std::string speed_signal;     ///< "" (none), "60-2", "encoder", ...
  int speed_signal_cycles = 0;  ///< the last N whole cycles (0: all)
};
int RunTransient(const TransientArgs& args, CommandResult* result = nullptr);

/// `idisim calibrate RECIPE --out DIR [--set ...] [--no-plot]`.
struct CalibrateArgs {
  std::string recipe, out;
  std::vector<std::string> sets;
  bool no_plot = false;
  bool allow_failed = false;  ///< write calibrated.json after a failed gate (status recorded)
  int starts = 0;             ///< > 0: replaces /multistart/starts
  int folds = -1;             ///< >= 0: replaces /cross_validate/folds (0: none)
  int threads = -1;           ///< >= 0: replaces /multistart/threads (0: all cores)
};
int RunCalibrate(const CalibrateArgs& args, CommandResult* result = nullptr);

/// `idisim analyze SET --model MODEL --out DIR [...]`.
struct AnalyzeArgs {
  std::string set_path, model, out;
  std::vector<std::string> sets;
  std::vector<double> comp, expn;  ///< windows LO HI (empty: the defaults)
  double t_ivc_k = kUnset;         ///< --t-ivc-k (unset: the intake temperature)
  bool main_only = false, no_plot = false;
  // Compression fit and warning thresholds (docs/analysis.md); empty or NaN: the defaults.
  std::vector<double> fit_window;          ///< --compression-fit-window-deg LO HI
  std::vector<double> exponent_range;      ///< --compression-exponent-range LO HI
  std::vector<double> soc_range;           ///< --soc-range-deg LO HI
  double wall_temperature_k = kUnset;      ///< --wall-temperature-k (450 K)
  std::string wall_heat = "woschni";       ///< --wall-heat: woschni, hohenberg or none
  double peg_tolerance_bar = kUnset;       ///< --peg-tolerance-bar (0.2 bar)
  double max_ignition_delay_deg = kUnset;  ///< --max-ignition-delay-deg (40)
  double tdc_tolerance_deg = kUnset;       ///< --tdc-tolerance-deg (0.5)
  double cr_tolerance = kUnset;            ///< --cr-tolerance (1)
  static constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();
};
int RunAnalyze(const AnalyzeArgs& args, CommandResult* result = nullptr);

/// `idisim study STUDY --out DIR [-j N] [...]`.
struct StudyArgs {
  std::string study, out, model, cylinder_model;
  int jobs = 0;  ///< 0: all cores (under MPI: 1 per rank)
  long max_runs = io::kStudyDefaultMaxRuns;
  bool quiet = false, force = false, yes = false, no_plot = false;
  /// Every run a child process of the idisim binary (`--isolate`) instead of a call on one of
  /// this process's threads; the outputs are the same.
  bool isolate = false;
  /// With `isolate`: the binary each run executes; empty: this process's own (/proc/self/exe).
  std::string idisim_exe;
  /// Whether to join an MPI launcher's world when the build has MPI (the command line does).
  bool allow_mpi = true;
};
int RunStudy(const StudyArgs& args, CommandResult* result = nullptr);

/// `idisim validate CALIBRATED SET --out DIR [--points ...] [--free ...] [...]`
/// (docs/calibration.md, "Validation"): every point predicted, nothing of the engine or a known
/// session refitted.
struct ValidateArgs {
  std::string model, set, out;
  std::vector<std::string> points, free, model_sets, set_sets;
  double window_end_deg = -30;  ///< the --free refit uses the samples up to this angle
  double target_rms_bar = 0.5, target_imep_pct = 2.0, target_pmax_bar = 1.5, target_ca50_deg = 1.0;
  bool no_plot = false;
};
int RunValidate(const ValidateArgs& args, CommandResult* result = nullptr);

/// `idisim diagnose MODEL SIGNAL --inertia-kg-m2 G --out DIR` (docs/diagnose.md).
struct DiagnoseArgs {
  std::string model, signal, out;
  std::vector<std::string> sets;
  double inertia_kg_m2 = 0;
  double fuel_mg = std::numeric_limits<double>::quiet_NaN();  ///< NaN: the model's
  double noise_rpm = 0;                                       ///< 0: from the residual
  bool multistart = false, no_plot = false;
  int threads = 0;  ///< 0: 2
};
int RunDiagnose(const DiagnoseArgs& args, CommandResult* result = nullptr);

/// `idisim synthesize-speed MODEL --inertia-kg-m2 G --out SIGNAL.csv [...]`.
struct SynthesizeSpeedArgs {
  std::string model, out;
  std::vector<std::string> sets;
  double inertia_kg_m2 = 0;
  double speed_rpm = std::numeric_limits<double>::quiet_NaN();  ///< NaN: the model's
  double fuel_mg = std::numeric_limits<double>::quiet_NaN();    ///< NaN: the model's
  int teeth = 60, missing = 2, cycles = 1;
  double noise_pct = 0, tooth_error_deg = 0, jitter_us = 0;
  std::uint64_t seed = 1;
};
int RunSynthesizeSpeed(const SynthesizeSpeedArgs& args, CommandResult* result = nullptr);

/// Each Register* adds a subcommand to `app` and returns the function that runs it (returns the
/// process exit code) once parsing succeeded.
using Runner = std::function<int()>;
Runner RegisterSimulate(CLI::App& app);
Runner RegisterBench(CLI::App& app);
Runner RegisterSynthesize(CLI::App& app);    // cli/synthesize.cpp (calibration issue)
Runner RegisterCalibrate(CLI::App& app);     // cli/calibrate.cpp (calibration issue)
Runner RegisterTransient(CLI::App& app);     // cli/transient.cpp
Runner RegisterFitGovernor(CLI::App& app);   // cli/fit_governor.cpp
Runner RegisterModelFields(CLI::App& app);   // cli/model_fields.cpp
Runner RegisterConvertModel(CLI::App& app);  // cli/convert_model.cpp
Runner RegisterAnalyze(CLI::App& app);       // cli/analyze.cpp (issue 14)
Runner RegisterStudy(CLI::App& app);         // cli/study.cpp (issue 15)
Runner RegisterValidate(CLI::App& app);      // cli/validate.cpp (issue 13)

Runner RegisterInit(CLI::App& app);             // cli/init.cpp (issue 13)
Runner RegisterSchema(CLI::App& app);           // cli/schema.cpp (issue 13)
Runner RegisterDiagnose(CLI::App& app);         // cli/diagnose.cpp (issue 28)
Runner RegisterSynthesizeSpeed(CLI::App& app);  // cli/diagnose.cpp (issue 28)

/// Throws ConfigError if a --set item sets `pointer`, which the flag `flag` (given) also sets: one
/// would silently win over the other.
inline void RefuseFlagAndSet(const std::vector<std::string>& sets, const std::string& pointer,
                             const std::string& flag) {
  for (const std::string& item : sets) {
    const std::string ptr = item.substr(0, item.find('='));
    if (ptr == pointer)
      throw ConfigError(flag + " and --set " + item + " both set " + pointer +
                        "; give one of them");
  }
}

}  // namespace idisim::cli
