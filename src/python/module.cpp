// Python module `idisim` (pybind11, docs/python.md): the commands of the command line as
// functions. Each run calls the same function as `idisim <command>` (cli/commands.h), writes the
// same files into `out` (report.html included) and returns what it wrote as Python objects:
// JSON documents as dicts, CSV tables as dicts of numpy arrays. Input errors raise idisim.Error
// (ConfigError, DataError) with the command line's message (file, JSON pointer, rule).
// SPDX-License-Identifier: MIT
#include <dlfcn.h>
#include <fcntl.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/errors.h"
#include "core/units.h"
#include "io/measurements.h"
#include "io/model_json.h"
#include "io/schema.h"
#include "io/version.h"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace idisim::python {
namespace {

// One run at a time: a run owns the process's output stage and its signal handlers (io/files.h).
std::mutex g_run_mutex;

std::string PathOf(const py::handle& p) {
  return py::str(py::module_::import("os").attr("fspath")(p)).cast<std::string>();
}
std::string OptionalPath(const py::object& p) { return p.is_none() ? std::string() : PathOf(p); }

// {pointer: value} (or a list of "pointer=value" strings) as --set items: a str value is taken
// as typed after '=' on the command line, anything else as its JSON text (json.dumps).
std::vector<std::string> SetItems(const py::object& overrides) {
  std::vector<std::string> items;
  if (overrides.is_none()) return items;
  if (py::isinstance<py::dict>(overrides)) {
    const py::object dumps = py::module_::import("json").attr("dumps");
    for (const auto& kv : overrides.cast<py::dict>()) {
      if (!py::isinstance<py::str>(kv.first))
        throw py::type_error("overrides: keys must be JSON pointers (str), got " +
                             py::repr(kv.first).cast<std::string>());
      const std::string value = py::isinstance<py::str>(kv.second)
                                    ? kv.second.cast<std::string>()
                                    : dumps(kv.second).cast<std::string>();
      items.push_back(kv.first.cast<std::string>() + "=" + value);
    }
    return items;
  }
  for (const auto& item : overrides) {
    if (!py::isinstance<py::str>(item))
      throw py::type_error("overrides: a dict {pointer: value} or a list of \"pointer=value\"");
    items.push_back(item.cast<std::string>());
  }
  return items;
}

py::object ToPython(const io::Json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

py::dict TableToPython(const io::CsvTable& t) {
  py::dict d;
  const std::size_t n = t.num_rows();
  for (std::size_t c = 0; c < t.columns().size(); ++c) {
    py::array_t<double> a(static_cast<py::ssize_t>(n));
    auto w = a.mutable_unchecked<1>();
    for (std::size_t r = 0; r < n; ++r) w(static_cast<py::ssize_t>(r)) = t.at(r, c);
    d[py::str(t.columns()[c])] = a;
  }
  return d;
}

py::array_t<double> Array(const std::vector<double>& v, double scale) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  auto w = a.mutable_unchecked<1>();
  for (std::size_t i = 0; i < v.size(); ++i) w(static_cast<py::ssize_t>(i)) = v[i] * scale;
  return a;
}

// The study's results.json records as columns: numbers (and null as NaN) as float arrays,
// anything else as a list.
py::dict RecordsToColumns(const io::Json& records) {
  py::dict d;
  if (!records.is_array() || records.empty()) return d;
  for (auto it = records[0].begin(); it != records[0].end(); ++it) {
    const std::string& key = it.key();
    bool numeric = true;
    for (const auto& r : records) {
      const io::Json& v = r[key];
      if (!(v.is_null() || (v.is_number() && !v.is_boolean()))) numeric = false;
    }
    if (numeric) {
      std::vector<double> v;
      for (const auto& r : records)
        v.push_back(r[key].is_null() ? std::numeric_limits<double>::quiet_NaN()
                                     : r[key].get<double>());
      d[py::str(key)] = Array(v, 1.0);
    } else {
      py::list l;
      for (const auto& r : records) l.append(ToPython(r[key]));
      d[py::str(key)] = l;
    }
  }
  return d;
}

// Where a run writes: `out`, or with out=None a private temporary directory removed after the
// run (the results come back in memory only; no plots are made).
class OutDir {
 public:
  explicit OutDir(const py::object& out) {
    if (!out.is_none()) {
      path_ = PathOf(out);
      return;
    }
    std::string tmpl = (fs::temp_directory_path() / "idisim-py-XXXXXX").string();
    if (!::mkdtemp(tmpl.data()))
      throw Error("out=None: cannot create a temporary directory in " +
                  fs::temp_directory_path().string());
    temp_ = tmpl;
    path_ = (fs::path(temp_) / "run").string();
  }
  ~OutDir() {
    std::error_code ec;
    if (!temp_.empty()) fs::remove_all(temp_, ec);
  }
  OutDir(const OutDir&) = delete;
  OutDir& operator=(const OutDir&) = delete;
  const std::string& path() const { return path_; }
  bool in_memory() const { return !temp_.empty(); }

