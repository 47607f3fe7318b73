// The calibration: problem assembly, staged solves, covariance, identifiability, figures of merit.
// SPDX-License-Identifier: MIT
#include "calibration/calibration.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "analysis/analysis.h"
#include "analysis/savitzky_golay.h"
#include "calibration/residual.h"
#include "core/cycle_angle.h"
#include "core/errors.h"
#include "core/units.h"
#include "engine/combustion_check.h"
#include "engine/integrate.h"
#include "engine/steady.h"
#include "study/designs.h"

namespace idisim::calibration {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string Num(double v, const char* fmt = "%.6g") {
  char buf[48];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

double Seconds(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Ordinal of a pointer in the VisitCylinderFields order of `m` (−1 if it is not a cylinder
/// field of this model).
int FieldOrdinal(const engine::EngineModel& m, const std::string& pointer) {
  engine::CylinderParams<double> c = m.cylinder;
  int i = 0, found = -1;
  engine::VisitCylinderFields(c, [&](double&, const FieldInfo& f) {
    if (f.Pointer() == pointer) found = i;
    ++i;
  });
  return found;
}

int NumFields(const engine::EngineModel& m) {
  engine::CylinderParams<double> c = m.cylinder;
  int i = 0;
  engine::VisitCylinderFields(c, [&](double&, const FieldInfo&) { ++i; });
  return i;
}

double GetField(const engine::EngineModel& p, const std::string& pointer) {
  double out = kNaN;
  engine::EngineModel copy = p;
  engine::VisitFields(copy, [&](double& v, const FieldInfo& f) {
    if (f.Pointer() == pointer) out = ToFileUnits(v, f);
  });
  return out;
}

void SetField(engine::EngineModel* p, const std::string& pointer, double file_value) {
  engine::VisitFields(*p, [&](double& v, const FieldInfo& f) {
    if (f.Pointer() == pointer) v = ToSi(file_value, f);
  });
}

/// Why a calibratable pointer is not a field of model `m` ("" if it is).
std::string MissingFieldReason(const engine::EngineModel& m, const std::string& pointer) {
  if (FieldOrdinal(m, pointer) >= 0) return "";
  if (!m.HasPrechamber()) {
    engine::EngineModel idi{engine::BlankCylinder(true), m.config};
    idi.cylinder.main = m.cylinder.main;
    idi.cylinder.friction = m.cylinder.friction;
    if (FieldOrdinal(idi, pointer) >= 0) return "exists only for IDI models";
  }
  for (const engine::LawSlot& s : engine::LawSlots()) {
    const std::string block = s.block;
    if (pointer.compare(0, block.size() + 1, block + "/") != 0) continue;
    if (s.prechamber && !m.HasPrechamber()) break;
    return "is not a key of this model's " + std::string(s.term) + " law \"" + s.names[s.get(m)] +
           "\" (" + block + "/model)";
  }
  return "is not a field of this model";
}

/// One parameter block (size 1).
struct Block {
  double value = 0;  ///< stored value (ln v for log scale)
  std::string name, quantity, point;
  bool nuisance = false;
  Nuisance kind = Nuisance::kPegBar;
  int free_index = -1;       ///< index into recipe.free (model parameters)
  int point_index = -1;      ///< scope point: its point; else −1
  std::vector<int> members;  ///< the points it applies to (empty: every point, scope engine)
  Scope scope = Scope::kEngine;
  std::string session;  ///< scope session: the label
  Scale scale = Scale::kLinear;
  double lower = -kInf, upper = kInf;  ///< stored space
  double initial_file = 0;
  PriorSpec prior;
  double prior_mean = 0;          ///< file units
  bool predicted = false;         ///< every point it applies to is held out
  bool from_calibration = false;  ///< validation: the calibration's value of a known session

  bool AppliesTo(int k) const {
    return members.empty() || std::find(members.begin(), members.end(), k) != members.end();
  }

  double File() const { return scale == Scale::kLog ? std::exp(value) : value; }
  double ToStored(double v) const { return scale == Scale::kLog ? std::log(v) : v; }
  double DFileDStored() const { return scale == Scale::kLog ? std::exp(value) : 1.0; }
};

struct PointRun {
  const engine::MeasuredPoint* m = nullptr;
  int set_index = 0;
  bool motored = false, predicted = false, use_pre = false;
  double weight = 1.0;
  std::unique_ptr<PointResidualData> data;
  std::vector<int> input_blocks;
  std::unique_ptr<PointResidual> functor;
  std::unique_ptr<ceres::CostFunction> cost;
  // ivc_state "model": the point's model at the last reference refresh and the periodic state it
  // reached there (the warm start of every live steady run until the next refresh).
  engine::EngineModel live_base;
  engine::CycleState<double> live_warm{};
  double live_warm_y_ex = 0;
};

/// Holds the residual weights of some points at zero beyond a crank angle while it lives (a stage
/// or a held-out refit that sees only the compression), and restores them afterwards.
class WindowEnd {
 public:
  WindowEnd(std::vector<PointRun>* points, const std::vector<int>& which, double end_rad)
      : points_(points), which_(which) {
    // Every point's weights are saved before any is changed, so that a failure part-way leaves
    // them as they were.
    for (int k : which_) {
      saved_main_.push_back((*points_)[k].data->w_main);
      saved_pre_.push_back((*points_)[k].data->w_pre);
    }
    for (int k : which_) {
      auto& d = *(*points_)[k].data;
      const double end = WrapToCycle(end_rad, d.setup.grid.front(), 1e-9);
      for (size_t i = 0; i < d.sample_phi.size(); ++i)
        if (d.sample_phi[i] > end + 1e-9) {
          d.w_main[i] = 0;
          if (i < d.w_pre.size()) d.w_pre[i] = 0;
        }
    }
  }
  ~WindowEnd() {
    for (size_t g = 0; g < which_.size(); ++g) {
      auto& d = *(*points_)[which_[g]].data;
      d.w_main = std::move(saved_main_[g]);
      d.w_pre = std::move(saved_pre_[g]);
    }
  }
  WindowEnd(const WindowEnd&) = delete;
  WindowEnd& operator=(const WindowEnd&) = delete;

 private:
  std::vector<PointRun>* points_;
  std::vector<int> which_;
  std::vector<std::vector<double>> saved_main_, saved_pre_;
};

class ProgressCallback : public ceres::IterationCallback {
 public:
  ProgressCallback(std::FILE* out, std::string stage) : out_(out), stage_(std::move(stage)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (out_) {
      std::fprintf(out_,
                   "idisim calibrate: [%s] iter %3d  cost %.6e  |step| %.3e  tr_radius %.2e%s\n",
                   stage_.c_str(), s.iteration, s.cost, s.step_norm, s.trust_region_radius,
                   s.iteration > 0 && !s.step_is_successful ? "  (step rejected)" : "");
      std::fflush(out_);
    }
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::FILE* out_;
  std::string stage_;
};

/// The Savitzky–Golay filter of `window_rad` and `order` as a linear map of values at the
/// (non-uniform) sample angles `phi`: linear interpolation onto a uniform grid of the smallest
/// sample step, the smoothing (one-sided fits within half a window of either end), and linear
/// interpolation back; built column by column from unit vectors, stored by rows.
SampleFilter BuildSampleFilter(const std::vector<double>& phi, double window_rad, int order) {
  SampleFilter f;
  const size_t n = phi.size();
  if (!(window_rad > 0) || n < 3) return f;
  double hu = phi.back() - phi.front();
  for (size_t i = 1; i < n; ++i) hu = std::min(hu, phi[i] - phi[i - 1]);
  const int nu = static_cast<int>(std::floor((phi.back() - phi.front()) / hu + 1e-9)) + 1;
  int w = static_cast<int>(std::lround(window_rad / hu));
  if (w % 2 == 0) ++w;
  w = std::max(w, std::max(3, order + 2 + (order % 2 == 0 ? 1 : 0)));
  if (w % 2 == 0) ++w;
  if (w > nu) return f;  // a window longer than the trace: left unfiltered
  std::vector<double> u(nu);
  for (int j = 0; j < nu; ++j) u[j] = phi.front() + j * hu;
  // Interpolation weights: value at x from a table on `xs` (index of the left node, fraction).
  auto locate = [](const std::vector<double>& xs, double x, size_t* i, double* t) {
    size_t k = std::upper_bound(xs.begin(), xs.end(), x) - xs.begin();
    k = std::clamp<size_t>(k, 1, xs.size() - 1);
    *i = k - 1;
    *t = std::clamp((x - xs[k - 1]) / (xs[k] - xs[k - 1]), 0.0, 1.0);
  };
  std::vector<std::vector<double>> dense(n, std::vector<double>(n, 0.0));
  std::vector<double> col(nu);
  for (size_t c = 0; c < n; ++c) {
    for (int j = 0; j < nu; ++j) {
      size_t i;
      double t;
      locate(phi, u[j], &i, &t);
      col[j] = (i == c ? 1.0 - t : 0.0) + (i + 1 == c ? t : 0.0);
    }
    const std::vector<double> s = analysis::SmoothSavitzkyGolay(col, w, order, false);
    for (size_t r = 0; r < n; ++r) {
      size_t j;
      double t;
      locate(u, phi[r], &j, &t);
      dense[r][c] = (1.0 - t) * s[j] + t * s[j + 1];
    }
  }
  f.start.resize(n);
  f.w.resize(n);
  for (size_t r = 0; r < n; ++r) {
    size_t a = 0, b = n;
    while (a < n && std::fabs(dense[r][a]) < 1e-15) ++a;
    while (b > a && std::fabs(dense[r][b - 1]) < 1e-15) --b;
    f.start[r] = static_cast<int>(a);
    f.w[r].assign(dense[r].begin() + a, dense[r].begin() + b);
  }
  return f;
}

/// Resamples a strictly increasing trace onto a uniform grid if its steps are not uniform.
bool UniformSamples(const std::vector<double>& theta, const std::vector<double>& y, double* theta0,
                    double* step, std::vector<double>* out) {
  const size_t n = theta.size();
  *theta0 = theta.front();
  *step = (theta.back() - theta.front()) / static_cast<double>(n - 1);
  double dev = 0;
  for (size_t i = 1; i < n; ++i) dev = std::max(dev, std::fabs(theta[i] - theta[i - 1] - *step));
  if (dev <= 1e-3 * *step) {
    *out = y;
    return true;
  }
  out->resize(n);
  size_t j = 0;
  for (size_t i = 0; i < n; ++i) {
    const double t = *theta0 + *step * static_cast<double>(i);
    while (j + 2 < n && theta[j + 1] < t) ++j;
    const double a = (t - theta[j]) / (theta[j + 1] - theta[j]);
    (*out)[i] = y[j] + (y[j + 1] - y[j]) * std::clamp(a, 0.0, 1.0);
  }
  return false;
}

/// Linear interpolation on a strictly increasing table (clamped), with 4π wrap into its range.
double Linear(const std::vector<double>& x, const std::vector<double>& y, double t) {
  t = WrapTowards(t, x.front(), x.back());
  if (t <= x.front()) return y.front();
  if (t >= x.back()) return y.back();
  const size_t j = std::upper_bound(x.begin(), x.end(), t) - x.begin();
  const double a = (t - x[j - 1]) / (x[j] - x[j - 1]);
  return y[j - 1] + (y[j] - y[j - 1]) * a;
}

ceres::LinearSolverType LinearSolver(const std::string& s) {
  return s == "DENSE_NORMAL_CHOLESKY" ? ceres::DENSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
}

/// Early stop of a multi-start search (MultiStartSpec::stop_early): the starts of one search
/// (the fit, or one fold) share a registry. A start stops at the first accepted iterate of a
/// fitting stage whose parameters (model and nuisance) all lie within stop_tolerance of their
/// bound span (stored space: ln v on a log scale; no finite bounds: of max(1, |v|)) of where a
/// completed earlier start ended the same stage by convergence, with a cost within kStopCostShare
/// of that start's cost there.
/// The rule is applied in start order to each start's recorded iterates once every earlier start
/// is decided, so which starts stop, where and on whose minimum does not depend on the threads or
/// their timing; a running start stops at once when the rule already holds against a decided one.

class StartRegistry {
 public:
  /// One accepted iterate: the fitting stage (its index among the solves), the Ceres iteration,
  /// the model blocks' stored values and spans, the file values of Recipe::free, and the cost.
  struct Iterate {
    int stage = 0;
    std::string stage_name;
    int iteration = 0;
    std::vector<double> x, span, file;
    double cost = 0;
    bool converged = false;  ///< the end of a stage that Ceres ended by convergence
  };
  struct Decision {
    bool stopped = false;
    int joins = -1;  ///< the completed start whose minimum it was heading for
    Iterate at;      ///< where it stopped
  };

  StartRegistry(int starts, double tolerance) : tol_(tolerance), runs_(starts) {}

  /// Start s's accepted iterate; true when the rule holds against a start already decided.
  bool Record(int s, Iterate it) {
    std::lock_guard<std::mutex> lock(mu_);
    Run& r = runs_[s];
    if (static_cast<int>(r.stage_end.size()) <= it.stage) r.stage_end.resize(it.stage + 1);
    r.stage_end[it.stage] = it;  // the last accepted iterate of a stage is where it ended
    r.iterates.push_back(std::move(it));
    return Joins(s, r.iterates.back(), true) >= 0;
  }

  /// Start s's stage ended; `converged`: by Ceres' convergence (only such an end is a minimum
  /// found).
  void EndStage(int s, int stage, bool converged) {
    std::lock_guard<std::mutex> lock(mu_);
    Run& r = runs_[s];
    if (stage < static_cast<int>(r.stage_end.size())) r.stage_end[stage].converged = converged;
  }

  /// Start s has finished (run to its end, stopped, or failed with an exception; `usable`: every
  /// fitting stage usable, so that its stage ends are minima others may join): decides every
  /// start that can be, and drops the iterates of those decided.
  void Finish(int s, bool usable) {
    std::lock_guard<std::mutex> lock(mu_);
    if (runs_[s].finished) return;
    runs_[s].finished = true;
    runs_[s].usable = usable;
    while (next_ < static_cast<int>(runs_.size()) && runs_[next_].finished) {
      Run& r = runs_[next_];
      for (const Iterate& it : r.iterates) {
        const int j = Joins(next_, it, false);
        if (j >= 0) {
          r.decision.stopped = true;
          r.decision.joins = j;
          r.decision.at = it;
          break;
        }
      }
      r.decided = true;
      std::vector<Iterate>().swap(r.iterates);
      ++next_;
    }
  }

  /// After every start has finished.
  const Decision& Of(int s) const { return runs_[s].decision; }

 private:
  struct Run {
    std::vector<Iterate> iterates;
    std::vector<Iterate> stage_end;
    bool finished = false, decided = false, usable = false;
    Decision decision;
  };

  /// The lowest completed start j < s whose end of it.stage the iterate is heading for (−1: none).
  /// Live: only starts decided so far; after the fact every earlier start is decided.
  int Joins(int s, const Iterate& it, bool live) const {
    for (int j = 0; j < s; ++j) {
      const Run& o = runs_[j];
      if (!o.decided) {
        if (live) continue;
        throw std::logic_error("StartRegistry: start " + std::to_string(j) + " undecided");
      }
      if (o.decision.stopped || !o.usable || static_cast<int>(o.stage_end.size()) <= it.stage)
        continue;
      const Iterate& e = o.stage_end[it.stage];
      // Far below that start's cost it is past its minimum, not heading for it.
      if (!e.converged || e.x.size() != it.x.size() ||
          !(std::fabs(it.cost - e.cost) <= kStopCostShare * e.cost))
        continue;
      bool near = true;
      for (size_t b = 0; b < it.x.size() && near; ++b) {
        const double span =
            std::isfinite(it.span[b]) ? it.span[b] : std::max(1.0, std::fabs(e.x[b]));
        near = std::fabs(it.x[b] - e.x[b]) <= tol_ * span;
      }
      if (near) return j;
    }
    return -1;
  }

  double tol_;
  std::mutex mu_;
  std::vector<Run> runs_;
  int next_ = 0;
};

/// A start's place in its search (null registry: a single run, nothing stops).
struct StartSlot {
  StartRegistry* registry = nullptr;
  int index = 0;
};

/// The whole state of one calibration run.
class Calibrator {
 public:
  Calibrator(const Recipe& r, const engine::EngineModel& model, const engine::MeasurementSet& set,
             const CalibrationOptions& opt, StartSlot slot = {})
      : r_(r), model_(model), set_(set), opt_(opt), slot_(slot) {}

  CalibrationResult Run();
  PointJacobian Jacobian(const std::string& point, int repetitions);

 private:
  void Prepare();
  [[noreturn]] void RecipeError(const std::string& ptr, const std::string& what) const {
    throw ConfigError(r_.label + ": " + ptr + ": " + what);
  }
  [[noreturn]] void PointError(const PointRun& pr, const std::string& what) const {
    throw DataError((set_.path.empty() ? set_.name : set_.path) + ": operating point \"" +
                    pr.m->name + "\": " + what);
  }
  void Warn(const std::string& w) {
    result_.warnings.push_back(w);
    if (opt_.progress) std::fprintf(opt_.progress, "idisim calibrate: warning: %s\n", w.c_str());
  }
  void Validate();
  std::vector<std::vector<int>> Groups(Scope scope) const;
  void SetUpPoint(PointRun* pr);
  void BuildBlocks();
  void BuildResidual(PointRun* pr);
  engine::EngineModel PointParams(const PointRun& pr) const;
  void RefreshReference(PointRun* pr, bool initial);
  std::vector<int> SelectPoints(const PointSelector& s) const;
  StageResult Solve(const std::string& name, const std::vector<int>& points,
                    const std::set<int>& free, int max_iterations, bool keep);
  void Covariance();
  void Identifiability();
  PointMetrics Metrics(const PointRun& pr) const;
  PointMetrics AsRun(int k);
  bool LiveSetup(int k, const std::vector<double>& v, ClosedCycleSetup* out) const;
  double FreeValueFile(int free_index, int point_index) const;
  void PredictHeldOut();
  void ParameterTable();
  void Gates();

  const Recipe& r_;
  const engine::EngineModel& model_;
  const engine::MeasurementSet& set_;
  CalibrationOptions opt_;
  CalibrationResult result_;
  std::vector<ModelInput> model_inputs_;
  std::vector<double> initial_file_;  ///< per free spec
  std::vector<PointRun> points_;
  std::vector<Block> blocks_;
  std::vector<std::unique_ptr<ceres::CostFunction>> priors_;  ///< per block (may be null)
  std::unique_ptr<ceres::LossFunction> loss_;
  std::unique_ptr<ceres::Problem> final_problem_;
  std::vector<int> final_free_;  ///< block indices free in the final stage (order of covariance)
  int num_fields_ = 0;
  // Early stop of a multi-start search: the start's slot, whether a fitting stage is solving
  // (its index among the solves), and whether the start stopped.
  StartSlot slot_;
  int fitting_stage_ = -1;
  bool stopped_ = false;
  StartRegistry::Iterate CurrentIterate(int iteration, double cost) const;
  /// The result of a start that stopped: its stages so far and its parameter table (the initial
  /// values); the search records where it stopped (StartRegistry::Decision).
  CalibrationResult Stopped() {
    fitting_stage_ = -1;
    FinishFitting();
    ParameterTable();
    result_.status = "stopped";
    result_.final_cost = kInf;  // no result: never the best
    return result_;
  }
  void FinishFitting() {
    if (!slot_.registry) return;
    bool usable = true;
    for (const auto& st : result_.stages) usable = usable && st.usable;
    slot_.registry->Finish(slot_.index, usable && !stopped_);
  }
};

/// The blocks' values of an accepted iterate (after Ceres has copied it into the blocks).
StartRegistry::Iterate Calibrator::CurrentIterate(int iteration, double cost) const {
  StartRegistry::Iterate it;
  it.stage = fitting_stage_;
  it.iteration = iteration;
  it.cost = cost;
  for (const Block& b : blocks_) {
    if (b.predicted || b.from_calibration) continue;
    it.x.push_back(b.value);
    it.span.push_back(b.upper - b.lower);
  }
  for (size_t i = 0; i < r_.free.size(); ++i)
    it.file.push_back(FreeValueFile(static_cast<int>(i), -2));
  return it;
}

/// Hands every accepted iterate of a fitting stage to the start's registry and ends the solve when
/// the start is heading for a minimum an earlier start found.
class StopCallback : public ceres::IterationCallback {
 public:
  explicit StopCallback(std::function<bool(int, double)> record) : record_(std::move(record)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (s.iteration > 0 && !s.step_is_successful) return ceres::SOLVER_CONTINUE;
    return record_(s.iteration, s.cost) ? ceres::SOLVER_TERMINATE_SUCCESSFULLY
                                        : ceres::SOLVER_CONTINUE;
  }

 private:
  std::function<bool(int, double)> record_;
};

void Calibrator::Validate() {
  const auto& mp = model_;
  // Free parameters against the model.
  for (size_t i = 0; i < r_.free.size(); ++i) {
    const FreeSpec& f = r_.free[i];
    for (size_t k = 0; k < f.pointers.size(); ++k) {
      const std::string why = f.config ? (std::isnan(GetField(mp, f.pointers[k]))
                                              ? std::string("is not a field of this model")
                                              : std::string())
                                       : MissingFieldReason(mp, f.pointers[k]);
      if (!why.empty())
        RecipeError(f.json_pointer + "/pointer",
                    "\"" + f.pointers[k] + "\" " + why + "; " + r_.model_path +
                        (mp.HasPrechamber() ? " is an IDI model" : " is a DI model"));
    }
    const double v = f.initial ? *f.initial : GetField(mp, f.pointers[0]);
    if (!(v >= f.lower && v <= f.upper))
      RecipeError(f.json_pointer, "the model value " + Num(v) + " of " + f.pointers[0] +
                                      " is outside the bounds [" + Num(f.lower) + ", " +
                                      Num(f.upper) + "]; give \"initial\"");
    initial_file_.push_back(v);
    ModelInput mi;
    mi.scale = f.scale;
    mi.config = f.config;
    const double width = std::isfinite(f.upper - f.lower) ? f.upper - f.lower : 0.0;
    mi.live_step = 1e-4 * (f.scale == Scale::kLog ? std::fabs(v) : std::max(std::fabs(v), width));
    if (!(mi.live_step > 0)) mi.live_step = 1e-7;
    for (size_t k = 0; k < f.pointers.size() && !f.config; ++k) {
      mi.ordinals.push_back(FieldOrdinal(mp, f.pointers[k]));
      mi.si_scale.push_back(f.fields[k].scale);
      mi.si_offset.push_back(f.fields[k].offset);
    }
    model_inputs_.push_back(std::move(mi));
  }
  if (r_.ivc_state == IvcState::kModel) {
    for (Nuisance n : {Nuisance::kIvcPressBar, Nuisance::kIvcTempK})
      if (r_.nuisance[static_cast<int>(n)].enabled)
        RecipeError(std::string("/nuisances/") + NuisanceName(n),
                    "must be false with \"ivc_state\": \"model\" (the IVC state is the model's "
                    "own)");
    if (r_.derivatives == Derivatives::kAutomaticDynamic)
      RecipeError("/derivatives",
                  "\"automatic_dynamic\" cannot differentiate the model's own IVC state; use "
                  "\"automatic\" or \"numeric\" with \"ivc_state\": \"model\"");
  }
  // Point names.
  std::map<std::string, int> index;
  for (size_t i = 0; i < set_.points.size(); ++i) {
    if (!index.emplace(set_.points[i].name, static_cast<int>(i)).second)
      throw DataError(set_.path + ": duplicate operating point name \"" + set_.points[i].name +
                      "\"");
  }
  auto check = [&](const std::string& name, const std::string& ptr) {
    if (!index.count(name)) {
      std::string list;
      for (const auto& p : set_.points) list += (list.empty() ? "" : ", ") + p.name;
      RecipeError(ptr, "no operating point \"" + name + "\" in " +
                           (set_.path.empty() ? set_.name : set_.path) + " (points: " + list + ")");
    }
  };
  for (size_t i = 0; i < r_.points.size(); ++i) check(r_.points[i], "/points/" + std::to_string(i));
  for (size_t i = 0; i < r_.predict.points.size(); ++i)
    check(r_.predict.points[i], "/predict/points/" + std::to_string(i));
  for (const auto& [name, w] : r_.weight_points) check(name, "/weights/points/" + name);
  for (const auto& st : r_.stages)
    for (size_t i = 0; i < st.points.names.size(); ++i)
      check(st.points.names[i], st.points.json_pointer + "/" + std::to_string(i));
  // The points used.
  std::set<std::string> predicted(r_.predict.points.begin(), r_.predict.points.end());
  std::vector<std::string> used = r_.points;
  if (used.empty())
    for (const auto& p : set_.points) used.push_back(p.name);
  for (const auto& p : r_.predict.points)
    if (std::find(used.begin(), used.end(), p) == used.end()) used.push_back(p);
  for (const auto& name : used) {
    PointRun pr;
    pr.set_index = index.at(name);
    pr.m = &set_.points[pr.set_index];
    pr.motored = pr.m->fuel_kg <= 0;
    pr.predicted = predicted.count(name) > 0;
    auto it = r_.weight_points.find(name);
    pr.weight = it == r_.weight_points.end() ? 1.0 : it->second;
    points_.push_back(std::move(pr));
  }
  int fit = 0;
  for (const auto& p : points_) fit += p.predicted ? 0 : 1;
  if (fit == 0 && !r_.validate_only)
    RecipeError("/predict/points", "every operating point is held out: nothing to fit");
  for (const auto& st : r_.stages)
    for (size_t i = 0; i < st.points.names.size(); ++i)
      if (predicted.count(st.points.names[i]))
        RecipeError(st.points.json_pointer + "/" + std::to_string(i),
                    "\"" + st.points.names[i] + "\" is held out in /predict/points");
}

engine::EngineModel Calibrator::PointParams(const PointRun& pr) const {
  engine::EngineModel model = model_;
  const auto& m = *pr.m;
  engine::ModelConfig& p = model.config;
  p.operating.speed_rad_s = m.speed_rad_s;
  p.operating.fuel_kg = m.fuel_kg;
  p.boundary.p_intake_pa = m.p_intake_pa;
  p.boundary.t_intake_k = m.t_intake_k;
  if (m.has_injection_timing) p.injection.static_timing_rad = m.static_injection_rad;
  // A calibrated breathing field replaces the point's measured one; free values last.
  for (const auto& ptr : r_.model_fields_over_points) SetField(&model, ptr, GetField(model_, ptr));
  for (size_t i = 0; i < r_.free.size(); ++i)
    for (const auto& ptr : r_.free[i].pointers)
      SetField(&model, ptr,
               FreeValueFile(static_cast<int>(i), static_cast<int>(&pr - points_.data())));
  return model;
}

/// ivc_state "model": the closed-cycle setup of point k at the inputs `v` (file units, the point's
/// input order): the point's model with every free value of `v` applied, run to a tight periodic
/// tolerance from the state of the last reference refresh, its IVC state as the start.
bool Calibrator::LiveSetup(int k, const std::vector<double>& v, ClosedCycleSetup* out) const {
  const PointRun& pr = points_[k];
  const auto& d = *pr.data;
  engine::EngineModel m = pr.live_base;
  for (size_t i = 0; i < d.inputs.size(); ++i) {
    const InputRole role = d.inputs[i].role;
    if (role != InputRole::kModel && role != InputRole::kConfig) continue;
    for (const auto& ptr : r_.free[d.inputs[i].model_input].pointers) SetField(&m, ptr, v[i]);
  }
  m.config.numerics.steady_tolerance = std::min(m.config.numerics.steady_tolerance, 1e-9);
  m.config.numerics.max_cycles = std::max(m.config.numerics.max_cycles, 60);
  engine::SteadyOptions so;
  so.record_trace = false;
  so.cycle_start_rad = d.setup.grid.front();
  so.fixed_steps = true;  // enters the residual
  so.initial_state = &pr.live_warm;
  so.initial_exhaust_products_fraction = pr.live_warm_y_ex;
  const engine::SteadyResult res = engine::RunSteady(m, so);
  if (res.summary.diverged) return false;
  for (double x : res.ivc_state)
    if (!std::isfinite(x)) return false;
  out->base = m;
  out->gas = d.setup.gas;
  out->cond =
      engine::MakeConditions(m.config, pr.m->speed_rad_s, pr.m->fuel_kg, pr.m->fuel_kg, 0.0);
  out->cond.gas_exchange = false;
  out->grid = d.setup.grid;
  out->sample_index = d.setup.sample_index;
  out->ivc_ref = res.ivc_state;
  return true;
}

/// Current file-unit value of free spec i at point k (blocks if built, else the initial value).
double Calibrator::FreeValueFile(int free_index, int point_index) const {
  if (blocks_.empty()) return initial_file_[free_index];
  const bool per_point = r_.free[free_index].per_point;
  double sum = 0;
  int count = 0;
  for (const Block& b : blocks_) {
    if (b.nuisance || b.free_index != free_index) continue;
    if (!per_point) return b.File();
    if (point_index >= 0 && b.AppliesTo(point_index)) return b.File();
    if (!b.predicted) {
      sum += b.File();
      ++count;
    }
  }
  return count ? sum / count : initial_file_[free_index];
}

void Calibrator::RefreshReference(PointRun* pr, bool initial) {
  const engine::EngineModel p = PointParams(*pr);
  engine::SteadyOptions so;
  so.record_trace = false;
  so.cycle_start_rad = pr->data->setup.grid.front();
  so.fixed_steps = true;  // the reference of the fixed-grid closed-cycle residual
  const engine::SteadyResult res = engine::RunSteady(p, so);
  bool finite = std::isfinite(res.summary.imep_net_pa);
  for (double v : res.ivc_state) finite = finite && std::isfinite(v);
  if (!finite) {
    if (initial)
      PointError(*pr,
                 "the model diverges at this operating point with the initial parameters "
                 "(steady run for the reference IVC state)");
    Warn("reference steady run diverged at \"" + pr->m->name + "\"; kept the previous IVC state");
    return;
  }
  if (!res.summary.converged)
    Warn("reference steady run at \"" + pr->m->name + "\" did not reach the periodic tolerance");
  auto& d = *pr->data;
  d.setup.ivc_ref = res.ivc_state;
  pr->live_base = p;
  pr->live_warm = res.end_state;
  pr->live_warm_y_ex = res.exhaust_products_fraction;
  d.ClearLive();
  const auto& st = res.ivc_state;
  thermo::GasModel gas(p.config.gas);
  engine::CycleModel<double> model(p.cylinder, p.config, gas);
  const double phi0 = d.setup.grid.front();
  const auto cm = model.Props(st, engine::kMain, geometry::MainVolume(p.cylinder.geometry, phi0));
  d.p_ivc_fixed_pa = cm.p;
  d.t_ivc_fixed_k = cm.temp;
}

void Calibrator::SetUpPoint(PointRun* pr) {
  const auto& m = *pr->m;
  auto& d = *pr->data;
  const engine::EngineModel model = PointParams(*pr);
  const engine::ModelConfig& p = model.config;
  d.setup.base = model;
  d.setup.gas = thermo::GasModel(p.gas);
  d.setup.cond = engine::MakeConditions(p, m.speed_rad_s, m.fuel_kg, m.fuel_kg, 0.0);
  d.setup.cond.gas_exchange = false;
  if (!(m.speed_rad_s > 0)) PointError(*pr, "speed must be > 0");
  // Grid and window. The closed cycle starts at IVC; with the intake timing offset free, at the
  // latest IVC its bounds allow (plus 0.1°, beyond the live sensitivities' step), so every trial
  // model's intake is closed there and its steady runs start there too (LiveSetup).
  double start = engine::IvcAngle(p);
  for (const FreeSpec& f : r_.free)
    for (const std::string& ptr : f.pointers)
      if (ptr == "/valves/intake/timing_offset_deg") {
        // Every trial's IVC within 60° before that start (RunSteady's rule): bounds of < 59°.
        if (!(f.upper - f.lower <= 59.0))
          RecipeError(f.json_pointer, "the bounds of /valves/intake/timing_offset_deg span " +
                                          Num(f.upper - f.lower) +
                                          " deg: at most 59 (the closed cycle starts at the "
                                          "latest IVC they allow and must follow every trial's)");
        start = ToTdcFrame(p.intake.close_rad + units::DegToRad(f.upper + 0.1));
      }
  std::vector<double> grid = engine::CycleGrid(p, start);
  const double phi0 = grid.front();
  const double evo = WrapToCycle(p.exhaust.Opens(), phi0);
  auto frame = [&](double a) { return WrapToCycle(a, phi0, 1e-9); };
  const double ws = r_.window_start_ivc ? phi0 : frame(r_.window_start_rad);
  const double we = r_.window_end_evo ? evo : frame(r_.window_end_rad);
  auto deg = [](double a) { return ToTdcFrameDeg(units::RadToDeg(a)); };
  if (!(ws < we) || we > evo + 1e-9)
    RecipeError("/window", "the window [" + Num(deg(ws)) + ", " + Num(deg(we)) +
                               "] deg must lie inside IVC .. EVO = [" + Num(deg(phi0)) + ", " +
                               Num(deg(evo)) + "] deg of the model (closed cycle)");
  d.setup.sample_index.clear();
  d.sample_phi.clear();
  for (size_t i = 0; i < grid.size(); ++i)
    if (grid[i] >= ws - 1e-9 && grid[i] <= we + 1e-9) {
      d.setup.sample_index.push_back(static_cast<int>(i));
      d.sample_phi.push_back(grid[i]);
    }
  if (d.sample_phi.size() < 10) RecipeError("/window", "fewer than 10 grid points in the window");
  d.filter = BuildSampleFilter(d.sample_phi, m.applied_filter_window_rad, m.applied_filter_order);
  grid.resize(d.setup.sample_index.back() + 1);
  d.setup.grid = std::move(grid);

  // Measured traces.
  const size_t n = m.theta_rad.size();
  if (n < 8) PointError(*pr, "trace has fewer than 8 samples");
  if (m.p_main_pa.size() != n) PointError(*pr, "p_main has another length than theta");
  for (size_t i = 1; i < n; ++i)
    if (!(m.theta_rad[i] > m.theta_rad[i - 1]))
      PointError(*pr, "crank angles are not strictly increasing at sample " + std::to_string(i));
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(m.p_main_pa[i]))
      PointError(*pr, "non-finite pressure at sample " + std::to_string(i));
  double t0, h;
  std::vector<double> pm;
  if (!UniformSamples(m.theta_rad, m.p_main_pa, &t0, &h, &pm))
    Warn("\"" + m.name + "\": crank angles are not uniform; resampled (linear) onto a " +
         Num(units::RadToDeg(h)) + " deg grid");
  d.main.Reset(t0, h, pm);
  const double span = m.theta_rad.back() - m.theta_rad.front();
  const bool full_cycle = span >= 4 * kPi - 1.5 * h;
  const auto& tdc = r_.nuisance[static_cast<int>(Nuisance::kTdcDeg)];
  const double dmin = tdc.enabled ? units::DegToRad(*tdc.lower) : 0.0;
  const double dmax = tdc.enabled ? units::DegToRad(*tdc.upper) : 0.0;
  if (!full_cycle) {
    auto wrap = [&](double a) { return WrapTowards(a, m.theta_rad.front(), m.theta_rad.back()); };
    const double a = wrap(d.sample_phi.front() + dmin), b = wrap(d.sample_phi.back() + dmax);
    if (a < m.theta_rad.front() || b > m.theta_rad.back() || b < a)
      PointError(*pr, "the trace [" + Num(units::RadToDeg(m.theta_rad.front())) + ", " +
                          Num(units::RadToDeg(m.theta_rad.back())) +
                          "] deg does not cover the residual window (with the TDC-offset bounds)");
  }
  pr->use_pre = model.HasPrechamber() && !m.p_pre_pa.empty() && r_.weight_pre > 0;
  if (!model.HasPrechamber() && !m.p_pre_pa.empty())
    Warn("\"" + m.name + "\": prechamber trace ignored (DI model)");
  if (pr->use_pre) {
    if (m.p_pre_pa.size() != n) PointError(*pr, "p_pre has another length than theta");
    std::vector<double> pp;
    UniformSamples(m.theta_rad, m.p_pre_pa, &t0, &h, &pp);
    d.pre.Reset(t0, h, pp);
  }
  // Weights √w/σ.
  auto sigma_at = [&](const std::vector<double>& sig, double phi) {
    double s = r_.sigma_constant_pa;
    if (!r_.sigma_constant && sig.size() == n) s = Linear(m.theta_rad, sig, phi);
    if (!(s > 0) || !std::isfinite(s)) s = r_.sigma_floor_pa;
    return std::max(s, r_.sigma_floor_pa);
  };
  if (!r_.sigma_constant && m.sigma_pa.size() != n)
    Warn("\"" + m.name + "\": no per-sample sigma; using sigma/constant_bar = " +
         Num(units::PaToBar(r_.sigma_constant_pa)) + " bar");
  d.w_main.clear();
  d.w_pre.clear();
  for (double phi : d.sample_phi) {
    d.w_main.push_back(std::sqrt(pr->weight * r_.weight_main) / sigma_at(m.sigma_pa, phi));
    if (pr->use_pre)
      d.w_pre.push_back(std::sqrt(pr->weight * r_.weight_pre) /
                        sigma_at(m.sigma_pre_pa.empty() ? m.sigma_pa : m.sigma_pre_pa, phi));
  }
  d.peg_pre_shares_main = true;
}

/// The groups of points that share one value of a parameter of this scope, in point order: one
/// group of every point (engine), one per session label (session), one per point (point).
std::vector<std::vector<int>> Calibrator::Groups(Scope scope) const {
  std::vector<std::vector<int>> out;
  const int n = static_cast<int>(points_.size());
  if (scope == Scope::kEngine) {
    out.emplace_back();
    for (int k = 0; k < n; ++k) out.back().push_back(k);
  } else if (scope == Scope::kPoint) {
    for (int k = 0; k < n; ++k) out.push_back({k});
  } else {
    std::map<std::string, int> index;
    for (int k = 0; k < n; ++k) {
      auto [it, added] = index.emplace(points_[k].m->session, static_cast<int>(out.size()));
      if (added) out.emplace_back();
      out[it->second].push_back(k);
    }
  }
  return out;
}

void Calibrator::BuildBlocks() {
  // Common part of a block that covers the points `group` with scope `scope`.
  auto cover = [&](Block* b, Scope scope, const std::vector<int>& group) {
    b->scope = scope;
    if (scope != Scope::kEngine) b->members = group;
    if (scope == Scope::kPoint) {
      b->point_index = group.front();
      b->point = points_[group.front()].m->name;
      b->name = b->quantity + "@" + b->point;
    } else if (scope == Scope::kSession) {
      b->session = points_[group.front()].m->session;
      b->name = b->quantity + "@session:" + b->session;
    } else {
      b->name = b->quantity;
    }
    b->predicted = true;
    for (int k : group) b->predicted = b->predicted && points_[k].predicted;
  };
  // Model parameters.
  for (size_t i = 0; i < r_.free.size(); ++i) {
    const FreeSpec& f = r_.free[i];
    for (const auto& group : Groups(f.scope)) {
      Block b;
      b.free_index = static_cast<int>(i);
      b.quantity = f.name;
      cover(&b, f.scope, group);
      b.scale = f.scale;
      b.initial_file = initial_file_[i];
      b.value = b.ToStored(initial_file_[i]);
      b.lower = std::isfinite(f.lower) ? b.ToStored(f.lower) : -kInf;
      b.upper = std::isfinite(f.upper) ? b.ToStored(f.upper) : kInf;
      b.prior = f.prior;
      b.prior_mean = f.prior.mean ? *f.prior.mean : initial_file_[i];
      blocks_.push_back(b);
    }
  }
  // Nuisances.
  for (int n = 0; n < static_cast<int>(Nuisance::kCount); ++n) {
    const NuisanceSpec& s = r_.nuisance[n];
    const Nuisance kind = static_cast<Nuisance>(n);
    if (!s.enabled) continue;
    for (auto group : Groups(s.scope)) {
      // The prechamber peg exists only at points with a prechamber trace.
      if (kind == Nuisance::kPegPreBar) {
        group.erase(
            std::remove_if(group.begin(), group.end(), [&](int k) { return !points_[k].use_pre; }),
            group.end());
        if (group.empty()) continue;
      }
      Block b;
      b.nuisance = true;
      b.kind = kind;
      b.quantity = NuisanceName(kind);
      cover(&b, s.scope, group);
      const PointRun& first = points_[group.front()];
      double init = 0;
      if (kind == Nuisance::kIvcTempK) init = first.data->t_ivc_fixed_k;
      if (kind == Nuisance::kIvcPressBar) init = first.data->p_ivc_fixed_pa / units::kPaPerBar;
      if (s.initial) init = *s.initial;
      // Validation: a session (or the engine) the calibration knows keeps the calibration's value.
      const auto known = r_.session_values.find(
          {b.quantity, s.scope == Scope::kEngine ? std::string("*") : b.session});
      if (s.scope != Scope::kPoint && known != r_.session_values.end()) {
        init = known->second;
        b.from_calibration = true;
        b.predicted = false;
      }
      b.lower = *s.lower;
      b.upper = *s.upper;
      if (init < b.lower || init > b.upper) {
        const double c = std::clamp(init, b.lower, b.upper);
        Warn(b.name + ": initial value " + Num(init) + " outside its bounds; starts at " + Num(c));
        init = c;
      }
      b.initial_file = init;
      b.value = init;
      b.prior = s.prior;
      b.prior_mean = s.prior.mean ? *s.prior.mean : init;
      blocks_.push_back(b);
    }
  }
  priors_.resize(blocks_.size());
  for (size_t i = 0; i < blocks_.size(); ++i) {
    const Block& b = blocks_[i];
    if (!b.prior.enabled) continue;
    priors_[i] = std::make_unique<ceres::AutoDiffCostFunction<PriorResidual, 1, 1>>(
        new PriorResidual{b.prior_mean, b.prior.sigma, b.scale == Scale::kLog});
  }
}

void Calibrator::BuildResidual(PointRun* pr) {
  auto& d = *pr->data;
  const int k = static_cast<int>(pr - points_.data());
  d.model_inputs = &model_inputs_;
  d.inputs.clear();
  pr->input_blocks.clear();
  for (size_t i = 0; i < blocks_.size(); ++i) {
    const Block& b = blocks_[i];
    if (!b.AppliesTo(k)) continue;
    ResidualInput in;
    if (!b.nuisance) {
      in.role = r_.free[b.free_index].config ? InputRole::kConfig : InputRole::kModel;
      in.model_input = b.free_index;
    } else {
      switch (b.kind) {
        case Nuisance::kPegBar:
          in.role = InputRole::kPeg;
          break;
        case Nuisance::kPegPreBar:
          in.role = InputRole::kPegPre;
          break;
        case Nuisance::kTdcDeg:
          in.role = InputRole::kTdc;
          break;
        case Nuisance::kIvcTempK:
          in.role = InputRole::kIvcTemperature;
          break;
        case Nuisance::kIvcPressBar:
          in.role = InputRole::kIvcPressure;
          break;
        default:
          break;
      }
    }
    d.inputs.push_back(in);
    pr->input_blocks.push_back(static_cast<int>(i));
  }
  d.IndexFields(num_fields_);
  if (r_.ivc_state == IvcState::kModel)
    d.live = [this, k](const std::vector<double>& v, ClosedCycleSetup* out) {
      return LiveSetup(k, v, out);
    };
  pr->functor = std::make_unique<PointResidual>(&d);
  switch (r_.derivatives) {
    case Derivatives::kAutomatic:
      pr->cost = std::make_unique<PointCostFunction>(&d);
      break;
    case Derivatives::kAutomaticDynamic: {
      auto c = std::make_unique<ceres::DynamicAutoDiffCostFunction<PointResidual, 8>>(
          pr->functor.get(), ceres::DO_NOT_TAKE_OWNERSHIP);
      for (size_t i = 0; i < d.inputs.size(); ++i) c->AddParameterBlock(1);
      c->SetNumResiduals(d.NumResiduals());
      pr->cost = std::move(c);
      break;
    }
    case Derivatives::kNumeric: {
      // With the live IVC state a residual carries the steady run's periodic tolerance (1e-9):
      // steps of 1e-4 of the value keep it out of the differences.
      ceres::NumericDiffOptions ndo;
      if (r_.ivc_state == IvcState::kModel) ndo.relative_step_size = 1e-4;
      auto c =
          std::make_unique<ceres::DynamicNumericDiffCostFunction<PointResidual, ceres::CENTRAL>>(
              pr->functor.get(), ceres::DO_NOT_TAKE_OWNERSHIP, ndo);
      for (size_t i = 0; i < d.inputs.size(); ++i) c->AddParameterBlock(1);
      c->SetNumResiduals(d.NumResiduals());
      pr->cost = std::move(c);
      break;
    }
  }
}

std::vector<int> Calibrator::SelectPoints(const PointSelector& s) const {
  std::vector<int> out;
  for (size_t k = 0; k < points_.size(); ++k) {
    const PointRun& p = points_[k];
    if (p.predicted) continue;
    bool take = s.kind == PointSelector::kAll || (s.kind == PointSelector::kMotored && p.motored) ||
                (s.kind == PointSelector::kFired && !p.motored);
    if (s.kind == PointSelector::kNames)
      take = std::find(s.names.begin(), s.names.end(), p.m->name) != s.names.end();
    if (take) out.push_back(static_cast<int>(k));
  }
  return out;
}

StageResult Calibrator::Solve(const std::string& name, const std::vector<int>& points,
                              const std::set<int>& free, int max_iterations, bool keep) {
  StageResult sr;
  sr.name = name;
  const auto t0 = Clock::now();
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  auto problem = std::make_unique<ceres::Problem>(po);
  std::set<int> used;
  for (int k : points) {
    PointRun& pr = points_[k];
    std::vector<double*> ptrs;
    for (int b : pr.input_blocks) {
      ptrs.push_back(&blocks_[b].value);
      used.insert(b);
    }
    problem->AddResidualBlock(pr.cost.get(), loss_.get(), ptrs);
    sr.points.push_back(pr.m->name);
    // The residuals that carry weight: a stage's window end (WindowEnd) or a point weight of 0
    // zeroes some, and they count for neither the residual variance nor the report.
    const auto& d = *pr.data;
    sr.num_residuals += static_cast<int>(
        std::count_if(d.w_main.begin(), d.w_main.end(), [](double w) { return w != 0.0; }) +
        std::count_if(d.w_pre.begin(), d.w_pre.end(), [](double w) { return w != 0.0; }));
  }
  for (int b : used) {
    Block& bl = blocks_[b];
    if (free.count(b)) {
      if (std::isfinite(bl.lower)) problem->SetParameterLowerBound(&bl.value, 0, bl.lower);
      if (std::isfinite(bl.upper)) problem->SetParameterUpperBound(&bl.value, 0, bl.upper);
      if (priors_[b]) {
        problem->AddResidualBlock(priors_[b].get(), nullptr, &bl.value);
        sr.num_residuals += 1;
      }
      sr.free.push_back(bl.name);
      ++sr.num_free;
    } else {
      problem->SetParameterBlockConstant(&bl.value);
    }
  }
  ceres::Solver::Options so;
  so.minimizer_progress_to_stdout = false;
  so.logging_type = ceres::SILENT;
  so.linear_solver_type = LinearSolver(r_.solver.linear_solver);
  so.trust_region_strategy_type =
      r_.solver.trust_region == "dogleg" ? ceres::DOGLEG : ceres::LEVENBERG_MARQUARDT;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = r_.solver.function_tolerance;
  so.gradient_tolerance = r_.solver.gradient_tolerance;
  so.parameter_tolerance = r_.solver.parameter_tolerance;
  so.num_threads = r_.solver.num_threads;
  so.max_solver_time_in_seconds = r_.solver.max_time_s;
  ProgressCallback cb(opt_.progress, name);
  so.callbacks.push_back(&cb);
  const bool watch = slot_.registry && fitting_stage_ >= 0;
  StopCallback stop([&](int iteration, double cost) {
    StartRegistry::Iterate it = CurrentIterate(iteration, cost);
    it.stage_name = name;
    if (!slot_.registry->Record(slot_.index, std::move(it))) return false;
    stopped_ = true;
    return true;
  });
  if (watch) {
    so.update_state_every_iteration = true;
    so.callbacks.push_back(&stop);
  }
  if (opt_.progress)
    std::fprintf(opt_.progress,
                 "idisim calibrate: stage \"%s\": %zu points, %d free, %d residuals\n",
                 name.c_str(), points.size(), sr.num_free, sr.num_residuals);
  ceres::Solver::Summary summary;
  if (sr.num_free > 0) {
    ceres::Solve(so, problem.get(), &summary);
    if (watch && !stopped_)
      slot_.registry->EndStage(slot_.index, fitting_stage_,
                               summary.termination_type == ceres::CONVERGENCE);
    sr.termination = ceres::TerminationTypeToString(summary.termination_type);
    sr.message = summary.message;
    sr.iterations = static_cast<int>(summary.iterations.size()) - 1;
    sr.initial_cost = summary.initial_cost;
    sr.final_cost = summary.final_cost;
    sr.usable = summary.IsSolutionUsable();
  } else {
    double cost = 0;
    problem->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
    sr.termination = "NO_FREE_PARAMETERS";
    sr.initial_cost = sr.final_cost = cost;
    sr.usable = true;
  }
  sr.wall_s = Seconds(t0);
  if (opt_.progress)
    std::fprintf(opt_.progress,
                 "idisim calibrate: stage \"%s\": %s after %d iterations, cost %.6e -> %.6e, "
                 "%.2f s\n",
                 name.c_str(), sr.termination.c_str(), sr.iterations, sr.initial_cost,
                 sr.final_cost, sr.wall_s);
  if (!sr.usable) Warn("stage \"" + name + "\": " + sr.message);
  if (keep) {
    final_problem_ = std::move(problem);
    final_free_.assign(free.begin(), free.end());
    final_free_.erase(std::remove_if(final_free_.begin(), final_free_.end(),
                                     [&](int b) { return !used.count(b); }),
                      final_free_.end());
    result_.final_cost = sr.final_cost;
    result_.num_residuals = sr.num_residuals;
    result_.num_free = sr.num_free;
  }
  return sr;
}

void Calibrator::Covariance() {
  const int n = static_cast<int>(final_free_.size());
  if (n == 0) {
    result_.covariance_message = "no free parameters";
    return;
  }
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;  // drop eigenvalues below min_reciprocal_condition_number·λ_max
  co.min_reciprocal_condition_number = 1e-14;
  co.num_threads = 1;
  co.apply_loss_function = true;
  ceres::Covariance cov(co);
  std::vector<const double*> ptrs;
  for (int b : final_free_) ptrs.push_back(&blocks_[b].value);
  std::vector<double> c(static_cast<size_t>(n) * n);
  if (!cov.Compute(ptrs, final_problem_.get()) || !cov.GetCovarianceMatrix(ptrs, c.data())) {
    result_.covariance_message = "ceres::Covariance failed (rank-deficient Jacobian?)";
    Warn("covariance: " + result_.covariance_message);
    return;
  }
  const int m = result_.num_residuals;
  result_.sigma_scaled = !r_.absolute_sigma;
  result_.residual_variance = m > n ? 2.0 * result_.final_cost / (m - n) : kNaN;
  const double s2 = result_.sigma_scaled ? result_.residual_variance : 1.0;
  std::vector<double> se(n);
  for (int i = 0; i < n; ++i) se[i] = std::sqrt(std::max(0.0, c[i * n + i] * s2));
  result_.correlation.assign(n, std::vector<double>(n, 0.0));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double d = std::sqrt(c[i * n + i] * c[j * n + j]);
      result_.correlation[i][j] = d > 0 ? c[i * n + j] / d : (i == j ? 1.0 : 0.0);
    }
  result_.corr_names.clear();
  for (int i = 0; i < n; ++i) {
    const Block& b = blocks_[final_free_[i]];
    result_.corr_names.push_back(b.name);
    for (auto& p : result_.parameters)
      if (p.name == b.name) p.std_error = se[i] * b.DFileDStored();
  }
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (std::fabs(result_.correlation[i][j]) > 0.95)
        result_.high_correlations.emplace_back(result_.corr_names[i], result_.corr_names[j],
                                               result_.correlation[i][j]);
  result_.covariance_ok = true;
  result_.covariance_message = std::string("dense SVD") +
                               (result_.sigma_scaled ? ", scaled by the residual variance s^2 = " +
                                                           Num(result_.residual_variance)
                                                     : ", absolute sigma (not rescaled)");
}

void Calibrator::Identifiability() {
  const int n = static_cast<int>(final_free_.size());
  if (n == 0) return;
  ceres::Problem::EvaluateOptions eo;
  for (int b : final_free_) eo.parameter_blocks.push_back(&blocks_[b].value);
  ceres::CRSMatrix crs;
  double cost = 0;
  if (!final_problem_->Evaluate(eo, &cost, nullptr, nullptr, &crs)) {
    Warn("identifiability: Jacobian evaluation failed");
    return;
  }
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) j(r, crs.cols[k]) = crs.values[k];
  for (int c = 0; c < n; ++c) {
    const double norm = j.col(c).norm();
    if (norm > 0) j.col(c) /= norm;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(j, Eigen::ComputeThinV);
  const auto& s = svd.singularValues();
  const double smax = s.size() ? s(0) : 0.0;
  result_.singular_values.clear();
  for (int i = 0; i < s.size(); ++i) result_.singular_values.push_back(smax > 0 ? s(i) / smax : 0);
  for (int i = 0; i < s.size(); ++i) {
    const double rel = smax > 0 ? s(i) / smax : 0;
    if (rel >= 1e-3) continue;
    FlatDirection fd;
    fd.relative_singular_value = rel;
    std::vector<std::pair<double, int>> comp;
    for (int c = 0; c < n; ++c) comp.emplace_back(std::fabs(svd.matrixV()(c, i)), c);
    std::sort(comp.rbegin(), comp.rend());
    for (const auto& [mag, c] : comp) {
      if (mag < 0.3 && fd.components.size() >= 2) break;
      fd.components.emplace_back(blocks_[final_free_[c]].name, svd.matrixV()(c, i));
      if (fd.components.size() >= 4) break;
    }
    result_.flat_directions.push_back(fd);
  }
  for (const auto& fd : result_.flat_directions) {
    std::string w =
        "flat direction (relative singular value " + Num(fd.relative_singular_value, "%.2e") + "):";
    for (const auto& [name, v] : fd.components) w += " " + Num(v, "%+.2f") + " " + name;
    Warn(w);
  }
  for (const auto& [a, b, c] : result_.high_correlations)
    Warn("correlation " + Num(c, "%+.3f") + " between " + a + " and " + b);
}

PointMetrics Calibrator::Metrics(const PointRun& pr) const {
  PointMetrics pm;
  const auto& d = *pr.data;
  pm.name = pr.m->name;
  pm.session = pr.m->session;
  pm.predicted = pr.predicted;
  pm.motored = pr.motored;
  pm.num_samples = static_cast<int>(d.sample_phi.size());
  std::vector<double> v(d.inputs.size());
  for (size_t k = 0; k < d.inputs.size(); ++k) v[k] = blocks_[pr.input_blocks[k]].File();
  const Nuisances<double> nu = NuisancesOf(d, v);
  const double peg = nu.peg, peg_pre = nu.peg_pre, tdc = nu.tdc;
  pm.tdc_offset_deg = units::RadToDeg(tdc);
  pm.peg_offset_bar = peg / units::kPaPerBar;
  pm.peg_offset_pre_bar = peg_pre / units::kPaPerBar;
  pm.p_ivc_bar = d.p_ivc_fixed_pa / units::kPaPerBar;
  for (size_t k = 0; k < d.inputs.size(); ++k)
    if (d.inputs[k].role == InputRole::kIvcPressure) pm.p_ivc_bar = v[k];
  std::vector<double> p_model, p_pre_model;
  pm.feasible = pr.functor->Model(v, &p_model, &p_pre_model);
  const size_t n = d.sample_phi.size();
  // The traces at the samples (the TDC offset applied) and with the peg: the measured pressures.
  std::vector<double> trace(n), p_meas(n), trace_pre, p_pre_meas;
  for (size_t i = 0; i < n; ++i) {
    trace[i] = d.main.At(d.sample_phi[i] + tdc);
    p_meas[i] = trace[i] + peg;
  }
  if (pr.use_pre) {
    trace_pre.resize(n);
    p_pre_meas.resize(n);
    for (size_t i = 0; i < n; ++i) {
      trace_pre[i] = d.pre.At(d.sample_phi[i] + tdc);
      p_pre_meas[i] = trace_pre[i] + peg_pre;
    }
  }
  p_model.resize(n, kNaN);
  if (pr.use_pre) p_pre_model.resize(n, kNaN);
  double ss = 0, ss_pre = 0, cost = 0;
  for (size_t i = 0; i < n; ++i) {
    const double e = SampleResidual(p_model[i], trace[i], peg, 1.0);
    ss += e * e;
    cost += 0.5 * std::pow(e * d.w_main[i], 2);
    if (pr.use_pre) {
      const double ep = SampleResidual(p_pre_model[i], trace_pre[i], peg_pre, 1.0);
      ss_pre += ep * ep;
      cost += 0.5 * std::pow(ep * d.w_pre[i], 2);
    }
  }
  pm.cost = cost;
  pm.rms_bar = std::sqrt(ss / n) / units::kPaPerBar;
  pm.rms_pre_bar = pr.use_pre ? std::sqrt(ss_pre / n) / units::kPaPerBar : kNaN;
  // p_max on the samples.
  const size_t im = std::max_element(p_meas.begin(), p_meas.end()) - p_meas.begin();
  const size_t jm = std::max_element(p_model.begin(), p_model.end()) - p_model.begin();
  auto deg = [](double a) { return ToTdcFrameDeg(units::RadToDeg(a)); };
  pm.pmax_measured_bar = p_meas[im] / units::kPaPerBar;
  pm.pmax_model_bar = p_model[jm] / units::kPaPerBar;
  pm.pmax_error_bar = pm.pmax_model_bar - pm.pmax_measured_bar;
  pm.pmax_angle_measured_deg = deg(d.sample_phi[im]);
  pm.pmax_angle_model_deg = deg(d.sample_phi[jm]);
  pm.pmax_angle_error_deg = pm.pmax_angle_model_deg - pm.pmax_angle_measured_deg;
  // CA50 from the apparent heat release of both traces (like for like).
  engine::EngineModel p = PointParams(pr);
  const auto& geo = p.cylinder.geometry;
  std::vector<double> vol(n);
  for (size_t i = 0; i < n; ++i) vol[i] = geometry::MainVolume(geo, d.sample_phi[i]);
  pm.ca50_measured_deg = pm.ca50_model_deg = pm.ca50_error_deg = kNaN;
  // Q_max − Q_min (the minimum before the maximum) of a cumulative apparent release.
  auto release = [](const std::vector<double>& q) {
    if (q.empty()) return kNaN;
    const auto top = std::max_element(q.begin(), q.end());
    return *top - *std::min_element(q.begin(), top + 1);
  };
  double release_ratio = kNaN;
  if (!pr.motored && pm.feasible) {
    const std::vector<double> qa = ApparentHeatRelease(p_meas, vol);
    const std::vector<double> qb = ApparentHeatRelease(p_model, vol);
    const double a = Ca50(d.sample_phi, qa);
    const double b = Ca50(d.sample_phi, qb);
    pm.ca50_measured_deg = std::isfinite(a) ? deg(a) : kNaN;
    pm.ca50_model_deg = std::isfinite(b) ? deg(b) : kNaN;
    pm.ca50_error_deg = pm.ca50_model_deg - pm.ca50_measured_deg;
    release_ratio = release(qa) / release(qb);
  }
  pm.release_ratio = release_ratio;
  // IMEP: full-cycle steady run of the fitted model against the whole measured trace.
  engine::SteadyOptions so;
  so.record_trace = false;
  so.fixed_steps = true;  // the figures of the gates, on the grid the residual was fitted on
  const engine::SteadyResult sr = engine::RunSteady(p, so);
  pm.imep_model_bar = sr.summary.imep_net_pa / units::kPaPerBar;
  pm.combustion_efficiency_evo = sr.summary.combustion_efficiency_evo;
  // The trace's apparent release against the model's on the same samples, times the fraction of
  // the fuel the model burns by EVO: the fuel energy the trace shows per unit of m_f LHV.
  pm.energy_closure = release_ratio * sr.summary.combustion_efficiency_evo;
  if (pr.m->has_exhaust && !pr.motored) {
    pm.exhaust_combustion_efficiency = analysis::ExhaustCombustionEfficiency(
        pr.m->exhaust_co, pr.m->exhaust_co2, pr.m->exhaust_hc, pr.m->exhaust_hc_carbon_atoms,
        p.cylinder.lhv_j_kg, p.config.gas.fuel_h_to_c);
    pm.energy_closure_exhaust = pm.energy_closure / pm.exhaust_combustion_efficiency;
  }
  pm.combustion_warning =
      pr.motored ? "" : engine::CombustionWarning(sr.summary.combustion_efficiency_evo, pr.m->name);
  pm.imep_measured_bar = TraceImep(*pr.m, geo, tdc) / units::kPaPerBar;
  pm.imep_measured_tdc0_bar = TraceImep(*pr.m, geo, 0.0) / units::kPaPerBar;
  pm.imep_error_bar = pm.imep_model_bar - pm.imep_measured_bar;
  pm.imep_error_pct = 100.0 * pm.imep_error_bar / std::fabs(pm.imep_measured_bar);
  pm.imep_gross_model_bar = sr.summary.imep_gross_pa / units::kPaPerBar;
  pm.imep_gross_measured_bar = TraceImepGross(*pr.m, geo, tdc) / units::kPaPerBar;
  pm.imep_gross_error_pct = 100.0 * (pm.imep_gross_model_bar - pm.imep_gross_measured_bar) /
                            std::fabs(pm.imep_gross_measured_bar);
  pm.imep_error_own_tdc_bar = pm.imep_model_bar - pm.imep_measured_tdc0_bar;
  pm.imep_error_own_tdc_pct =
      100.0 * pm.imep_error_own_tdc_bar / std::fabs(pm.imep_measured_tdc0_bar);
  for (size_t i = 0; i < n; ++i) {
    pm.theta_deg.push_back(deg(d.sample_phi[i]));
    pm.p_measured_bar.push_back(p_meas[i] / units::kPaPerBar);
    pm.p_model_bar.push_back(p_model[i] / units::kPaPerBar);
    if (pr.use_pre) {
      pm.p_pre_measured_bar.push_back(p_pre_meas[i] / units::kPaPerBar);
      pm.p_pre_model_bar.push_back(p_pre_model[i] / units::kPaPerBar);
    }
  }
  return pm;
}

/// Point k as run: the exported file's values (a per-point or per-session model parameter takes
/// the value the calibrated file gets), the model's own IVC state from its full-cycle steady run,
/// the TDC offset as fitted (or as predicted for a session without fitted points), and only the
/// pegging refitted, in closed form: the weighted least-squares offset over the samples up to
/// predict.window_end (the compression), Δp = Σ w²(p_model − p_meas) / Σ w². Nothing is left
/// changed.
PointMetrics Calibrator::AsRun(int k) {
  PointRun& pr = points_[k];
  auto& d = *pr.data;
  std::vector<double> saved(blocks_.size());
  for (size_t b = 0; b < blocks_.size(); ++b) saved[b] = blocks_[b].value;
  const engine::CycleState<double> saved_ref = d.setup.ivc_ref, saved_warm = pr.live_warm;
  const double saved_p = d.p_ivc_fixed_pa, saved_t = d.t_ivc_fixed_k;
  const double saved_y_ex = pr.live_warm_y_ex;
  const engine::EngineModel saved_base = pr.live_base;
  std::vector<double> file_value(r_.free.size());
  for (size_t i = 0; i < r_.free.size(); ++i)
    file_value[i] = FreeValueFile(static_cast<int>(i), -2);
  for (auto& bl : blocks_)
    if (!bl.nuisance) bl.value = bl.ToStored(file_value[bl.free_index]);
  RefreshReference(&pr, false);
  for (auto& bl : blocks_) {
    if (!bl.nuisance || !bl.AppliesTo(k)) continue;
    if (bl.kind == Nuisance::kIvcTempK) bl.value = d.t_ivc_fixed_k;
    if (bl.kind == Nuisance::kIvcPressBar) bl.value = d.p_ivc_fixed_pa / units::kPaPerBar;
    if (bl.kind == Nuisance::kPegBar || bl.kind == Nuisance::kPegPreBar) bl.value = 0.0;
  }
  std::vector<double> v(d.inputs.size());
  for (size_t i = 0; i < d.inputs.size(); ++i) v[i] = blocks_[pr.input_blocks[i]].File();
  std::vector<double> p_model, p_pre_model;
  if (pr.functor->Model(v, &p_model, &p_pre_model)) {
    const Nuisances<double> nu = NuisancesOf(d, v);
    const double end = WrapToCycle(r_.predict.window_end_rad, d.setup.grid.front(), 1e-9);
    double num = 0, den = 0, num_pre = 0, den_pre = 0;
    for (size_t i = 0; i < d.sample_phi.size() && i < p_model.size(); ++i) {
      if (d.sample_phi[i] > end + 1e-9) continue;
      const double w2 = d.w_main[i] * d.w_main[i];
      num += w2 * (p_model[i] - d.main.At(d.sample_phi[i] + nu.tdc));
      den += w2;
      if (pr.use_pre && i < p_pre_model.size()) {
        const double wp2 = d.w_pre[i] * d.w_pre[i];
        num_pre += wp2 * (p_pre_model[i] - d.pre.At(d.sample_phi[i] + nu.tdc));
        den_pre += wp2;
      }
    }
    const double peg = den > 0 ? num / den : 0.0;
    const double peg_pre = den_pre > 0 ? num_pre / den_pre : peg;
    for (size_t i = 0; i < d.inputs.size(); ++i) {
      Block& bl = blocks_[pr.input_blocks[i]];
      if (d.inputs[i].role == InputRole::kPeg) bl.value = peg / units::kPaPerBar;
      if (d.inputs[i].role == InputRole::kPegPre) bl.value = peg_pre / units::kPaPerBar;
    }
  }
  PointMetrics pm = Metrics(pr);
  pm.as_run = true;
  for (size_t b = 0; b < blocks_.size(); ++b) blocks_[b].value = saved[b];
  d.setup.ivc_ref = saved_ref;
  d.p_ivc_fixed_pa = saved_p;
  d.t_ivc_fixed_k = saved_t;
  pr.live_base = saved_base;
  pr.live_warm = saved_warm;
  pr.live_warm_y_ex = saved_y_ex;
  d.ClearLive();
  return pm;
}

void Calibrator::Prepare() {
  num_fields_ = NumFields(model_);
  Validate();
  for (auto& pr : points_) {
    pr.data = std::make_unique<PointResidualData>();
    SetUpPoint(&pr);
  }
  for (auto& pr : points_) RefreshReference(&pr, true);
  BuildBlocks();
  for (auto& pr : points_) BuildResidual(&pr);
}

PointJacobian Calibrator::Jacobian(const std::string& point, int repetitions) {
  Prepare();
  const PointRun* pr = nullptr;
  for (const auto& p : points_)
    if (p.m->name == point) pr = &p;
  if (!pr) RecipeError("/points", "no operating point \"" + point + "\" in the calibration");
  PointJacobian out;
  const int n = static_cast<int>(pr->input_blocks.size());
  const int m = pr->cost->num_residuals();
  out.rows = m;
  out.cols = n;
  std::vector<const double*> params;
  for (int b : pr->input_blocks) {
    params.push_back(&blocks_[b].value);
    out.names.push_back(blocks_[b].name);
  }
  std::vector<std::vector<double>> cols(n, std::vector<double>(m));
  std::vector<double*> jac(n);
  for (int k = 0; k < n; ++k) jac[k] = cols[k].data();
  out.residuals.resize(m);
  const auto t0 = Clock::now();
  for (int rep = 0; rep < std::max(1, repetitions); ++rep)
    out.ok = pr->cost->Evaluate(params.data(), out.residuals.data(), jac.data());
  out.seconds_per_evaluation = Seconds(t0) / std::max(1, repetitions);
  const auto t1 = Clock::now();
  for (int rep = 0; rep < std::max(1, repetitions); ++rep)
    pr->cost->Evaluate(params.data(), out.residuals.data(), nullptr);
  out.seconds_per_residual = Seconds(t1) / std::max(1, repetitions);
  out.jacobian.resize(static_cast<size_t>(m) * n);
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < n; ++k) out.jacobian[static_cast<size_t>(i) * n + k] = cols[k][i];
  return out;
}

CalibrationResult Calibrator::Run() {
  const auto t_start = Clock::now();
  Prepare();
  switch (r_.loss) {
    case LossType::kHuber:
      loss_ = std::make_unique<ceres::HuberLoss>(r_.loss_scale);
      break;
    case LossType::kCauchy:
      loss_ = std::make_unique<ceres::CauchyLoss>(r_.loss_scale);
      break;
    case LossType::kSoftL1:
      loss_ = std::make_unique<ceres::SoftLOneLoss>(r_.loss_scale);
      break;
    default:
      break;
  }
  // Stages (validated before the first solve).
  struct Plan {
    std::string name;
    std::vector<int> points;
    std::set<int> free;
    int max_iterations;
    std::optional<double> window_end_rad;
  };
  std::vector<Plan> plans;
  std::vector<StageSpec> stages = r_.stages;
  if (r_.validate_only)
    stages.clear();  // nothing is fitted
  else if (stages.empty()) {
    StageSpec s;
    s.name = "joint";
    stages.push_back(s);
  }
  for (const auto& st : stages) {
    Plan pl;
    pl.name = st.name;
    pl.points = SelectPoints(st.points);
    if (pl.points.empty())
      RecipeError(st.json_pointer.empty() ? "/stages" : st.json_pointer + "/points",
                  "selects no operating point of the fit");
    std::set<int> in_points(pl.points.begin(), pl.points.end());
    for (size_t b = 0; b < blocks_.size(); ++b) {
      const Block& bl = blocks_[b];
      if (bl.predicted || bl.from_calibration) continue;
      bool in_stage = bl.members.empty();
      for (int k : bl.members) in_stage = in_stage || in_points.count(k) > 0;
      if (!in_stage) continue;
      const bool named = std::find(st.free.begin(), st.free.end(), bl.quantity) != st.free.end();
      if (st.all_free || named) pl.free.insert(static_cast<int>(b));
    }
    if (pl.free.empty())
      RecipeError(st.json_pointer.empty() ? "/free" : st.json_pointer + "/free",
                  "no free parameter for the selected points");
    pl.max_iterations = st.max_iterations ? *st.max_iterations : r_.solver.max_iterations;
    pl.window_end_rad = st.window_end_rad;
    if (pl.window_end_rad) {
      // The end must leave samples of the recipe's window at every point of the stage (an end
      // before IVC would wrap a cycle on and cut nothing; one before the window's start, all).
      for (int k : pl.points) {
        const auto& d = *points_[k].data;
        const double end = WrapToCycle(*pl.window_end_rad, d.setup.grid.front(), 1e-9);
        const auto kept = std::count_if(d.sample_phi.begin(), d.sample_phi.end(),
                                        [&](double phi) { return phi <= end + 1e-9; });
        if (kept < 10 || kept == static_cast<long>(d.sample_phi.size()))
          RecipeError(st.json_pointer + "/window_end_deg",
                      "= " + Num(units::RadToDeg(*pl.window_end_rad)) + " deg keeps " +
                          std::to_string(kept) + " of the " + std::to_string(d.sample_phi.size()) +
                          " samples of operating point \"" + points_[k].m->name +
                          "\": it must lie inside the recipe's window (after its start and IVC, "
                          "before its end), leaving at least 10 samples");
      }
    }
    plans.push_back(std::move(pl));
  }

  if (opt_.progress)
    std::fprintf(opt_.progress,
                 "idisim calibrate: %zu operating points (%zu held out), %zu parameters "
                 "(%zu model), derivatives %s\n",
                 points_.size(), r_.predict.points.size(), blocks_.size(), r_.free.size(),
                 r_.derivatives == Derivatives::kNumeric ? "numeric (central)"
                 : r_.derivatives == Derivatives::kAutomaticDynamic
                     ? "automatic (dynamic, stride 8)"
                     : "automatic (fixed-size jets)");
  const int updates = r_.validate_only ? 0 : r_.solver.reference_updates;
  // A stage's window end holds while it solves, and for the last stage also through the
  // covariance (which is that stage's problem).
  std::optional<WindowEnd> window;
  for (size_t s = 0; s < plans.size(); ++s) {
    if (s > 0)
      for (int k : plans[s].points) RefreshReference(&points_[k], false);
    const bool last = s + 1 == plans.size();
    window.reset();
    if (plans[s].window_end_rad)
      window.emplace(&points_, plans[s].points, *plans[s].window_end_rad);
    fitting_stage_ = static_cast<int>(s);
    result_.stages.push_back(Solve(plans[s].name, plans[s].points, plans[s].free,
                                   plans[s].max_iterations, last && updates == 0));
    if (stopped_) return Stopped();
  }
  // Reference updates: the fixed part of the IVC state (chamber ratios, residual products) from a
  // steady run with the fitted values, then the last stage again from where it stopped.
  for (int u = 1; u <= updates; ++u) {
    const Plan& pl = plans.back();
    for (int k : pl.points) RefreshReference(&points_[k], false);
    window.reset();
    if (pl.window_end_rad) window.emplace(&points_, pl.points, *pl.window_end_rad);
    fitting_stage_ = static_cast<int>(plans.size()) + u - 1;
    result_.stages.push_back(Solve(pl.name + " (reference update " + std::to_string(u) + ")",
                                   pl.points, pl.free, pl.max_iterations, u == updates));
    if (stopped_) return Stopped();
  }
  fitting_stage_ = -1;
  FinishFitting();

  ParameterTable();
  if (!r_.validate_only) {
    Covariance();
    Identifiability();
  }
  window.reset();
  PredictHeldOut();

  // Fitted model and figures of merit.
  result_.fitted = model_;
  for (size_t i = 0; i < r_.free.size(); ++i)
    for (const auto& ptr : r_.free[i].pointers)
      SetField(&result_.fitted, ptr, FreeValueFile(static_cast<int>(i), -2));
  for (const auto& pr : points_) {
    result_.points.push_back(Metrics(pr));
    if (!result_.points.back().combustion_warning.empty())
      Warn(result_.points.back().combustion_warning);
  }
  for (size_t k = 0; k < points_.size(); ++k) {
    result_.as_run.push_back(AsRun(static_cast<int>(k)));
    PointMetrics& fit = result_.points[k];
    fit.p_ivc_model_bar = result_.as_run.back().p_ivc_bar;
    fit.p_ivc_departure_pct = 100.0 * (fit.p_ivc_bar - fit.p_ivc_model_bar) / fit.p_ivc_model_bar;
    result_.as_run.back().p_ivc_model_bar = fit.p_ivc_model_bar;
    result_.as_run.back().p_ivc_departure_pct = 0.0;
  }
  if (!r_.validate_only) Gates();
  result_.wall_s = Seconds(t_start);
  return result_;
}

void Calibrator::ParameterTable() {
  for (size_t b = 0; b < blocks_.size(); ++b) {
    const Block& bl = blocks_[b];
    ParameterResult p;
    p.name = bl.name;
    p.quantity = bl.quantity;
    p.point = bl.point;
    p.scope = bl.scope;
    p.session = bl.session;
    for (size_t k = 0; k < points_.size(); ++k)
      if (bl.AppliesTo(static_cast<int>(k))) p.points.push_back(points_[k].m->name);
    p.nuisance = bl.nuisance;
    if (!bl.nuisance) p.pointers = r_.free[bl.free_index].pointers;
    p.initial = bl.initial_file;
    p.value = bl.File();
    p.lower = bl.scale == Scale::kLog ? std::exp(bl.lower) : bl.lower;
    p.upper = bl.scale == Scale::kLog ? std::exp(bl.upper) : bl.upper;
    p.free_in_final_stage =
        std::find(final_free_.begin(), final_free_.end(), static_cast<int>(b)) != final_free_.end();
    p.predicted_point = bl.predicted;
    p.from_calibration = bl.from_calibration;
    const double tol = 1e-6 * std::max(1.0, std::fabs(bl.upper - bl.lower));
    p.at_bound = !bl.predicted && !bl.from_calibration &&
                 ((std::isfinite(bl.lower) && bl.value - bl.lower <= tol) ||
                  (std::isfinite(bl.upper) && bl.upper - bl.value <= tol));
    if (p.at_bound) {
      p.flags.push_back("at_bound");
      result_.at_bound.push_back(p.name);
      Warn(p.name + " = " + Num(p.value) + " is at a bound [" + Num(p.lower) + ", " + Num(p.upper) +
           "]");
    }
    if (bl.prior.enabled && !bl.predicted && !bl.from_calibration) {
      p.prior_z = (p.value - bl.prior_mean) / bl.prior.sigma;
      if (std::fabs(*p.prior_z) > 3) {
        p.flags.push_back("prior_3_sigma");
        Warn(p.name + " = " + Num(p.value) + " is " + Num(*p.prior_z, "%+.1f") +
             " sigma from its prior " + Num(bl.prior_mean) + " +- " + Num(bl.prior.sigma));
      }
    }
    result_.parameters.push_back(p);
  }
}

/// Held-out points, session by session: nothing of the engine is refitted, nor a session that has
/// fitted points. Only the nuisances of Recipe::predict.free that belong to the held-out points
/// alone (their own pegging; the TDC of a session with no fitted point) are refitted, on the
/// samples up to predict.window_end (the compression). Everything else takes its fitted value, or
/// its default (IVC state: the model's own steady run).
void Calibrator::PredictHeldOut() {
  const auto refit = [&](Nuisance kind) {
    return std::find(r_.predict.free.begin(), r_.predict.free.end(), kind) != r_.predict.free.end();
  };
  for (const auto& session : Groups(Scope::kSession)) {
    std::vector<int> group;
    for (int k : session)
      if (points_[k].predicted) group.push_back(k);
    if (group.empty()) continue;
    // Model parameters of the held-out points alone take the mean over the fitted points.
    for (auto& bl : blocks_)
      if (!bl.nuisance && bl.predicted && bl.AppliesTo(group.front()))
        bl.value = bl.ToStored(FreeValueFile(bl.free_index, -2));
    for (int k : group) RefreshReference(&points_[k], false);
    std::set<int> free;
    for (size_t b = 0; b < blocks_.size(); ++b) {
      Block& bl = blocks_[b];
      if (!bl.nuisance || !bl.predicted) continue;
      bool here = false;
      for (int k : group) here = here || bl.AppliesTo(k);
      if (!here) continue;
      if (refit(bl.kind)) {
        free.insert(static_cast<int>(b));
        continue;
      }
      // Not refitted: the IVC state of the model's own steady run, offsets at their start value.
      const PointRun& first = points_[bl.members.empty() ? group.front() : bl.members.front()];
      double v = bl.initial_file;
      if (bl.kind == Nuisance::kIvcTempK) v = first.data->t_ivc_fixed_k;
      if (bl.kind == Nuisance::kIvcPressBar) v = first.data->p_ivc_fixed_pa / units::kPaPerBar;
      bl.value = std::clamp(v, bl.lower, bl.upper);
    }
    std::string label = "predict";
    for (int k : group) label += " " + points_[k].m->name;
    {
      // The refit sees only the samples up to the end of its window.
      const WindowEnd window(&points_, group, r_.predict.window_end_rad);
      result_.stages.push_back(Solve(label, group, free, r_.solver.max_iterations, false));
    }
    for (auto& p : result_.parameters)
      for (const Block& bl : blocks_)
        if (p.name == bl.name && bl.predicted) p.value = bl.File();
  }
}

/// The verdict (Recipe::gates) on the fitted points and parameters.
void Calibrator::Gates() {
  const GateSpec& g = r_.gates;
  auto fail = [&](const std::string& why) {
    result_.failures.push_back(why);
    Warn("FAILED: " + why);
  };
  for (const auto& s : result_.stages) {
    if (!s.usable) {
      fail("stage \"" + s.name + "\" failed: " + s.message);
    } else if (s.termination == "NO_CONVERGENCE") {
      const std::string why = "stage \"" + s.name + "\" stopped without convergence after " +
                              std::to_string(s.iterations) + " iterations (" + s.message +
                              "): raise solver/max_iterations or loosen the tolerances";
      if (g.require_convergence)
        fail(why + " (gates/require_convergence)");
      else
        Warn(why + " (gates/require_convergence is off)");
    }
  }
  for (const ParameterResult& p : result_.parameters) {
    if (p.nuisance || !p.std_error || !(p.value != 0)) continue;
    const double rel = *p.std_error / std::fabs(p.value);
    if (g.max_relative_sigma > 0 && rel > g.max_relative_sigma)
      Warn("sigma of " + p.name + " is +-" + Num(*p.std_error, "%.3g") + ", " +
           Num(100 * rel, "%.0f") + " % of its value " + Num(p.value, "%.6g") +
           ": these traces do not determine it (gates/max_relative_sigma " +
           Num(g.max_relative_sigma) + ")");
    else if (*p.std_error > 0 && rel < 1e-6)
      Warn("sigma of " + p.name + " is +-" + Num(*p.std_error, "%.3g") + ", below 1e-6 of its " +
           "value: not a meaningful uncertainty (held by a tight prior or bound, or a near-" +
           "singular covariance)");
  }
  for (const PointMetrics& pm : result_.points) {
    if (pm.predicted || pm.motored) continue;
    const double eta = pm.combustion_efficiency_evo;
    if (g.ignition && (!std::isfinite(eta) || eta < engine::kIgnitionEfficiencyEvo))
      fail("fitted point \"" + pm.name + "\" does not ignite (combustion efficiency at EVO " +
           Num(eta, "%.3f") + ")");
    else if (g.min_combustion_efficiency > 0 && eta < g.min_combustion_efficiency)
      fail("fitted point \"" + pm.name + "\": combustion efficiency at EVO " + Num(eta, "%.3f") +
           " < " + Num(g.min_combustion_efficiency) + " (gates/min_combustion_efficiency)");
  }
  for (const PointMetrics& pm : result_.as_run)
    if (!pm.predicted && g.max_rms_bar > 0 && !(pm.rms_bar <= g.max_rms_bar))
      fail("fitted point \"" + pm.name + "\" as run: RMS " + Num(pm.rms_bar, "%.3f") + " bar > " +
           Num(g.max_rms_bar) + " bar (gates/max_rms_bar)");
  for (const PointMetrics& pm : result_.as_run) {
    if (pm.predicted || pm.motored || !(g.max_energy_closure_error > 0)) continue;
    // Against the measured combustion efficiency where the set has an exhaust analysis.
    if (std::isfinite(pm.energy_closure_exhaust)) {
      if (!(std::fabs(pm.energy_closure_exhaust - 1.0) <= g.max_energy_closure_error))
        fail("fitted point \"" + pm.name + "\": the trace shows " +
             Num(pm.energy_closure_exhaust, "%.3f") +
             " times m_f LHV at the exhaust analysis' combustion efficiency " +
             Num(pm.exhaust_combustion_efficiency, "%.4f") + ", more than " +
             Num(g.max_energy_closure_error) +
             " from 1 (gates/max_energy_closure_error): check the fuel reading");
    } else if (!(std::fabs(pm.release_ratio - 1.0) <= g.max_energy_closure_error)) {
      fail("fitted point \"" + pm.name + "\": the trace releases " + Num(pm.release_ratio, "%.3f") +
           " times the heat the model releases from the fuel " + "the set gives, more than " +
           Num(g.max_energy_closure_error) +
           " from 1 (gates/max_energy_closure_error): check the fuel reading");
    }
  }
  const bool ivc_free = r_.nuisance[static_cast<int>(Nuisance::kIvcPressBar)].enabled;
  for (const PointMetrics& pm : result_.points)
    if (ivc_free && !pm.predicted && g.max_ivc_pressure_departure_pct > 0 &&
        !(std::fabs(pm.p_ivc_departure_pct) <= g.max_ivc_pressure_departure_pct))
      fail("fitted point \"" + pm.name + "\": the fitted IVC pressure " +
           Num(pm.p_ivc_bar, "%.3f") + " bar departs " + Num(pm.p_ivc_departure_pct, "%+.1f") +
           " % from the model's own " + Num(pm.p_ivc_model_bar, "%.3f") +
           " bar (gates/max_ivc_pressure_departure_pct " + Num(g.max_ivc_pressure_departure_pct) +
           "): the model's gas exchange does not trap the charge the trace shows");
  for (const ParameterResult& p : result_.parameters) {
    if (g.parameter_at_bound && p.at_bound)
      fail(p.name + " = " + Num(p.value) + " is at a bound [" + Num(p.lower) + ", " + Num(p.upper) +
           "] (gates/parameter_at_bound)");
    if (g.max_prior_sigma > 0 && p.prior_z && std::fabs(*p.prior_z) > g.max_prior_sigma)
      fail(p.name + " is " + Num(*p.prior_z, "%+.1f") +
           " sigma from its prior (gates/max_prior_sigma " + Num(g.max_prior_sigma) + ")");
    const bool cr = std::find(p.pointers.begin(), p.pointers.end(),
                              "/geometry/compression_ratio") != p.pointers.end();
    if (cr && g.max_compression_ratio_change > 0) {
      // The engine fact it is held to: the maker's value where the recipe gives it as the prior's
      // mean, else the model file's (geometric) value.
      const FreeSpec* spec = nullptr;
      for (const auto& f : r_.free)
        if (f.name == p.quantity) spec = &f;
      const bool maker = spec && spec->prior.enabled && spec->prior.mean;
      const double base =
          maker ? *spec->prior.mean : GetField(model_, "/geometry/compression_ratio");
      if (std::fabs(p.value - base) > g.max_compression_ratio_change)
        fail("compression ratio " + Num(p.value, "%.2f") + " is more than " +
             Num(g.max_compression_ratio_change) + " from " +
             (maker ? "the prior's (maker's) " : "the model's geometric ") + Num(base, "%.2f") +
             " (gates/max_compression_ratio_change)");
    }
  }
  result_.status = result_.failures.empty() ? "ok" : "failed";
}

}  // namespace

PointJacobian EvaluatePointJacobian(const Recipe& recipe, const engine::EngineModel& model,
                                    const engine::MeasurementSet& set, const std::string& point,
                                    int repetitions) {
  CalibrationOptions o;
  o.progress = nullptr;
  Calibrator c(recipe, model, set, o);
  return c.Jacobian(point, repetitions);
}

namespace {

/// The recipes of the starts of a multi-start search: start 0 is `r` itself; start s ≥ 1 puts the
/// free parameters at point s − 1 of the design over their bounds (log-scale ones uniform in ln v).
std::vector<Recipe> StartRecipes(const Recipe& r) {
  const int n = std::max(1, r.multistart.starts);
  std::vector<Recipe> out(1, r);
  const int d = static_cast<int>(r.free.size());
  if (n == 1 || d == 0) return out;
  std::vector<std::vector<double>> u;
  try {
    u = study::StartDesign(n, d, r.multistart.design, r.multistart.seed);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(r.label + ": /multistart/design: " + e.what());
  }
  for (int s = 1; s < n; ++s) {
    Recipe rs = r;
    for (int i = 0; i < d; ++i) {
      FreeSpec& f = rs.free[i];
      if (!std::isfinite(f.lower) || !std::isfinite(f.upper)) continue;  // keeps its initial
      f.initial = study::FromUnit(u[s - 1][i], f.lower, f.upper, f.scale == Scale::kLog);
    }
    out.push_back(std::move(rs));
  }
  return out;
}

/// Runs every recipe (silently) on `threads` threads, each in its slot of a multi-start search;
/// results in the order of `recipes`. The first exception (in that order) is rethrown after all
/// have stopped.
std::vector<CalibrationResult> RunAll(const std::vector<Recipe>& recipes,
                                      const std::vector<StartSlot>& slots,
                                      const engine::EngineModel& model,
                                      const engine::MeasurementSet& set, int threads,
                                      std::FILE* progress, const std::vector<std::string>& labels) {
  const int n = static_cast<int>(recipes.size());
  std::vector<CalibrationResult> out(n);
  std::vector<std::exception_ptr> errors(n);
  std::atomic<int> next{0};
  std::atomic<int> done{0};
  std::mutex print;
  const auto t0 = Clock::now();
  auto work = [&]() {
    for (int i = next++; i < n; i = next++) {
      try {
        CalibrationOptions o;
        o.progress = nullptr;
        Calibrator c(recipes[i], model, set, o, slots[i]);
        out[i] = c.Run();
      } catch (...) {
        if (slots[i].registry) slots[i].registry->Finish(slots[i].index, false);
        errors[i] = std::current_exception();
        next = n;  // an input error is the same for every run: stop handing out work
      }
      const int k = ++done;
      if (progress && !errors[i]) {
        std::lock_guard<std::mutex> lock(print);
        // Each stage's termination (CONVERGENCE, NO_CONVERGENCE, ...) and iterations.
        std::string stages;
        for (const auto& st : out[i].stages)
          stages +=
              (stages.empty() ? "" : ", ") + st.termination + " " + std::to_string(st.iterations);
        std::fprintf(progress,
                     "idisim calibrate: %d/%d done (%s): cost %.6e, %s, stages %s, %.1f s "
                     "elapsed\n",
                     k, n, labels[i].c_str(), out[i].final_cost, out[i].status.c_str(),
                     stages.c_str(), Seconds(t0));
        std::fflush(progress);
      }
    }
  };
  const int nt = std::clamp(threads, 1, std::max(1, n));
  std::vector<std::thread> pool;
  for (int t = 1; t < nt; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  // (An exception a start meets after its decided stop point, running on while the start it
  // joins was undecided, fails the run here where one thread would not have met it; the
  // exceptions raised today are input errors, before the first stage.)
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

/// Fitted values of the free parameters (file units, order of Recipe::free).
std::vector<double> FreeValues(const CalibrationResult& r, const Recipe& recipe) {
  std::vector<double> v;
  for (const FreeSpec& f : recipe.free) {
    double x = std::numeric_limits<double>::quiet_NaN();
    for (const auto& p : r.parameters)
      if (!p.nuisance && p.quantity == f.name && (p.scope == Scope::kEngine || std::isnan(x)))
        x = p.value;
    v.push_back(x);
  }
  return v;
}

bool AllUsable(const CalibrationResult& r) {
  for (const auto& s : r.stages)
    if (!s.usable) return false;
  return true;
}

/// The best of the starts (lowest final cost of a run whose stages are all usable; ties to the
/// lower index; a start that stopped early is none), with every start's record and the warning
/// about distinct minima. `registry`: the search's early stops (null: none).
CalibrationResult PickBest(std::vector<CalibrationResult> runs, const std::vector<Recipe>& recipes,
                           const StartRegistry* registry, std::FILE* progress) {
  auto stopped = [&](int i) { return registry && registry->Of(i).stopped; };
  int best = 0;  // start 0 never stops
  for (int i = 1; i < static_cast<int>(runs.size()); ++i) {
    if (stopped(i) || runs[i].status == "stopped") continue;
    const bool ui = AllUsable(runs[i]), ub = AllUsable(runs[best]);
    if ((ui && !ub) || (ui == ub && runs[i].final_cost < runs[best].final_cost)) best = i;
  }
  CalibrationResult out = std::move(runs[best]);
  if (runs.size() == 1) return out;
  out.best_start = best;
  const std::vector<double> vb = FreeValues(out, recipes[best]);
  // The noise of the data: the mean residual RMS of the best fit over its fitted points.
  double noise = 0;
  int nf = 0;
  for (const auto& p : out.points)
    if (!p.predicted) {
      noise += p.rms_bar;
      ++nf;
    }
  noise = nf ? noise / nf : 0;
  int distinct_close = 0, stopped_count = 0;
  for (int i = 0; i < static_cast<int>(runs.size()); ++i) {
    const CalibrationResult& ri = i == best ? out : runs[i];
    StartResult sr;
    sr.index = i;
    for (const FreeSpec& f : recipes[i].free) {
      double x = std::numeric_limits<double>::quiet_NaN();
      for (const auto& p : ri.parameters)
        if (!p.nuisance && p.quantity == f.name) x = p.initial;
      sr.initial.push_back(x);
    }
    sr.values = FreeValues(ri, recipes[i]);
    sr.final_cost = ri.final_cost;
    sr.usable = AllUsable(ri);
    sr.status = !sr.usable ? "unusable" : ri.status;
    if (stopped(i)) {
      const StartRegistry::Decision& d = registry->Of(i);
      sr.values = d.at.file;
      sr.final_cost = d.at.cost;
      sr.usable = false;
      sr.status = "stopped";
      sr.stopped = StartResult::Stop{d.joins, d.at.stage_name, d.at.iteration};
      ++stopped_count;
    }
    if (i != best && sr.usable) {
      for (size_t k = 0; k < vb.size(); ++k) {
        double se = 0;
        for (const auto& p : out.parameters)
          if (!p.nuisance && p.quantity == recipes[best].free[k].name && p.std_error)
            se = *p.std_error;
        const double tol = std::max(3 * se, 1e-6 * std::max(1.0, std::fabs(vb[k])));
        sr.distinct = sr.distinct || std::fabs(sr.values[k] - vb[k]) > tol;
      }
      double ss = 0;
      int n = 0;
      for (size_t q = 0; q < out.points.size() && q < ri.points.size(); ++q) {
        if (out.points[q].predicted) continue;
        const auto& a = out.points[q].p_model_bar;
        const auto& b = ri.points[q].p_model_bar;
        for (size_t j = 0; j < a.size() && j < b.size(); ++j)
          if (std::isfinite(a[j]) && std::isfinite(b[j])) {
            ss += (a[j] - b[j]) * (a[j] - b[j]);
            ++n;
          }
      }
      sr.prediction_rms_bar = n ? std::sqrt(ss / n) : 0;
      if (sr.distinct && sr.final_cost <= 1.1 * out.final_cost && sr.prediction_rms_bar > noise)
        ++distinct_close;
    }
    out.starts.push_back(sr);
  }
  if (distinct_close > 0) {
    const std::string w =
        std::to_string(distinct_close) +
        " other start(s) reach a distinct minimum within 10 % of the best cost whose pressure "
        "traces differ from the best's by more than the data's noise (mean residual RMS " +
        Num(noise, "%.3f") + " bar): the constants are not unique on these data";
    out.warnings.push_back(w);
  }
  if (progress) {
    std::fprintf(progress,
                 "idisim calibrate: best of %zu starts: start %d, cost %.6e (%d stopped early, "
                 "heading for an earlier start's minimum)\n",
                 runs.size(), best, out.final_cost, stopped_count);
    for (const auto& w : out.warnings)
      std::fprintf(progress, "idisim calibrate: warning: %s\n", w.c_str());
  }
  return out;
}

/// The recipe of fold `f` of `k`: its points held out as well, stages that would be left without
/// points dropped.
Recipe FoldRecipe(const Recipe& r, const std::vector<std::string>& held_out) {
  Recipe rf = r;
  rf.cross_validate_folds = 0;
  rf.plots = false;
  for (const auto& p : held_out) rf.predict.points.push_back(p);
  std::vector<StageSpec> stages;
  for (StageSpec st : rf.stages) {
    if (st.points.kind == PointSelector::kNames) {
      auto& nm = st.points.names;
      nm.erase(std::remove_if(nm.begin(), nm.end(),
                              [&](const std::string& x) {
                                return std::find(held_out.begin(), held_out.end(), x) !=
                                       held_out.end();
                              }),
               nm.end());
      if (nm.empty()) continue;
    }
    stages.push_back(std::move(st));
  }
  rf.stages = stages;
  return rf;
}

}  // namespace

CalibrationResult Calibrate(const Recipe& recipe, const engine::EngineModel& model,
                            const engine::MeasurementSet& set, const CalibrationOptions& options) {
  const auto t0 = Clock::now();
  const bool multi = recipe.multistart.starts > 1 && !recipe.validate_only;
  const int folds = recipe.validate_only ? 0 : recipe.cross_validate_folds;
  if (!multi && folds == 0) {
    Calibrator c(recipe, model, set, options);
    return c.Run();
  }
  // The fired points of the fit, in recipe order, for the folds (motored points always train).
  std::vector<std::vector<std::string>> fold_points(folds);
  if (folds > 0) {
    std::vector<std::string> used = recipe.points;
    if (used.empty())
      for (const auto& p : set.points) used.push_back(p.name);
    std::vector<std::string> fired;
    for (const auto& name : used) {
      if (std::find(recipe.predict.points.begin(), recipe.predict.points.end(), name) !=
          recipe.predict.points.end())
        continue;
      for (const auto& p : set.points)
        if (p.name == name && p.fuel_kg > 0) fired.push_back(name);
    }
    if (static_cast<int>(fired.size()) < folds)
      throw ConfigError(recipe.label + ": /cross_validate/folds: " + std::to_string(folds) +
                        " folds need at least as many fired fitted points (there are " +
                        std::to_string(fired.size()) + ")");
    for (size_t i = 0; i < fired.size(); ++i) fold_points[i % folds].push_back(fired[i]);
  }
  // Every run (start × fold) in one pool; the starts of each search share a registry for the
  // early stop.
  std::vector<Recipe> jobs;
  std::vector<std::string> labels;
  std::vector<StartSlot> slots;
  std::vector<std::pair<size_t, size_t>> chunks;  // [begin, end) of each fold's starts
  std::vector<std::unique_ptr<StartRegistry>> registries;
  auto add = [&](const Recipe& base, const std::string& what) {
    const auto rs = StartRecipes(base);
    chunks.emplace_back(jobs.size(), jobs.size() + rs.size());
    registries.push_back(rs.size() > 1 && recipe.multistart.stop_early
                             ? std::make_unique<StartRegistry>(static_cast<int>(rs.size()),
                                                               recipe.multistart.stop_tolerance)
                             : nullptr);
    for (size_t s = 0; s < rs.size(); ++s) {
      jobs.push_back(rs[s]);
      labels.push_back(what + (rs.size() > 1 ? " start " + std::to_string(s) : ""));
      slots.push_back({registries.back().get(), static_cast<int>(s)});
    }
  };
  add(recipe, "fit");
  for (int f = 0; f < folds; ++f)
    add(FoldRecipe(recipe, fold_points[f]), "fold " + std::to_string(f + 1));
  const int threads = recipe.multistart.threads > 0
                          ? recipe.multistart.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (options.progress)
    std::fprintf(options.progress, "idisim calibrate: %zu runs (%d start(s)%s) on %d thread(s)\n",
                 jobs.size(), std::max(1, recipe.multistart.starts),
                 folds ? (", " + std::to_string(folds) + "-fold cross-validation").c_str() : "",
                 std::min<int>(threads, static_cast<int>(jobs.size())));
  std::vector<CalibrationResult> all =
      RunAll(jobs, slots, model, set, threads, options.progress, labels);
  auto chunk = [&](size_t c) {
    std::vector<CalibrationResult> rs;
    std::vector<Recipe> rc;
    for (size_t i = chunks[c].first; i < chunks[c].second; ++i) {
      rs.push_back(std::move(all[i]));
      rc.push_back(jobs[i]);
    }
    return std::make_pair(std::move(rs), std::move(rc));
  };
  auto [main_runs, main_recipes] = chunk(0);
  CalibrationResult out =
      PickBest(std::move(main_runs), main_recipes, registries[0].get(), options.progress);
  for (int f = 0; f < folds; ++f) {
    auto [runs, recipes] = chunk(f + 1);
    CalibrationResult rf = PickBest(std::move(runs), recipes, registries[f + 1].get(), nullptr);
    FoldResult fr;
    fr.fold = f + 1;
    fr.held_out = fold_points[f];
    fr.final_cost = rf.final_cost;
    fr.status = AllUsable(rf) ? rf.status : "unusable";
    // The held-out points as run (the prediction a user of the fold's file would get).
    for (const auto& p : rf.as_run.empty() ? rf.points : rf.as_run)
      if (std::find(fr.held_out.begin(), fr.held_out.end(), p.name) != fr.held_out.end())
        fr.points.push_back(p);
    out.folds.push_back(std::move(fr));
  }
  out.wall_s = Seconds(t0);
  return out;
}

std::vector<double> ApparentHeatRelease(const std::vector<double>& p, const std::vector<double>& v,
                                        double gamma) {
  std::vector<double> q(p.size(), 0.0);
  for (size_t i = 1; i < p.size(); ++i) {
    const double pm = 0.5 * (p[i] + p[i - 1]), vm = 0.5 * (v[i] + v[i - 1]);
    q[i] = q[i - 1] + gamma / (gamma - 1.0) * pm * (v[i] - v[i - 1]) +
           1.0 / (gamma - 1.0) * vm * (p[i] - p[i - 1]);
  }
  return q;
}

double Ca50(const std::vector<double>& phi, const std::vector<double>& q) {
  if (q.size() < 3) return kNaN;
  const size_t imax = std::max_element(q.begin(), q.end()) - q.begin();
  const size_t imin = std::min_element(q.begin(), q.begin() + imax + 1) - q.begin();
  const double lo = q[imin], hi = q[imax];
  if (!(hi > lo)) return kNaN;
  const double half = lo + 0.5 * (hi - lo);
  for (size_t i = imin + 1; i <= imax; ++i)
    if (q[i] >= half) {
      const double a = (half - q[i - 1]) / (q[i] - q[i - 1]);
      return phi[i - 1] + a * (phi[i] - phi[i - 1]);
    }
  return kNaN;
}

double TraceImep(const engine::MeasuredPoint& m, const geometry::CylinderGeometry<double>& g,
                 double tdc_offset_rad) {
  const size_t n = m.theta_rad.size();
  if (n < 4) return kNaN;
  const double h = (m.theta_rad.back() - m.theta_rad.front()) / static_cast<double>(n - 1);
  if (m.theta_rad.back() - m.theta_rad.front() < 4 * kPi - 1.5 * h) return kNaN;
  // Closed loop over exactly one cycle: the samples plus the wrap from the last to the first.
  double w = 0;
  for (size_t i = 0; i < n; ++i) {
    const size_t j = (i + 1) % n;
    const double ta = m.theta_rad[i] - tdc_offset_rad;
    double tb = m.theta_rad[j] - tdc_offset_rad;
    if (j == 0) tb += 4 * kPi;
    if (j == 0 && tb - ta > 2.5 * h) break;  // more than a cycle covered: no wrap segment
    const double va = geometry::MainVolume(g, ta), vb = geometry::MainVolume(g, tb);
    w += 0.5 * (m.p_main_pa[i] + m.p_main_pa[j]) * (vb - va);
  }
  return w / g.SweptVolume();
}

double TraceImepGross(const engine::MeasuredPoint& m, const geometry::CylinderGeometry<double>& g,
                      double tdc_offset_rad) {
  const size_t n = m.theta_rad.size();
  if (n < 4) return kNaN;
  double w = 0, lo = kInf, hi = -kInf;
  for (size_t i = 0; i + 1 < n; ++i) {
    const double ta = m.theta_rad[i] - tdc_offset_rad, tb = m.theta_rad[i + 1] - tdc_offset_rad;
    if (ta < -kPi - 1e-12 || tb > kPi + 1e-12) continue;
    lo = std::min(lo, ta);
    hi = std::max(hi, tb);
    w += 0.5 * (m.p_main_pa[i] + m.p_main_pa[i + 1]) *
         (geometry::MainVolume(g, tb) - geometry::MainVolume(g, ta));
  }
  const double h = (m.theta_rad.back() - m.theta_rad.front()) / static_cast<double>(n - 1);
  if (!(lo <= -kPi + 1.5 * h && hi >= kPi - 1.5 * h)) return kNaN;
  return w / g.SweptVolume();
}

}  // namespace idisim::calibration
