// `idisim diagnose MODEL SIGNAL.csv --inertia-kg-m2 G --out DIR`: which cylinder of a
// multi-cylinder engine is at fault, from a crank-speed signal at a steady point; and
// `idisim synthesize-speed MODEL --inertia-kg-m2 G --out SIGNAL.csv`: the model's own signal,
// with noise, tooth-spacing errors and jitter (docs/diagnose.md).
// SPDX-License-Identifier: MIT
#include "calibration/diagnose.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/console.h"
#include "core/errors.h"
#include "core/units.h"
#include "engine/synthetic_trace.h"
#include "io/files.h"
#include "io/html_report.h"
#include "io/multi_model_json.h"
#include "io/outputs.h"
#include "io/speed_signal.h"
#include "io/text.h"
#include "io/version.h"
#include "transient/wheel_signal.h"

namespace idisim::cli {
namespace {

using io::Json;
using namespace units;

io::LoadedMultiModel LoadEngine(const std::string& path, const std::vector<std::string>& sets) {
  Json j = io::LoadJsonFile(path);
  if (!io::IsMultiCylinderDocument(j))
    throw ConfigError(path + ": not a multi-cylinder model file (no top-level \"cylinders\"); " +
                      "diagnose and synthesize-speed need one (docs/multicylinder.md)");
  io::LoadedMultiModel m = io::LoadMultiModel(path, sets);
  if (!m.base.hardware)
    throw ConfigError(path +
                      ": the cylinder model has no /mechanics (the crank train's masses "
                      "are needed for the inertia of the pistons and rods)");
  return m;
}

double StartFuelKg(const io::LoadedMultiModel& m, double fuel_mg) {
  const double f = std::isnan(fuel_mg) ? m.base.model.config.operating.fuel_kg / kKgPerMg : fuel_mg;
  if (!(f > 0 && f <= 1000))
    throw ConfigError("--fuel-mg = " + io::FormatG(f, 10) +
                      ": violated constraint 0 < fuel_mg <= 1000 (the pump delivery per cylinder "
                      "and cycle the fit starts from)");
  return f * kKgPerMg;
}

constexpr const char* kSpeedPlot = R"(set terminal pngcairo size 1100,700 font ',11'
set output 'speed.png'
set datafile separator ','
set key autotitle columnhead outside bottom horizontal
set multiplot layout 2,1 title %TITLE%
set ylabel 'crank speed [rpm]'
set xrange [0:720]
set xtics 90
plot 'speed.csv' using "angle_deg":"measured_rpm" with points pt 7 ps 0.4 title 'measured', \
     'speed.csv' using "angle_deg":"model_rpm" with lines lw 2 title 'model (fitted)'
set xlabel 'crank angle of cylinder %REF% [deg]'
set ylabel 'gas torque [N m]'
plot for [c in "%CYLS%"] 'torque.csv' using "angle_deg":(column("torque_cyl".c."_Nm")) \
     with lines lw 1.5 title 'cylinder '.c
unset multiplot
)";

// diagnosis.json of the fit.
Json DiagnosisJson(const DiagnoseArgs* o, const calibration::DiagnoseOptions& opt,
                   const calibration::Diagnosis& d, double wall) {
  Json j;
  j["status"] = !d.conclusive ? "inconclusive" : d.converged ? "ok" : "not_converged";
  j["verdict"] = d.verdict;
  j["faulty_cylinder"] = d.faulty_cylinder == 0 ? Json(nullptr) : Json(d.faulty_cylinder);
  j["ranking"] = d.ranking;
  j["mean_speed_rpm"] = d.mean_speed_rad_s / kRadSPerRpm;
  j["residual_rms_rpm"] = io::NumberOrNull(d.rms_rad_s / kRadSPerRpm);
  j["noise_rpm"] = io::NumberOrNull(d.noise_rad_s / kRadSPerRpm);
  j["noise_source"] = o->noise_rpm > 0 ? "given (--noise-rpm)" : "the residual";
  Json cyl = Json::array();
  for (const auto& c : d.cylinders)
    cyl.push_back({{"cylinder", c.cylinder},
                   {"timing_offset_deg", io::NumberOrNull(c.timing_offset_deg)},
                   {"timing_sigma_deg", io::NumberOrNull(c.timing_sigma_deg)},
                   {"timing_relative_deg", io::NumberOrNull(c.timing_relative_deg)},
                   {"timing_relative_sigma_deg", io::NumberOrNull(c.timing_relative_sigma_deg)},
                   {"fuel_mg", io::NumberOrNull(c.fuel_mg)},
                   {"fuel_sigma_mg", io::NumberOrNull(c.fuel_sigma_mg)},
                   {"fuel_ratio", io::NumberOrNull(c.fuel_ratio)},
                   {"fuel_ratio_sigma", io::NumberOrNull(c.fuel_ratio_sigma)},
                   {"indicated_torque_Nm", io::NumberOrNull(c.indicated_torque_nm)},
                   {"score", io::NumberOrNull(c.score)},
                   {"z", io::NumberOrNull(c.z)},
                   {"z_healthy", io::NumberOrNull(c.z_healthy)},
                   {"flagged", c.flagged},
                   {"finding", c.finding}});
  j["cylinders"] = cyl;
  j["rule"] = {{"timing_threshold_deg", opt.timing_threshold_deg},
               {"fuel_threshold", opt.fuel_threshold},
               {"z_threshold", opt.z_threshold},
               {"text",
                "a cylinder is flagged when its timing departs from the median cylinder's by at "
                "least timing_threshold_deg, or its fuel by at least fuel_threshold of the "
                "median's, with a confidence z of at least z_threshold: the departure over its "
                "sigma, or z_healthy (the profile likelihood ratio of the fit with the cylinder "
                "held healthy)"}};
  Json starts = Json::array();
  for (const auto& s : d.starts)
    starts.push_back({{"start", s.name},
                      {"cost", s.cost},
                      {"iterations", s.iterations},
                      {"termination", s.termination}});
  j["fit"] = {{"starts", starts},
              {"best_start", d.best_start},
              {"cost", d.cost},
              {"residuals", d.residuals},
              {"cycles_per_evaluation", opt.cycles},
              {"start_fuel_mg", opt.fuel_kg / kKgPerMg},
              {"inertia_kg_m2", opt.inertia_kg_m2}};
  j["warnings"] = d.warnings;
  j["timing"] = {{"wall_s", wall}};
  j["inputs"] = {{"model_file", o->model},
                 {"model_sha256", io::Sha256File(o->model)},
                 {"signal_file", o->signal},
                 {"signal_sha256", io::Sha256File(o->signal)},
                 {"overrides", o->sets}};
  j["idisim_version"] = IDISIM_VERSION;
  j["git_revision"] = io::GitRevision();

  return j;
}

// speed.csv: the measured and the fitted speed at each sample.
io::CsvTable SpeedTable(const calibration::SpeedSignal& sig, const calibration::Diagnosis& d) {
  io::CsvTable speed({"angle_deg", "measured_rpm", "model_rpm", "residual_rpm"});
  for (std::size_t k = 0; k < sig.speed_rad_s.size(); ++k) {
    const double a = 0.5 * (sig.from_rad[k] + sig.to_rad[k]);
    speed.AddRow({std::fmod(a, 4 * kPi) / kRadPerDeg, sig.speed_rad_s[k] / kRadSPerRpm,
                  d.model_speed[k] / kRadSPerRpm,
                  (d.model_speed[k] - sig.speed_rad_s[k]) / kRadSPerRpm});
  }
  return speed;
}

// torque.csv: the fitted speed and each cylinder's gas torque over the cycle.
io::CsvTable TorqueTable(const calibration::Diagnosis& d, int n) {
  std::vector<std::string> tcols{"angle_deg", "speed_rpm"};
  for (int i = 0; i < n; ++i) tcols.push_back("torque_cyl" + std::to_string(i + 1) + "_Nm");
  io::CsvTable torque(tcols);
  for (std::size_t k = 0; k < d.model.angle_rad.size(); ++k) {
    std::vector<double> row{d.model.angle_rad[k] / kRadPerDeg,
                            d.model.speed_rad_s[k] / kRadSPerRpm};
    for (int i = 0; i < n; ++i) row.push_back(d.model.cylinder_torque_nm[i][k]);
    torque.AddRow(row);
  }
  return torque;
}

std::string DiagnoseHtml(const DiagnoseArgs* o, const std::string& model_name,
                         const calibration::DiagnoseOptions& opt, const calibration::Diagnosis& d,
                         const Json& j, const std::string& dir) {
  io::HtmlReport h("idisim diagnose: " + model_name);
  h.Status("verdict: " + d.verdict, d.converged && d.conclusive);
  h.Heading("Inputs");
  h.KeyValues({{"model", o->model},
               {"speed signal", o->signal},
               {"mean speed [rpm]", io::FormatG(d.mean_speed_rad_s / kRadSPerRpm, 6)},
               {"inertia [kg m2]", io::FormatG(opt.inertia_kg_m2, 6)},
               {"noise [rpm]", io::FormatG(d.noise_rad_s / kRadSPerRpm, 3) + " (" +
                                   j["noise_source"].get<std::string>() + ")"}});
  h.Heading("Cylinders");
  std::vector<std::vector<std::string>> rows;
  for (const auto& c : d.cylinders)
    rows.push_back({std::to_string(c.cylinder),
                    io::FormatG(c.timing_relative_deg, 3) + " ± " +
                        io::FormatG(c.timing_relative_sigma_deg, 2),
                    io::FormatG(c.fuel_mg, 4) + " ± " + io::FormatG(c.fuel_sigma_mg, 2),
                    io::FormatG(c.fuel_ratio, 3) + " ± " + io::FormatG(c.fuel_ratio_sigma, 2),
                    io::FormatG(c.z, 3), c.finding});
  h.Table(
      {"cylinder", "timing against the median [deg]", "fuel [mg]", "fuel / median", "z", "finding"},
      rows);
  h.Heading("Warnings");
  h.Warnings(d.warnings);
  h.Heading("Plots");
  if (o->no_plot)
    h.Note("no plots: the run was made with --no-plot");
  else
    h.Image(dir + "speed.png",
            "speed.png: measured and fitted crank speed; gas torque of "
            "each cylinder");
  return h.ToString();
}

}  // namespace