 private:
  std::string path_, temp_;
};

// quiet: the run's progress and warnings on stderr go to /dev/null (the returned documents keep
// the warnings).
template <typename Args>
cli::CommandResult Run(int (*run)(const Args&, cli::CommandResult*), const Args& args,
                       bool quiet = false) {
  cli::CommandResult result;
  py::gil_scoped_release release;
  std::lock_guard<std::mutex> lock(g_run_mutex);
  int saved = -1;
  if (quiet) {
    std::fflush(stderr);
    saved = ::fcntl(2, F_DUPFD_CLOEXEC, 3);  // not inherited by the run's child processes
    const int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved >= 0 && null >= 0) ::dup2(null, 2);
    if (null >= 0) ::close(null);
  }
  try {
    result.exit_code = run(args, &result);
  } catch (...) {
    if (saved >= 0) {
      std::fflush(stderr);
      ::dup2(saved, 2);
      ::close(saved);
    }
    throw;
  }
  if (saved >= 0) {
    std::fflush(stderr);
    ::dup2(saved, 2);
    ::close(saved);
  }
  return result;
}

py::dict Common(const cli::CommandResult& r, const OutDir& out) {
  py::dict d;
  d["exit_code"] = r.exit_code;
  d["out"] = out.in_memory() ? py::object(py::none()) : py::object(py::str(r.out));
  d["report_html"] = out.in_memory()
                         ? py::object(py::none())
                         : py::object(py::str((fs::path(r.out) / "report.html").string()));
  return d;
}

// The idisim binary that study runs: $IDISIM_EXE, the installed one beside this module, or the
// one of the build tree this module was built in.
std::string Executable() {
  if (const char* e = std::getenv("IDISIM_EXE"); e && *e) return e;
  static const char anchor = 0;  // an address inside this module, for dladdr
  Dl_info info{};
  if (::dladdr(&anchor, &info) && info.dli_fname) {
    const fs::path beside =
        fs::path(info.dli_fname).parent_path() / IDISIM_BIN_FROM_MODULE / "idisim";
    std::error_code ec;
    if (fs::is_regular_file(beside, ec)) return fs::weakly_canonical(beside, ec).string();
  }
  std::error_code ec;
  if (fs::is_regular_file(IDISIM_BUILD_BINARY, ec)) return IDISIM_BUILD_BINARY;
  throw Error("cannot find the idisim binary (not installed beside the module, no build tree at " +
              std::string(IDISIM_BUILD_BINARY) + "); set IDISIM_EXE or pass executable=");
}

// A model file loaded with overrides (validated now); runs reload it from its file so that their
// provenance (SHA-256 of the file, the overrides) is the command line's.
struct Model {
  std::string path;
  std::vector<std::string> overrides;
  io::LoadedModel loaded;
};

// model: a path or a Model; its overrides come before `extra`.
void ModelArg(const py::object& model, const py::object& extra, std::string* path,
              std::vector<std::string>* sets) {
  if (py::isinstance<Model>(model)) {
    const Model& m = model.cast<const Model&>();
    *path = m.path;
    *sets = m.overrides;
  } else {
    *path = PathOf(model);
    sets->clear();
  }
  for (const auto& s : SetItems(extra)) sets->push_back(s);
}

// The bindings of schema, keys, the binary, models.
void BindFilesAndModels(py::module_& m) {
  using namespace idisim;
  m.def(
      "schema", [](const std::string& kind) { return ToPython(io::JsonSchemaFor(kind)); },
      py::arg("kind"),
      "The JSON Schema (draft 2020-12) of an input file kind as a dict, as `idisim schema KIND` "
      "prints it: 'model', 'multi-model', 'measurement-set', 'recipe', 'scenario', 'study', "
      "'targets-recipe'. An unknown kind raises ConfigError naming the kinds.");
  m.def(
      "keys",
      [](const std::string& kind) {
        py::list rows;
        for (const io::KeyRow& r : io::KeyRowsFor(kind)) {
          py::dict row;
          row["key"] = r.key;
          row["kind"] = r.kind;
          row["range"] = r.range;
          row["default"] = r.default_value;
          row["meaning"] = r.meaning;
          rows.append(row);
        }
        return rows;
      },
      py::arg("kind"),
      "Every key of a file kind read by the document layer ('scenario', 'targets-recipe', "
      "'recipe', 'study', 'measurement-set') as a list of dicts {key, kind, range, default, "
      "meaning}, the table of "
      "`idisim schema KIND --keys`. Another kind raises ConfigError.");

  m.def("executable", &Executable,
        "The idisim binary that study() runs: $IDISIM_EXE, else the installed binary beside this "
        "module, else the build tree's.");

  py::class_<Model>(m, "Model", "An engine model file loaded with overrides (load_model).")
      .def_readonly("path", &Model::path, "the model file")
      .def_readonly("overrides", &Model::overrides, "the overrides as --set items")
      .def_property_readonly(
          "name", [](const Model& x) { return x.loaded.model.config.name; }, "the model's name")
      .def_property_readonly(
          "has_prechamber", [](const Model& x) { return x.loaded.model.HasPrechamber(); },
          "True for an IDI (two-chamber) model")
      .def(
          "to_dict",
          [](const Model& x) {
            return ToPython(
                io::ModelToJson(x.loaded.model, x.loaded.hardware ? &*x.loaded.hardware : nullptr));
          },
          "The model with its overrides applied, every key written (as simulate's "
          "summary['inputs']['model'])")
      .def("__repr__", [](const Model& x) {
        return "idisim.Model('" + x.path + "', " + std::to_string(x.overrides.size()) +
               " overrides)";
      });

  m.def(
      "load_model",
      [](const py::object& path, const py::object& overrides) {
        Model x;
        x.path = PathOf(path);
        x.overrides = SetItems(overrides);
        py::gil_scoped_release release;
        x.loaded = io::LoadModel(x.path, x.overrides);
        return x;
      },
      py::arg("path"), py::arg("overrides") = py::none(),
      "Loads and validates a model file; overrides {pointer: value} as --set /pointer=value.");
}

// The bindings of simulate, transient, measurement sets.
void BindSimulation(py::module_& m) {
  using namespace idisim;
  m.def(
      "simulate",
      [](const py::object& model, const py::object& out, std::optional<double> speed_rpm,
         std::optional<double> fuel_mg, const py::object& overrides, bool plot, bool quiet) {
        cli::SimulateArgs a;
        ModelArg(model, overrides, &a.model, &a.sets);
        const OutDir dir(out);
        a.out = dir.path();
        a.speed_rpm = speed_rpm;
        a.fuel_mg = fuel_mg;
        a.no_plot = !plot || dir.in_memory();
        const cli::CommandResult r = Run(&cli::RunSimulate, a, quiet);
        py::dict d = Common(r, dir);
        d["summary"] = ToPython(r.documents.at("summary.json"));
        const auto t = r.tables.find("trace.csv");
        d["trace"] =
            t == r.tables.end() ? py::object(py::none()) : py::object(TableToPython(t->second));
        return d;
      },
      py::arg("model"), py::arg("out") = py::none(), py::kw_only(),
      py::arg("speed_rpm") = py::none(), py::arg("fuel_mg") = py::none(),
      py::arg("overrides") = py::none(), py::arg("plot") = true, py::arg("quiet") = false,
      "Steady-state cycle (idisim simulate). speed_rpm [rpm], fuel_mg [mg/cycle]; out=None runs "
      "in memory (no files, no plots); quiet silences stderr. Returns {'exit_code', 'out', "
      "'report_html' (None in memory), 'summary': dict (units in its keys, as summary.json), "
      "'trace': {column: numpy array} or None if diverged}.");

  m.def(
      "transient",
      [](const py::object& scenario, const py::object& out, const py::object& model,
         const py::object& cylinder_model, const py::object& overrides, bool per_degree,
         const std::string& speed_signal, int speed_signal_cycles, bool plot, bool quiet) {
        cli::TransientArgs a;
        a.scenario = PathOf(scenario);
        const OutDir dir(out);
        a.out = dir.path();
        a.model = OptionalPath(model);
        a.cylinder_model = OptionalPath(cylinder_model);
        a.sets = SetItems(overrides);
        a.per_degree = per_degree;
        a.speed_signal = speed_signal;
        a.speed_signal_cycles = speed_signal_cycles;
        a.no_plot = !plot || dir.in_memory();
        const cli::CommandResult r = Run(&cli::RunTransient, a, quiet);
        py::dict d = Common(r, dir);
        d["summary"] = ToPython(r.documents.at("summary.json"));
        d["cycles"] = TableToPython(r.tables.at("cycles.csv"));
        const auto t = r.tables.find("per_degree.csv");
        d["per_degree"] =
            t == r.tables.end() ? py::object(py::none()) : py::object(TableToPython(t->second));
        const auto sig = r.tables.find("speed_signal.csv");
        d["speed_signal"] =
            sig == r.tables.end() ? py::object(py::none()) : py::object(TableToPython(sig->second));
        return d;
      },
      py::arg("scenario"), py::arg("out") = py::none(), py::kw_only(),
      py::arg("model") = py::none(), py::arg("cylinder_model") = py::none(),
      py::arg("overrides") = py::none(), py::arg("per_degree") = false,
      py::arg("speed_signal") = "", py::arg("speed_signal_cycles") = 0, py::arg("plot") = true,
      py::arg("quiet") = false,
      "Load-acceptance transient (idisim transient). out=None runs in memory; quiet silences "
      "stderr. speed_signal='60-2' (a wheel) or 'encoder' adds the crank-speed signal of the "
      "last speed_signal_cycles whole cycles (0: all). Returns {'exit_code', 'out', "
      "'report_html' (None in memory), 'summary', 'cycles': {column: array}, 'per_degree': "
      "{column: array} or None, 'speed_signal': {column: array} or None}.");

  m.def(
      "load_measurements",
      [](const py::object& path, const py::object& overrides) {
        const std::string p = PathOf(path);
        const std::vector<std::string> sets = SetItems(overrides);
        engine::MeasurementSet s;
        {
          py::gil_scoped_release release;
          s = io::LoadMeasurementSet(p, sets);
        }
        using namespace units;
        py::dict d;
        d["name"] = s.name;
        d["description"] = s.description;
        d["path"] = s.path;
        py::list points;
        for (const auto& mp : s.points) {
          py::dict q;
          q["name"] = mp.name;
          q["speed_rpm"] = RadSToRpm(mp.speed_rad_s);
          q["fuel_mg"] = mp.fuel_kg / kKgPerMg;
          q["p_intake_bar"] = PaToBar(mp.p_intake_pa);
          q["t_intake_K"] = mp.t_intake_k;
          q["static_injection_deg"] =
              mp.has_injection_timing ? py::object(py::float_(RadToDeg(mp.static_injection_rad)))
                                      : py::object(py::none());
          q["cycles_averaged"] = mp.cycles_averaged;
          q["theta_deg"] = Array(mp.theta_rad, kDegPerRad);
          q["p_main_bar"] = Array(mp.p_main_pa, 1.0 / kPaPerBar);
          q["sigma_bar"] = Array(mp.sigma_pa, 1.0 / kPaPerBar);
          q["p_pre_bar"] = mp.p_pre_pa.empty() ? py::object(py::none())
                                               : py::object(Array(mp.p_pre_pa, 1.0 / kPaPerBar));
          py::list proc;
          for (const auto& st : mp.processing) proc.append(py::make_tuple(st.name, st.detail));
          q["processing"] = proc;
          q["source_files"] = mp.source_files;
          points.append(q);
        }
        d["points"] = points;
        return d;
      },
      py::arg("path"), py::arg("overrides") = py::none(),
      "Loads a measurement set (docs/measurements.md) as calibrate and analyze read it. Returns "
      "{'name', 'description', 'path', 'points': [dict per point with numpy arrays]}.");
}