int RunDiagnose(const DiagnoseArgs& args, CommandResult* result) {
  const DiagnoseArgs* o = &args;
  if (!(o->inertia_kg_m2 > 0 && o->inertia_kg_m2 < 1e4))
    throw ConfigError("--inertia-kg-m2 = " + io::FormatG(o->inertia_kg_m2, 10) +
                      ": violated constraint 0 < inertia_kg_m2 < 10000");
  const io::LoadedMultiModel m = LoadEngine(o->model, o->sets);
  const calibration::SpeedSignal sig = io::LoadSpeedSignal(o->signal);
  io::OutputStage stage(o->out);
  for (const char* f :
       {"diagnosis.json", "speed.csv", "torque.csv", "speed.gp", "speed.png", "report.html"}) {
    io::RefuseOverwritingInput(o->out + "/" + f, o->model, "model");
    io::RefuseOverwritingInput(o->out + "/" + f, o->signal, "speed signal");
  }
  calibration::DiagnoseOptions opt;
  opt.inertia_kg_m2 = o->inertia_kg_m2;
  opt.fuel_kg = StartFuelKg(m, o->fuel_mg);
  opt.noise_rad_s = o->noise_rpm > 0 ? o->noise_rpm * kRadSPerRpm : 0.0;
  opt.multistart = o->multistart;
  opt.threads = o->threads > 0 ? o->threads : 2;
  const int n = m.config.CylinderCount();
  std::fprintf(Console(), "idisim diagnose: %s, %d cylinders; %zu %s at %.1f rpm mean\n",
               m.base.model.config.name.c_str(), n, sig.speed_rad_s.size(),
               sig.intervals ? "tooth intervals" : "samples", sig.MeanSpeed() / kRadSPerRpm);
  const auto t0 = std::chrono::steady_clock::now();
  const calibration::Diagnosis d =
      calibration::Diagnose(m.base.model, *m.base.hardware, m.config, sig, opt);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const Json j = DiagnosisJson(o, opt, d, wall);
  const std::string dir = stage.dir();
  const io::CsvTable speed = SpeedTable(sig, d);
  const io::CsvTable torque = TorqueTable(d, n);
  io::WriteFileAtomic(dir + "diagnosis.json", j.dump(2) + "\n");
  io::WriteFileAtomic(dir + "speed.csv", speed.ToString());
  io::WriteFileAtomic(dir + "torque.csv", torque.ToString());
  std::string cyls;
  for (int i = 0; i < n; ++i) cyls += (i ? " " : "") + std::to_string(i + 1);
  if (o->no_plot) {
    stage.RemoveAtCommit({"speed.gp", "speed.png"});
  } else {
    const std::string warn = io::WritePlot(
        dir, "speed.gp",
        io::FillTemplate(kSpeedPlot,
                         {{"%TITLE%", io::GnuplotQuoted("idisim diagnose: " + d.verdict)},
                          {"%REF%", std::to_string(m.config.ReferenceCylinder() + 1)},
                          {"%CYLS%", cyls}}),
        "speed.png");
    if (!warn.empty())
      std::fprintf(Console(), "idisim diagnose: warning: plot skipped: %s\n", warn.c_str());
  }
  io::WriteFileAtomic(dir + "report.html",
                      DiagnoseHtml(o, m.base.model.config.name, opt, d, j, dir));
  stage.Commit();
  for (const auto& w : d.warnings)
    std::fprintf(Console(), "idisim diagnose: warning: %s\n", w.c_str());
  for (const auto& c : d.cylinders)
    std::fprintf(Console(),
                 "idisim diagnose: cylinder %d: timing %+.2f ± %.2f deg against the median "
                 "cylinder, fuel %.2f ± %.2f mg (%.3f of the median), %s\n",
                 c.cylinder, c.timing_relative_deg, c.timing_relative_sigma_deg, c.fuel_mg,
                 c.fuel_sigma_mg, c.fuel_ratio, c.finding.c_str());
  std::fprintf(Console(), "idisim diagnose: %s; %.1f s; wrote %s/diagnosis.json\n",
               d.verdict.c_str(), wall, o->out.c_str());
  if (result) {
    result->exit_code = d.converged && d.conclusive ? 0 : 3;
    result->out = o->out;
    result->documents.emplace("diagnosis.json", j);
    result->tables.emplace("speed.csv", speed);
    result->tables.emplace("torque.csv", torque);
  }
  return d.converged && d.conclusive ? 0 : 3;
}