// The bindings of calibrate, study.
void BindCalibrationAndStudies(py::module_& m) {
  using namespace idisim;
  m.def(
      "calibrate",
      [](const py::object& recipe, const py::object& out, const py::object& overrides, bool plot,
         std::optional<int> starts, std::optional<int> cross_validate, std::optional<int> threads,
         bool allow_failed, bool quiet) {
        cli::CalibrateArgs a;
        a.recipe = PathOf(recipe);
        const OutDir dir(out);
        a.out = dir.path();
        a.sets = SetItems(overrides);
        a.no_plot = !plot || dir.in_memory();
        if (starts && (*starts < 1 || *starts > 4096))
          throw ConfigError("starts " + std::to_string(*starts) + ": must lie in [1, 4096]");
        if (cross_validate && (*cross_validate < 0 || *cross_validate == 1))
          throw ConfigError("cross_validate " + std::to_string(*cross_validate) +
                            ": 0 (none) or at least 2 folds");
        if (threads && *threads < 0)
          throw ConfigError("threads " + std::to_string(*threads) + ": must be >= 0 (0: all)");
        if (starts) a.starts = *starts;
        if (cross_validate) a.folds = *cross_validate;
        if (threads) a.threads = *threads;
        a.allow_failed = allow_failed;
        const cli::CommandResult r = Run(&cli::RunCalibrate, a, quiet);
        py::dict d = Common(r, dir);
        d["report"] = ToPython(r.documents.at("report.json"));
        const auto c = r.documents.find("calibrated.json");
        d["calibrated"] = c == r.documents.end() ? py::object(py::none()) : ToPython(c->second);
        d["calibrated_model"] =
            c == r.documents.end() || dir.in_memory()
                ? py::object(py::none())
                : py::object(py::str((fs::path(r.out) / "calibrated.json").string()));
        return d;
      },
      py::arg("recipe"), py::arg("out") = py::none(), py::kw_only(),
      py::arg("overrides") = py::none(), py::arg("plot") = true, py::arg("starts") = py::none(),
      py::arg("cross_validate") = py::none(), py::arg("threads") = py::none(),
      py::arg("allow_failed") = false, py::arg("quiet") = false,
      "Calibration (idisim calibrate; starts, cross_validate, threads and allow_failed as its "
      "--starts, --cross-validate, -j and --allow-failed). out=None runs in memory (no files: "
      "write 'calibrated' with json.dump to keep it); quiet silences stderr. Returns "
      "{'exit_code' (3: a stage or a gate failed), 'out', 'report_html', 'report': dict, "
      "'calibrated': dict or None, 'calibrated_model': path of calibrated.json, or None (always "
      "None in memory)}.");

  m.def(
      "study",
      [](const py::object& study, const py::object& out, std::optional<int> jobs,
         const py::object& model, const py::object& cylinder_model, long max_runs, bool yes,
         bool force, bool quiet, bool plot, bool isolate, const py::object& executable) {
        cli::StudyArgs a;
        a.study = PathOf(study);
        const OutDir dir(out);  // None: the runs in a temporary directory, removed afterwards
        a.out = dir.path();
        // The CLI's checks (-j 1..1024, --max-runs 1..1e8); None is the CLI's default (all cores).
        a.jobs = jobs.value_or(0);
        if (jobs && (*jobs < 1 || *jobs > 1024))
          throw ConfigError("jobs = " + std::to_string(*jobs) +
                            ": violated constraint 1 <= jobs <= 1024");
        if (max_runs < 1 || max_runs > io::kStudyHardMaxRuns)
          throw ConfigError(
              "max_runs = " + std::to_string(max_runs) +
              ": violated constraint 1 <= max_runs <= " + std::to_string(io::kStudyHardMaxRuns));
        a.model = OptionalPath(model);
        a.cylinder_model = OptionalPath(cylinder_model);
        a.max_runs = max_runs;
        a.yes = yes;
        a.force = force;
        a.quiet = quiet;
        a.no_plot = !plot || dir.in_memory();
        a.isolate = isolate || !executable.is_none();
        if (a.isolate) a.idisim_exe = executable.is_none() ? Executable() : PathOf(executable);
        a.allow_mpi = false;
        const cli::CommandResult r = Run(&cli::RunStudy, a);
        py::dict d = Common(r, dir);
        d["study"] = ToPython(r.documents.at("study.json"));
        d["results"] = RecordsToColumns(r.documents.at("results.json"));
        return d;
      },
      py::arg("study"), py::arg("out") = py::none(), py::kw_only(), py::arg("jobs") = py::none(),
      py::arg("model") = py::none(), py::arg("cylinder_model") = py::none(),
      py::arg("max_runs") = static_cast<long>(io::kStudyDefaultMaxRuns), py::arg("yes") = false,
      py::arg("force") = false, py::arg("quiet") = true, py::arg("plot") = true,
      py::arg("isolate") = false, py::arg("executable") = py::none(),
      "Study (idisim study): every run on a thread of this process (isolate=True or an "
      "executable: a child process of the idisim binary, executable()); out=None runs in a "
      "temporary directory removed afterwards (no plots). Returns "
      "{'exit_code' (3: a run failed), 'out', 'report_html', 'study': dict, 'results': "
      "{column: numpy array or list}}.");
}

// The bindings of analyze, init.
void BindAnalysisAndSetUp(py::module_& m) {
  using namespace idisim;
  m.def(
      "analyze",
      [](const py::object& measurement_set, const py::object& model, const py::object& out,
         const py::object& overrides, std::optional<std::vector<double>> compression_window_deg,
         std::optional<std::vector<double>> expansion_window_deg, std::optional<double> t_ivc_k,
         bool main_chamber_only, bool plot, const std::string& wall_heat, bool quiet) {
        cli::AnalyzeArgs a;
        if (wall_heat != "woschni" && wall_heat != "hohenberg" && wall_heat != "none")
          throw ConfigError("wall_heat = \"" + wall_heat +
                            "\": must be \"woschni\", \"hohenberg\" or \"none\"");
        a.wall_heat = wall_heat;
        a.set_path = PathOf(measurement_set);
        a.model = PathOf(model);
        const OutDir dir(out);
        a.out = dir.path();
        a.sets = SetItems(overrides);
        for (const auto& [w, name] : {std::pair{&compression_window_deg, "compression_window_deg"},
                                      std::pair{&expansion_window_deg, "expansion_window_deg"}})
          if (*w && (*w)->size() != 2)
            throw ConfigError(std::string(name) + ": two angles (LO, HI) in degrees, got " +
                              std::to_string((*w)->size()));
        if (compression_window_deg) a.comp = *compression_window_deg;
        if (expansion_window_deg) a.expn = *expansion_window_deg;
        if (t_ivc_k) a.t_ivc_k = *t_ivc_k;  // checked like --t-ivc-k
        a.main_only = main_chamber_only;
        a.no_plot = !plot || dir.in_memory();
        const cli::CommandResult r = Run(&cli::RunAnalyze, a, quiet);
        py::dict d = Common(r, dir);
        const io::Json& summary = r.documents.at("summary.json");
        d["summary"] = ToPython(summary);
        // Per point: the mean cycle per sample and, for stacked cycles, one row per cycle.
        py::dict points;
        for (const io::Json& p : summary.at("points")) {
          py::dict q;
          const auto t = r.tables.find(p.at("csv").get<std::string>());
          q["trace"] =
              t == r.tables.end() ? py::object(py::none()) : py::object(TableToPython(t->second));
          const io::Json& cs = p.at("cycle_statistics");
          const auto c =
              cs.is_object() ? r.tables.find(cs.at("csv").get<std::string>()) : r.tables.end();
          q["cycles"] =
              c == r.tables.end() ? py::object(py::none()) : py::object(TableToPython(c->second));
          points[py::str(p.at("name").get<std::string>())] = q;
        }
        d["points"] = points;
        return d;
      },
      py::arg("measurement_set"), py::arg("model"), py::arg("out") = py::none(), py::kw_only(),
      py::arg("overrides") = py::none(), py::arg("compression_window_deg") = py::none(),
      py::arg("expansion_window_deg") = py::none(), py::arg("t_ivc_k") = py::none(),
      py::arg("main_chamber_only") = false, py::arg("plot") = true,
      py::arg("wall_heat") = "woschni", py::arg("quiet") = false,
      "Pressure-trace analysis (idisim analyze). Windows in degrees (0 = firing TDC), t_ivc_k "
      "[K]; wall_heat: the gross heat release's wall-heat correlation ('woschni', 'hohenberg', "
      "'none'); out=None runs in memory; quiet silences stderr. Returns {'exit_code', 'out', "
      "'report_html' (None in memory), 'summary': dict, 'points': {name: {'trace': {column: "
      "array} of the mean cycle (theta_deg, p_main_bar, hrr_J_deg, mfb, ...), 'cycles': {column: "
      "array}, one row per stacked cycle, or None}}}.");

  m.def(
      "init",
      [](const py::object& out, const std::string& templ, double bore_mm, double stroke_mm,
         double con_rod_mm, double compression_ratio, double speed_rpm,
         std::optional<double> fuel_mg, std::optional<double> p_intake_bar,
         std::optional<double> t_intake_k, std::optional<double> p_exhaust_bar,
         std::optional<double> full_load_fuel_mg, const std::string& name, bool force, bool quiet) {
        if (templ != "idi" && templ != "di")
          throw ConfigError("template = \"" + templ + "\": must be \"idi\" or \"di\"");
        cli::InitArgs a;
        a.out = PathOf(out);
        a.templ = templ;
        a.bore = bore_mm;
        a.stroke = stroke_mm;
        a.rod = con_rod_mm;
        a.cr = compression_ratio;
        a.speed = speed_rpm;
        const double nan = std::numeric_limits<double>::quiet_NaN();
        a.fuel = fuel_mg.value_or(nan);
        a.p_intake = p_intake_bar.value_or(nan);
        a.t_intake = t_intake_k.value_or(nan);
        a.p_exhaust = p_exhaust_bar.value_or(nan);
        a.full_load_fuel = full_load_fuel_mg.value_or(nan);
        a.name = name;
        a.force = force;
        const cli::CommandResult r = Run(&cli::RunInit, a, quiet);
        const fs::path dir(r.out);
        py::dict d;
        d["exit_code"] = r.exit_code;
        d["out"] = r.out;
        d["model"] = (dir / "engine.json").string();
        d["measurement_set"] = (dir / "measurements/set.json").string();
        d["recipe"] = (dir / "calibration.json").string();
        d["readme"] = (dir / "README.md").string();
        d["model_document"] = ToPython(r.documents.at("engine.json"));
        return d;
      },
      py::arg("out"), py::kw_only(), py::arg("template"), py::arg("bore_mm"), py::arg("stroke_mm"),
      py::arg("con_rod_mm"), py::arg("compression_ratio"), py::arg("speed_rpm"),
      py::arg("fuel_mg") = py::none(), py::arg("p_intake_bar") = py::none(),
      py::arg("T_intake_K") = py::none(), py::arg("p_exhaust_bar") = py::none(),
      py::arg("full_load_fuel_mg") = py::none(), py::arg("name") = "my-engine",
      py::arg("force") = false, py::arg("quiet") = false,
      "A starting model, measurement set (with a synthetic example trace) and calibration recipe "
      "for your own engine (idisim init, docs/init.md): template 'idi' or 'di'; bore_mm, "
      "stroke_mm, con_rod_mm [mm]; speed_rpm [rpm]; fuel_mg, full_load_fuel_mg [mg/cycle]; "
      "p_intake_bar, p_exhaust_bar [bar abs]; T_intake_K [K] (None: the template's). Writes into "
      "out (new or empty unless force). Returns {'exit_code', 'out', 'model', "
      "'measurement_set', 'recipe', 'readme' (paths), 'model_document': dict}.");
}