int RunSynthesizeSpeed(const SynthesizeSpeedArgs& args, CommandResult* result) {
  const SynthesizeSpeedArgs* o = &args;
  if (!(o->inertia_kg_m2 > 0 && o->inertia_kg_m2 < 1e4))
    throw ConfigError("--inertia-kg-m2 = " + io::FormatG(o->inertia_kg_m2, 10) +
                      ": violated constraint 0 < inertia_kg_m2 < 10000");
  if (!transient::ValidWheel(transient::Wheel{o->teeth, o->missing}))
    throw ConfigError("--teeth " + std::to_string(o->teeth) + " --missing " +
                      std::to_string(o->missing) + ": violated constraint " +
                      transient::kWheelRule +
                      " (or --teeth 0: an encoder's angular speed every degree)");
  if (o->cycles < 1 || o->cycles > 1000)
    throw ConfigError("--cycles " + std::to_string(o->cycles) + ": violated constraint 1..1000");
  if (!(o->noise_pct >= 0 && o->noise_pct < 10) || !(o->tooth_error_deg >= 0) ||
      !(o->jitter_us >= 0))
    throw ConfigError("--speed-noise-pct, --tooth-error-deg and --jitter-us must be >= 0");
  const io::LoadedMultiModel m = LoadEngine(o->model, o->sets);
  const double w =
      (std::isnan(o->speed_rpm) ? m.base.model.config.operating.speed_rad_s / kRadSPerRpm
                                : o->speed_rpm) *
      kRadSPerRpm;
  if (!(w > 0)) throw ConfigError("--speed-rpm must be > 0");
  const double fuel = StartFuelKg(m, o->fuel_mg);
  multicyl::MultiCylinderEngine e(m.base.model, *m.base.hardware, m.config);
  e.Initialize(w);
  e.SetPreviousFuel(fuel);
  const auto steady = multicyl::RunFixedSpeed(&e, w, fuel, 60, 1e-8);
  const multicyl::SpeedRipple r = multicyl::SteadySpeedRipple(&e, w, fuel, 2, o->inertia_kg_m2);
  // The Box-Muller sequence of idisim synthesize: the same numbers on every standard library.
  engine::StandardNormal g(o->seed);
  std::string csv;
  if (o->teeth == 0) {
    std::vector<double> a, s;
    for (int d = 0; d < 720 * o->cycles; ++d) {
      a.push_back(d * kRadPerDeg);
      s.push_back(r.MeanSpeed(a.back(), a.back()) * (1.0 + 0.01 * o->noise_pct * g()));
    }
    csv = io::EncoderSignalCsv(a, s);
  } else {
    // The wheel's own spacing errors (fixed teeth), then each edge's time with jitter; a speed
    // noise of x % is an edge-time noise of x % of a tooth period / sqrt(2).
    const double pitch = 2 * kPi / o->teeth;
    std::vector<double> err(o->teeth);
    for (double& x : err) x = o->tooth_error_deg * kRadPerDeg * g();
    const double sigma_t =
        std::hypot(o->jitter_us * 1e-6, 0.01 * o->noise_pct * (pitch / w) / std::sqrt(2.0));
    std::vector<double> a, t;
    for (const transient::ToothEdge& edge :
         transient::WheelEdges(transient::Wheel{o->teeth, o->missing}, o->cycles)) {
      a.push_back(edge.angle_rad);
      t.push_back(r.TimeAt(edge.angle_rad + err[edge.tooth]) + sigma_t * g());
    }
    csv = io::ToothSignalCsv(a, t);
  }
  io::WriteFileAtomic(o->out, csv);
  Json truth = {{"model_file", o->model},
                {"overrides", o->sets},
                {"speed_rpm", io::RoundSignificant(w / kRadSPerRpm, 12)},
                {"fuel_mg", fuel / kKgPerMg},
                {"inertia_kg_m2", o->inertia_kg_m2},
                {"teeth", o->teeth},
                {"missing", o->missing},
                {"cycles", o->cycles},
                {"speed_noise_pct", o->noise_pct},
                {"tooth_error_deg", o->tooth_error_deg},
                {"jitter_us", o->jitter_us},
                {"seed", o->seed},
                {"steady_converged", steady.converged},
                {"brake_torque_Nm", r.steady.brake_torque_nm},
                {"speed_min_rpm",
                 *std::min_element(r.speed_rad_s.begin(), r.speed_rad_s.end()) / kRadSPerRpm},
                {"speed_max_rpm",
                 *std::max_element(r.speed_rad_s.begin(), r.speed_rad_s.end()) / kRadSPerRpm},
                {"idisim_version", IDISIM_VERSION},
                {"git_revision", io::GitRevision()}};
  io::WriteFileAtomic(o->out + ".json", truth.dump(2) + "\n");
  std::fprintf(Console(),
               "idisim synthesize-speed: %s at %.1f rpm, %.2f mg: speed %.2f .. %.2f rpm, brake "
               "torque %.1f N m; wrote %s and %s.json\n",
               m.base.model.config.name.c_str(), w / kRadSPerRpm, fuel / kKgPerMg,
               truth["speed_min_rpm"].get<double>(), truth["speed_max_rpm"].get<double>(),
               r.steady.brake_torque_nm, o->out.c_str(), o->out.c_str());
  if (result) {
    result->exit_code = 0;
    result->out = o->out;
    result->documents.emplace("truth", truth);
  }
  return 0;
}