// The bindings of synthesize, diagnose, synthesize_speed.
void BindSynthesisAndDiagnosis(py::module_& m) {
  using namespace idisim;
  m.def(
      "synthesize",
      [](const py::object& model, const py::object& out, double speed_rpm, double fuel_mg,
         int cycles, double noise_bar, double cycle_scatter_pct, double peg_offset_bar,
         double tdc_offset_deg, std::uint64_t seed, const py::object& overrides,
         const std::string& name, double resolution_deg, bool quiet) {
        cli::SynthesizeArgs a;
        ModelArg(model, overrides, &a.model, &a.sets);
        a.out = PathOf(out);
        a.speed_rpm = speed_rpm;
        a.fuel_mg = fuel_mg;
        a.cycles = cycles;
        a.noise_bar = noise_bar;
        a.scatter_pct = cycle_scatter_pct;
        a.peg_bar = peg_offset_bar;
        a.tdc_deg = tdc_offset_deg;
        a.seed = seed;
        a.name = name;
        a.res_deg = resolution_deg;
        const cli::CommandResult r = Run(&cli::RunSynthesize, a, quiet);
        py::dict d;
        d["exit_code"] = r.exit_code;
        d["trace_file"] = r.out;
        d["set_file"] = r.documents.at("set_path").get<std::string>();
        d["set"] = ToPython(r.documents.at("set.json"));
        return d;
      },
      py::arg("model"), py::arg("out"), py::kw_only(), py::arg("speed_rpm"), py::arg("fuel_mg"),
      py::arg("cycles") = 10, py::arg("noise_bar") = 0.0, py::arg("cycle_scatter_pct") = 0.0,
      py::arg("peg_offset_bar") = 0.0, py::arg("tdc_offset_deg") = 0.0, py::arg("seed") = 1,
      py::arg("overrides") = py::none(), py::arg("name") = "", py::arg("resolution_deg") = 0.2,
      py::arg("quiet") = false,
      "A synthetic pressure trace of the model and the measurement set that reads it (idisim "
      "synthesize): out is the trace file (CSV), the set goes beside it as <stem>.set.json. "
      "speed_rpm [rpm], fuel_mg [mg/cycle] (0: motored), noise_bar [bar] per sample, "
      "cycle_scatter_pct [%] of the combustion rise, peg_offset_bar [bar] subtracted, "
      "tdc_offset_deg [deg] (true angle = file angle - D), resolution_deg [deg]. Returns "
      "{'exit_code', 'trace_file', 'set_file', 'set': dict}.");

  m.def(
      "diagnose",
      [](const py::object& model, const py::object& signal, const py::object& out,
         double inertia_kg_m2, std::optional<double> fuel_mg, double noise_rpm,
         const py::object& overrides, bool multistart, int threads, bool plot, bool quiet) {
        cli::DiagnoseArgs a;
        ModelArg(model, overrides, &a.model, &a.sets);
        a.signal = PathOf(signal);
        const OutDir dir(out);
        a.out = dir.path();
        a.inertia_kg_m2 = inertia_kg_m2;
        if (fuel_mg) a.fuel_mg = *fuel_mg;
        a.noise_rpm = noise_rpm;
        a.multistart = multistart;
        if (threads < 1 || threads > 64)
          throw ConfigError("threads = " + std::to_string(threads) +
                            ": violated constraint 1 <= threads <= 64");
        a.threads = threads;
        a.no_plot = !plot || dir.in_memory();
        const cli::CommandResult r = Run(&cli::RunDiagnose, a, quiet);
        py::dict d = Common(r, dir);
        d["diagnosis"] = ToPython(r.documents.at("diagnosis.json"));
        d["speed"] = TableToPython(r.tables.at("speed.csv"));
        d["torque"] = TableToPython(r.tables.at("torque.csv"));
        return d;
      },
      py::arg("model"), py::arg("signal"), py::arg("out") = py::none(), py::kw_only(),
      py::arg("inertia_kg_m2"), py::arg("fuel_mg") = py::none(), py::arg("noise_rpm") = 0.0,
      py::arg("overrides") = py::none(), py::arg("multistart") = false, py::arg("threads") = 2,
      py::arg("plot") = true, py::arg("quiet") = true,
      "Which cylinder is at fault (idisim diagnose): a multi-cylinder model and a speed signal "
      "CSV (tooth_angle_deg,time_s or crank_angle_deg,speed_rpm); inertia_kg_m2 [kg m^2] what "
      "the crank speed sees, fuel_mg [mg] where the fit starts (None: the model's), noise_rpm "
      "[rpm] per sample (0: from the residual). out=None runs in memory. Returns {'exit_code', "
      "'out', 'report_html', 'diagnosis': dict, 'speed', 'torque': {column: ndarray}}.");

  m.def(
      "synthesize_speed",
      [](const py::object& model, const py::object& out, double inertia_kg_m2,
         std::optional<double> speed_rpm, std::optional<double> fuel_mg, int teeth, int missing,
         int cycles, double speed_noise_pct, double tooth_error_deg, double jitter_us,
         std::uint64_t seed, const py::object& overrides, bool quiet) {
        cli::SynthesizeSpeedArgs a;
        ModelArg(model, overrides, &a.model, &a.sets);
        a.out = PathOf(out);
        a.inertia_kg_m2 = inertia_kg_m2;
        if (speed_rpm) a.speed_rpm = *speed_rpm;
        if (fuel_mg) a.fuel_mg = *fuel_mg;
        a.teeth = teeth;
        a.missing = missing;
        a.cycles = cycles;
        a.noise_pct = speed_noise_pct;
        a.tooth_error_deg = tooth_error_deg;
        a.jitter_us = jitter_us;
        a.seed = seed;
        const cli::CommandResult r = Run(&cli::RunSynthesizeSpeed, a, quiet);
        py::dict d;
        d["exit_code"] = r.exit_code;
        d["signal_file"] = r.out;
        d["truth"] = ToPython(r.documents.at("truth"));
        return d;
      },
      py::arg("model"), py::arg("out"), py::kw_only(), py::arg("inertia_kg_m2"),
      py::arg("speed_rpm") = py::none(), py::arg("fuel_mg") = py::none(), py::arg("teeth") = 60,
      py::arg("missing") = 2, py::arg("cycles") = 1, py::arg("speed_noise_pct") = 0.0,
      py::arg("tooth_error_deg") = 0.0, py::arg("jitter_us") = 0.0, py::arg("seed") = 1,
      py::arg("overrides") = py::none(), py::arg("quiet") = true,
      "The crank-speed signal of a multi-cylinder model at a steady point (idisim "
      "synthesize-speed): out is the CSV (tooth edges; teeth=0: one angular speed a degree), "
      "its truth beside it as <out>.json. Returns {'exit_code', 'signal_file', 'truth': dict}.");
}

// The bindings of to_dataframe, validate.
void BindTablesAndValidation(py::module_& m) {
  using namespace idisim;
  m.def(
      "to_dataframe",
      [](const py::object& table) {
        py::object pandas;
        try {
          pandas = py::module_::import("pandas");
        } catch (const py::error_already_set&) {
          throw py::import_error(
              "to_dataframe needs pandas (optional: apt-get install python3-pandas, or pip "
              "install pandas)");
        }
        // A study's columns, a trace or cycle table ({column: array}) or a list of records.
        if (py::isinstance<py::dict>(table) || py::isinstance<py::list>(table))
          return pandas.attr("DataFrame")(table);
        throw py::type_error(
            "to_dataframe: a table {column: array} (e.g. simulate(...)['trace']) or a list of "
            "records, got " +
            py::repr(table).cast<std::string>().substr(0, 80));
      },
      py::arg("table"),
      "A pandas DataFrame of a table that a run returned ({column: numpy array}: simulate's "
      "'trace', transient's 'cycles' and 'per_degree', analyze's points' 'trace' and 'cycles', "
      "study's 'results') or of a list of records. Column names carry their units "
      "(theta_deg, p_main_bar). Needs pandas, an optional dependency.");

  m.def(
      "validate",
      [](const py::object& calibrated, const py::object& measurement_set, const py::object& out,
         const py::object& overrides, std::optional<std::vector<std::string>> points,
         std::optional<std::vector<std::string>> free, double refit_window_end_deg, bool plot,
         bool quiet) {
        cli::ValidateArgs a;
        a.model = PathOf(calibrated);
        a.set = PathOf(measurement_set);
        const OutDir dir(out);
        a.out = dir.path();
        a.model_sets = SetItems(overrides);
        if (points) a.points = *points;
        if (free) a.free = *free;
        a.window_end_deg = refit_window_end_deg;
        a.no_plot = !plot || dir.in_memory();
        const cli::CommandResult r = Run(&cli::RunValidate, a, quiet);
        py::dict d = Common(r, dir);
        d["validation"] = ToPython(r.documents.at("validation.json"));
        return d;
      },
      py::arg("calibrated"), py::arg("measurement_set"), py::arg("out") = py::none(), py::kw_only(),
      py::arg("overrides") = py::none(), py::arg("points") = py::none(),
      py::arg("free") = py::none(), py::arg("refit_window_end_deg") = -30.0, py::arg("plot") = true,
      py::arg("quiet") = false,
      "Prediction with a calibrated model (idisim validate): nothing of the engine or a known "
      "session refitted, `free` nuisances on the compression only; out=None runs in memory; "
      "quiet silences stderr. Returns {'exit_code', 'out', 'report_html' (None in memory), "
      "'validation': dict}.");
}

}  // namespace
}  // namespace idisim::python