Runner RegisterDiagnose(CLI::App& app) {
  auto o = std::make_shared<DiagnoseArgs>();
  auto* cmd = app.add_subcommand(
      "diagnose", "which cylinder is at fault, from a crank-speed signal (docs/diagnose.md)");
  cmd->add_option("model", o->model, "multi-cylinder model file")->required();
  cmd->add_option("signal", o->signal,
                  "speed signal CSV (tooth_angle_deg,time_s or crank_angle_deg,speed_rpm)")
      ->required();
  cmd->add_option("--inertia-kg-m2", o->inertia_kg_m2,
                  "inertia the crank speed sees: engine, flywheel and what is rigidly coupled")
      ->required();
  cmd->add_option("--fuel-mg", o->fuel_mg,
                  "pump delivery per cylinder the fit starts from (default: the model's)");
  cmd->add_option("--noise-rpm", o->noise_rpm,
                  "the signal's noise sigma per sample (default: from the residual)");
  cmd->add_option("--set", o->sets, "override: /pointer=value in the model");
  cmd->add_flag("--multistart", o->multistart,
                "also start the fit with each cylinder retarded by 25 deg");
  cmd->add_option("-j,--threads", o->threads, "threads for the starts (default 2)")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_flag("--no-plot", o->no_plot, "do not run gnuplot");
  return [o]() -> int { return RunDiagnose(*o); };
}

Runner RegisterSynthesizeSpeed(CLI::App& app) {
  auto o = std::make_shared<SynthesizeSpeedArgs>();
  auto* cmd = app.add_subcommand("synthesize-speed",
                                 "the crank-speed signal of a multi-cylinder model at a steady "
                                 "point (docs/diagnose.md)");
  cmd->add_option("model", o->model, "multi-cylinder model file")->required();
  cmd->add_option("--inertia-kg-m2", o->inertia_kg_m2, "inertia the crank speed sees")->required();
  cmd->add_option("--speed-rpm", o->speed_rpm, "mean speed (default: the model's)");
  cmd->add_option("--fuel-mg", o->fuel_mg, "pump delivery per cylinder (default: the model's)");
  cmd->add_option("--set", o->sets,
                  "override: /pointer=value, e.g. a fault "
                  "/cylinders/2/static_injection_deg_btdc=33");
  cmd->add_option("--teeth", o->teeth, "teeth of the wheel (0: an encoder, 1 sample per degree)");
  cmd->add_option("--missing", o->missing, "missing teeth of the wheel (the gap)");
  cmd->add_option("--cycles", o->cycles, "engine cycles");
  cmd->add_option("--speed-noise-pct", o->noise_pct, "speed noise sigma [% of the speed]");
  cmd->add_option("--tooth-error-deg", o->tooth_error_deg, "tooth-spacing error sigma [deg]");
  cmd->add_option("--jitter-us", o->jitter_us, "edge-time jitter sigma [us]");
  cmd->add_option("--seed", o->seed, "random seed");
  cmd->add_option("--out", o->out, "the CSV to write (and OUT.json, the truth)")->required();
  return [o]() -> int { return RunSynthesizeSpeed(*o); };
}

}  // namespace idisim::cli