PYBIND11_MODULE(idisim, m) {
  using namespace idisim;
  using namespace idisim::python;
  m.doc() =
      "idisim: IDI diesel cycle model, calibration and transient toolkit (docs/python.md). "
      "Every run returns its results as Python objects; with out=DIR it also writes the files "
      "of the command line there (out=None, the default, runs in memory).";
  // numpy's C API now, under the import's GIL: pybind11 would load it lazily at the first array,
  // and two threads that reach that point first in a fresh process deadlock (issue 30 item 5).
  py::module_::import("numpy");
  (void)py::detail::npy_api::get();
  m.attr("__version__") = IDISIM_VERSION;
  m.attr("git_revision") = io::GitRevision();

  static py::exception<Error> error(m, "Error");
  static py::exception<ConfigError> config_error(m, "ConfigError", error.ptr());
  static py::exception<DataError> data_error(m, "DataError", error.ptr());
  error.attr("__doc__") =
      "Bad input (file, value or argument): the message names the file, the JSON "
      "pointer and the rule, as the command line's (exit 2) does.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ConfigError& e) {
      PyErr_SetString(config_error.ptr(), e.what());
    } catch (const DataError& e) {
      PyErr_SetString(data_error.ptr(), e.what());
    } catch (const Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });

  BindFilesAndModels(m);
  BindSimulation(m);
  BindCalibrationAndStudies(m);
  BindAnalysisAndSetUp(m);
  BindSynthesisAndDiagnosis(m);
  BindTablesAndValidation(m);
}
