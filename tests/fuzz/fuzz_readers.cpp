// idisim_fuzz: a deterministic mutation fuzzer over the input readers (docs/testing.md, "Fuzzing
// the readers").
// SPDX-License-Identifier: MIT
//
// Mutant i of seed S is a shipped file (models/, calibration/, measurements/ricardo-e6) changed by
// a few random mutations drawn from a generator seeded with (S, i) alone, so every mutant can be
// made again on its own (--only I). It is written beside its original in a private copy of those
// folders (its relative paths resolve as they would in the repository) and read through the
// loader the CLI uses. Success and idisim::Error (core/errors.h) are the acceptable outcomes;
// another exception type, a crash, a sanitizer report (also a leak found at exit) or a hang is a
// failure, reported with the seed, the iteration and the path of the mutant, which is kept.
//
// The mutants are read in a child process, so that a crash ends the child only: the parent sees
// it, names the mutant the child was reading (shared memory) and goes on with a new child from the
// next one. Exit status: 0 no failure, 1 failures, 2 bad command line.

#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <new>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <typeinfo>
#include <vector>

#include "core/errors.h"
#include "engine/plausibility.h"
#include "engine/steady.h"
#include "io/governor_recipe_json.h"
#include "io/measurements.h"
#include "io/model_json.h"
#include "io/multi_model_json.h"
#include "io/recipe_json.h"
#include "io/scenario_json.h"
#include "io/speed_signal.h"
#include "io/study_json.h"
#include "multicyl/multi_transient.h"
#include "multicyl/speed_ripple.h"
#include "transient/transient.h"

namespace fs = std::filesystem;

namespace {

using namespace idisim;

// ---- random numbers: splitmix64, the same on every platform ----------------------------------

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, n), n > 0.
  std::size_t Below(std::size_t n) { return static_cast<std::size_t>(Next() % n); }
  bool Chance(double p) { return static_cast<double>(Next() >> 11) * 0x1.0p-53 < p; }
  template <typename T>
  const T& Pick(const std::vector<T>& v) {
    return v[Below(v.size())];
  }

 private:
  std::uint64_t state_;
};

/// The generator of mutant `iteration` of run `seed`: independent of every other mutant.
Rng MutantRng(std::uint64_t seed, std::uint64_t iteration) {
  Rng mix(seed ^ 0x5DEECE66Dull);
  const std::uint64_t a = mix.Next();
  return Rng(a ^ (iteration * 0xD1B54A32D192ED03ull + 0x2545F4914F6CDD1Dull));
}

// ---- the readers
// ---------------------------------------------------------------------------------

/// A reader: the loader the CLI calls for a kind of file, and the shipped files of that kind.
struct Reader {
  const char* kind;
  std::vector<std::string> seeds;  ///< relative to the repository
  /// Reads `mutant`, a mutant of `seed` (both paths in the work tree, in the same directory).
  std::function<void(const std::string& mutant, const std::string& seed)> read;
};

// What an accepted input is then run as (a short run: the model reader's values must also
// compute): a steady run of at most three cycles, or a transient of 30 ms after three cycles of
// thermodynamic settling. A diverged or implausible result is a reported outcome (exit 3 in the
// CLI); only an exception other than idisim::Error, a crash or a hang is a finding.
void ShortSteady(const io::LoadedModel& m) {
  engine::EngineModel model = m.model;
  model.config.numerics.max_cycles = std::min(model.config.numerics.max_cycles, 3);
  const engine::SteadyResult r = engine::RunSteady(model);
  (void)engine::PlausibilityViolation(r.summary);
}

void ShortTransient(io::LoadedScenario ls) {
  ls.scenario.max_time_s = std::min(ls.scenario.max_time_s, 0.03);
  ls.scenario.thermo_cycles_max = std::min(ls.scenario.thermo_cycles_max, 3);
  ls.scenario.dynamic_cycles = std::min(ls.scenario.dynamic_cycles, 1);
  transient::TransientOptions opt;
  opt.progress = false;
  if (!ls.model.hardware) return;  // the loader refuses a transient without hardware
  if (ls.multi_cylinder)
    (void)multicyl::RunMultiTransient(ls.model.model, *ls.model.hardware, ls.multi, ls.scenario,
                                      opt);
  else
    (void)transient::RunTransient(ls.model.model, *ls.model.hardware, ls.scenario, opt);
}

std::vector<std::string> Lines(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

std::vector<Reader> Readers() {
  std::vector<Reader> r;
  // simulate, bench, synthesize: LoadModel; the summary and calibrate write the model back.
  r.push_back({"model",
               {"models/ricardo-e6/engine.json", "models/di-example/engine.json",
                "models/tue-1d90/engine.json"},
               [](const std::string& mutant, const std::string&) {
                 const io::LoadedModel m = io::LoadModel(mutant);
                 (void)io::JsonDocumentText(io::ModelToJson(m));
                 ShortSteady(m);
               }});
  // --set: the overrides of a command line (one per line of the seed), on the E-6 model.
  r.push_back({"set",
               {"tests/fuzz/seeds/sets.txt"},
               [](const std::string& mutant, const std::string& seed) {
                 const fs::path model =
                     fs::path(seed).parent_path().parent_path().parent_path().parent_path() /
                     "models/ricardo-e6/engine.json";
                 const io::LoadedModel m = io::LoadModel(model.string(), Lines(mutant));
                 ShortSteady(m);
               }});
  // transient (through the scenario) and model-fields: the multi-cylinder model, then the
  // four-cylinder nominal scenario on it.
  r.push_back(
      {"multi-model",
       {"models/ricardo-e6-4cyl/engine.json"},
       [](const std::string& mutant, const std::string& seed) {
         io::LoadMultiModel(mutant);
         ShortTransient(io::LoadScenario(
             (fs::path(seed).parent_path() / "scenarios/nominal.json").string(), mutant, {}));
       }});
  // transient: the scenario and the model it names.
  r.push_back(
      {"scenario",
       {"models/ricardo-e6/scenarios/nominal.json", "models/ricardo-e6-4cyl/scenarios/nominal.json",
        "models/ricardo-e6-4cyl/scenarios/healthy_80_linear.json",
        "models/ricardo-e6-4cyl/scenarios/faulty_10btdc_100_rigid.json",
        "models/ricardo-e6-4cyl/scenarios/faulty_5atdc_80_linear.json"},
       [](const std::string& mutant, const std::string&) {
         ShortTransient(io::LoadScenario(mutant, "", {}));
       }});
  // calibrate: the recipe, then its model and measurement set.
  r.push_back({"recipe",
               {"calibration/ricardo-e6/steady.json", "calibration/tue-1d90/soi_sweep.json"},
               [](const std::string& mutant, const std::string&) {
                 const calibration::Recipe rc = io::LoadRecipe(mutant);
                 io::LoadModel(rc.model_path);
                 io::LoadMeasurementSet(rc.measurements_path);
               }});
  // fit-targets (fit-governor): the recipe, then its scenario or model.
  r.push_back({"target-recipe",
               {"calibration/ricardo-e6/governor.json", "calibration/ricardo-e6/published.json"},
               [](const std::string& mutant, const std::string&) {
                 const calibration::GovernorRecipe rec = io::LoadGovernorRecipe(mutant, {});
                 if (!rec.scenario.empty())
                   io::LoadScenario(rec.scenario, rec.model, rec.scenario_sets);
                 else
                   io::LoadModel(rec.model);
               }});
  // diagnose: the speed signal, then the four-cylinder engine at its mean speed (3 cycles) and
  // the model's speed at the signal's intervals.
  r.push_back({"speed-signal",
               {"models/ricardo-e6-4cyl/signals/cyl3_10btdc_60-2.csv",
                "models/ricardo-e6-4cyl/signals/healthy_60-2.csv"},
               [](const std::string& mutant, const std::string& seed) {
                 const calibration::SpeedSignal sig = io::LoadSpeedSignal(mutant);
                 const double w = sig.MeanSpeed();
                 if (!(w > 0 && std::isfinite(w)))
                   throw std::logic_error("accepted signal has mean speed " + std::to_string(w));
                 const io::LoadedMultiModel m = io::LoadMultiModel(
                     (fs::path(seed).parent_path().parent_path() / "engine.json").string());
                 multicyl::MultiCylinderEngine e(m.base.model, *m.base.hardware, m.config);
                 e.Initialize(w);
                 const auto ripple = multicyl::SteadySpeedRipple(&e, w, 25e-6, 3, 0.8);
                 for (std::size_t k = 0; k < sig.speed_rad_s.size(); ++k)
                   (void)ripple.MeanSpeed(sig.from_rad[k], sig.to_rad[k]);
               }});
  // study: the study file, then every run as the command loads it before the first starts.
  r.push_back({"study",
               {"models/ricardo-e6/studies/publication.json",
                "models/ricardo-e6-4cyl/studies/faulty_injector.json"},
               [](const std::string& mutant, const std::string&) {
                 const io::Study st = io::LoadStudy(mutant, io::StudyLoadOptions{});
                 // Its first run, short (the others differ from it only in values).
                 if (!st.runs.empty()) {
                   const io::StudyRun& run = st.runs.front();
                   if (st.kind == io::StudyRunKind::kTransient)
                     ShortTransient(
                         io::LoadScenario(run.scenario, run.model, run.sets, run.cylinder_model));
                   else
                     ShortSteady(io::LoadModel(run.model, run.sets));
                 }
                 for (const io::StudyRun& run : st.runs) {
                   if (st.kind == io::StudyRunKind::kTransient)
                     (void)io::ResolvedValues(
                         io::LoadScenario(run.scenario, run.model, run.sets, run.cylinder_model),
                         st.parameter_pointers);
                   else
                     (void)io::ResolvedValues(io::LoadModel(run.model, run.sets),
                                              st.parameter_pointers);
                 }
               }});
  // calibrate: the measurement set and every trace it names.
  r.push_back(
      {"measurement-set",
       {"measurements/ricardo-e6/set.json", "measurements/ricardo-e6/motored.set.json",
        "measurements/ricardo-e6/load15.set.json", "measurements/ricardo-e6/load100.set.json"},
       [](const std::string& mutant, const std::string&) { io::LoadMeasurementSet(mutant); }});
  // calibrate: a trace file, through the one-point set that names it (its /points/0/file set to
  // the mutant).
  r.push_back(
      {"trace",
       {"measurements/ricardo-e6/motored.csv", "measurements/ricardo-e6/load15.csv",
        "measurements/ricardo-e6/load100.csv"},
       [](const std::string& mutant, const std::string& seed) {
         const fs::path s(seed);
         const std::string set = (s.parent_path() / (s.stem().string() + ".set.json")).string();
         io::LoadMeasurementSet(set, {"/points/0/file=" + fs::path(mutant).filename().string()});
       }});
  return r;
}

// ---- mutations
// -----------------------------------------------------------------------------------

const std::vector<std::string> kJsonTokens = {
    "{",    "}",          "[",      "]",          "\"",          ",",           ":",
    "null", "true",       "false",  "1e999",      "-1e999",      "-0",          "0",
    "[]",   "{}",         "{\"\":", "[null]",     "\\",          "\\u0000",     "\"\\ud800\"",
    "\xff", "\xc3\x28",   "\xc0",   "1e-400",     "/*",          "\n",          "\"\":0,",
    "NaN",  "Infinity",   "-",      "1.",         "01",          "+1",          "\t",
    "\x00", "\"\xe2\x82", "e5",     "2147483648", "\"%PRE_P%\"", "\"\\u00e9\"", "1e308"};

const std::vector<std::string> kNumbers = {"1e999",
                                           "-1e999",
                                           "1e-400",
                                           "-0",
                                           "0",
                                           "-1",
                                           "1",
                                           "0.5",
                                           "1e308",
                                           "-1e308",
                                           "4.9e-324",
                                           "18446744073709551616",
                                           "18446744073709551615",
                                           "-9223372036854775809",
                                           "9223372036854775807",
                                           "2147483648",
                                           "-2147483649",
                                           "4294967296",
                                           "9007199254740993",
                                           "1e9",
                                           "-1e9",
                                           "123456789012345678901234567890",
                                           "1e-7",
                                           "0.0",
                                           "-0.0",
                                           "3",
                                           "100000",
                                           "65536"};

const std::vector<std::string> kStrings = {"\"\"",           "\"\\u0000\"",
                                           "\"\xff\xfe\"",   "\"\xc3\x28\"",
                                           "\"\xe2\x82\"",   "\"%PRE_P%\"",
                                           "\"%PRE_PMAX%\"", "\"..\"",
                                           "\".\"",          "\"/\"",
                                           "\"a\\nb\"",      "\"\\\"\"",
                                           "\"\xc3\xa9\"",   "\"nonexistent.json\"",
                                           "\"1\"",          "\"annand\"",
                                           "\"di\"",         "\"idi\"",
                                           "\"stacked\"",    "\"averaged\"",
                                           "\"gauge\"",      "\"absolute\"",
                                           "\"bar\"",        "\"kPa\"",
                                           "\"polytropic\""};

/// A scalar token of the text (a JSON number, string or literal; in a CSV, a number).
struct Token {
  std::size_t begin, end;
  bool is_string;
};

bool NumberChar(char c) {
  return (c >= '0' && c <= '9') || c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-';
}

std::vector<Token> ScalarTokens(const std::string& t) {
  std::vector<Token> out;
  const std::size_t n = t.size();
  std::size_t i = 0;
  while (i < n) {
    const char c = t[i];
    if (c == '"') {
      const std::size_t b = i++;
      while (i < n && t[i] != '"') i += t[i] == '\\' ? 2 : 1;
      i = std::min(n, i + 1);
      out.push_back({b, i, true});
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      const std::size_t b = i++;
      while (i < n && NumberChar(t[i])) ++i;
      out.push_back({b, i, false});
    } else if (t.compare(i, 4, "true") == 0 || t.compare(i, 4, "null") == 0) {
      out.push_back({i, i + 4, false});
      i += 4;
    } else if (t.compare(i, 5, "false") == 0) {
      out.push_back({i, i + 5, false});
      i += 5;
    } else {
      ++i;
    }
  }
  return out;
}

std::string DeepNesting(Rng& rng) {
  static const std::vector<std::size_t> depths = {3, 16, 128, 1000, 10000, 100000};
  const std::size_t d = rng.Pick(depths);
  switch (rng.Below(3)) {
    case 0:
      return std::string(d, '[') + "1" + std::string(d, ']');
    case 1: {
      std::string s;
      for (std::size_t k = 0; k < d; ++k) s += "{\"a\":";
      return s + "1" + std::string(d, '}');
    }
    default:  // unbalanced
      return std::string(d, rng.Chance(0.5) ? '[' : '{');
  }
}

/// A replacement for a scalar token: a string for a number and back, an edge-case number or
/// string, a structural token, deep nesting.
std::string Replacement(Rng& rng, const std::string& token, bool is_string) {
  switch (rng.Below(7)) {
    case 0:  // swap numbers for strings, strings for numbers
      if (!is_string) return "\"" + token + "\"";
      return token.size() >= 2 ? token.substr(1, token.size() - 2) : rng.Pick(kNumbers);
    case 1:
    case 2:
      return rng.Pick(kNumbers);
    case 3:
      return rng.Pick(kStrings);
    case 4:
      return rng.Pick(kJsonTokens);
    case 5:
      return DeepNesting(rng);
    default: {  // the number scaled or negated, or an empty value
      if (is_string) return "";
      const double v = std::strtod(token.c_str(), nullptr);
      static const std::vector<double> factors = {-1.0, 10.0, 1000.0, 1e-3, 1e6, 0.0, 1.5};
      std::ostringstream os;
      os.precision(17);
      os << v * rng.Pick(factors);
      return os.str();
    }
  }
}

/// Start offsets of the lines of `t`.
std::vector<std::size_t> LineStarts(const std::string& t) {
  std::vector<std::size_t> s = {0};
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] == '\n' && i + 1 < t.size()) s.push_back(i + 1);
  return s;
}

std::string LineAt(const std::string& t, const std::vector<std::size_t>& starts, std::size_t k) {
  const std::size_t b = starts[k];
  const std::size_t e = k + 1 < starts.size() ? starts[k + 1] : t.size();
  return t.substr(b, e - b);
}

/// One mutation of `t` (in place); returns its name, for the report.
std::string MutateOnce(Rng& rng, std::string& t) {
  const std::size_t n = t.size();
  auto pos = [&] { return rng.Below(t.size() + 1); };
  switch (rng.Below(14)) {
    case 0: {  // flip bits of a byte
      if (n == 0) return "flip (empty)";
      const std::size_t p = rng.Below(n);
      t[p] = static_cast<char>(t[p] ^ static_cast<char>(1u << rng.Below(8)));
      return "bit flip at " + std::to_string(p);
    }
    case 1: {  // a random byte
      if (n == 0) return "byte (empty)";
      const std::size_t p = rng.Below(n);
      t[p] = static_cast<char>(rng.Below(256));
      return "random byte at " + std::to_string(p);
    }
    case 2: {  // delete a range
      if (n == 0) return "delete (empty)";
      const std::size_t p = rng.Below(n);
      const std::size_t len = 1 + rng.Below(rng.Chance(0.8) ? 16 : std::max<std::size_t>(n / 8, 1));
      t.erase(p, len);
      return "delete " + std::to_string(len) + " bytes at " + std::to_string(p);
    }
    case 3: {  // insert random bytes
      const std::size_t p = pos();
      std::string ins(1 + rng.Below(8), '\0');
      for (char& c : ins) c = static_cast<char>(rng.Below(256));
      t.insert(p, ins);
      return "insert " + std::to_string(ins.size()) + " random bytes at " + std::to_string(p);
    }
    case 4: {  // insert a JSON token
      const std::size_t p = pos();
      t.insert(p, rng.Pick(kJsonTokens));
      return "insert token at " + std::to_string(p);
    }
    case 5: {  // deep nesting at a random place
      const std::size_t p = pos();
      t.insert(p, DeepNesting(rng));
      return "insert nesting at " + std::to_string(p);
    }
    case 6: {  // truncate
      const std::size_t p = rng.Below(n + 1);
      t.resize(p);
      return "truncate at " + std::to_string(p);
    }
    case 7: {  // duplicate a line (or a few) elsewhere
      const std::vector<std::size_t> starts = LineStarts(t);
      const std::size_t k = rng.Below(starts.size());
      std::string lines;
      const std::size_t count = 1 + rng.Below(3);
      for (std::size_t j = k; j < std::min(starts.size(), k + count); ++j)
        lines += LineAt(t, starts, j);
      const std::size_t at = rng.Chance(0.5) ? starts[k] : starts[rng.Below(starts.size())];
      t.insert(at, lines);
      return "duplicate line " + std::to_string(k + 1);
    }
    case 8: {  // delete a line
      const std::vector<std::size_t> starts = LineStarts(t);
      const std::size_t k = rng.Below(starts.size());
      t.erase(starts[k], LineAt(t, starts, k).size());
      return "delete line " + std::to_string(k + 1);
    }
    default: {  // 9-13: replace a scalar token (the most productive: the file stays JSON)
      const std::vector<Token> tokens = ScalarTokens(t);
      if (tokens.empty()) return "replace (no token)";
      const Token& tok = rng.Pick(tokens);
      const std::string old = t.substr(tok.begin, tok.end - tok.begin);
      t.replace(tok.begin, tok.end - tok.begin, Replacement(rng, old, tok.is_string));
      return "replace token at " + std::to_string(tok.begin);
    }
  }
}

/// The mutant of `original`: one to a few mutations, mostly one or two. Capped at 4 MB.
std::string Mutate(Rng& rng, const std::string& original, std::vector<std::string>* log) {
  std::string t = original;
  std::size_t count = 1;
  while (count < 8 && rng.Chance(0.4)) ++count;
  for (std::size_t k = 0; k < count; ++k) {
    const std::string what = MutateOnce(rng, t);
    if (log) log->push_back(what);
    if (t.size() > (4u << 20)) t.resize(4u << 20);
  }
  return t;
}

// ---- the run
// ---------------------------------------------------------------------------------------

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (!in) throw std::runtime_error("idisim_fuzz: cannot read " + path);
  return ss.str();
}

void WriteAll(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("idisim_fuzz: cannot write " + path);
}

/// Counters shared between the parent and the child that reads the mutants.
struct Shared {
  std::atomic<std::int64_t> current;     ///< iteration being read (-1: none)
  std::atomic<std::int64_t> started_ns;  ///< when it started (steady clock)
  std::atomic<std::int64_t> next;        ///< first iteration not yet done
  std::atomic<std::int64_t> accepted, rejected, failures;
};

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Options {
  std::uint64_t seed = 1;
  std::int64_t iterations = 1000;
  std::int64_t only = -1;
  std::string source = IDISIM_SOURCE_DIR;
  std::string work;
  std::string reader;  // only this kind
  double timeout_s = 60;
  std::int64_t max_failures = 20;
  bool keep = false;
  bool verbose = false;
};

class Fuzzer {
 public:
  explicit Fuzzer(const Options& o) : o_(o), readers_(Readers()) {
    if (!o.reader.empty()) {
      std::vector<Reader> chosen;
      for (const Reader& r : readers_)
        if (o.reader == r.kind) chosen.push_back(r);
      if (chosen.empty()) throw std::invalid_argument("unknown --reader '" + o.reader + "'");
      readers_ = chosen;
    }
  }

  /// Copies the seed folders into the work tree and reads every seed once as it is (a seed that
  /// does not read is a broken harness, not a finding).
  void Prepare() {
    work_ =
        o_.work.empty()
            ? (fs::temp_directory_path() / ("idisim_fuzz_" + std::to_string(::getpid()))).string()
            : o_.work;
    fs::remove_all(work_);
    fs::create_directories(work_);
    for (const char* d : {"models", "calibration", "measurements", "tests/fuzz/seeds"}) {
      fs::create_directories((fs::path(work_) / d).parent_path());
      fs::copy(fs::path(o_.source) / d, fs::path(work_) / d, fs::copy_options::recursive);
    }
    for (const Reader& r : readers_) {
      for (const std::string& s : r.seeds) {
        const std::string p = (fs::path(work_) / s).string();
        originals_[s] = ReadAll(p);
        if (std::string(r.kind) == "recipe" && s.find("tue-1d90") != std::string::npos)
          continue;  // its traces are in ../shared
        try {
          const std::string mutant = MutantPath(s);
          WriteAll(mutant, originals_[s]);
          r.read(mutant, p);
        } catch (const std::exception& e) {
          throw std::runtime_error(std::string("idisim_fuzz: the seed ") + s +
                                   " does not read as shipped: " + e.what());
        }
      }
    }
  }

  /// Where mutants of seed `s` are written: beside it, with its extension.
  std::string MutantPath(const std::string& s) const {
    const fs::path p = fs::path(work_) / s;
    return (p.parent_path() / ("fuzz-mutant" + p.extension().string())).string();
  }
  std::string KeptPath(const std::string& s, std::int64_t i) const {
    const fs::path p = fs::path(work_) / s;
    return (p.parent_path() / ("fuzz-fail-s" + std::to_string(o_.seed) + "-i" + std::to_string(i) +
                               "-" + p.filename().string()))
        .string();
  }

  struct Plan {
    const Reader* reader;
    std::string seed;
    std::string text;
    std::vector<std::string> log;
  };
  Plan Make(std::int64_t i) const {
    Rng rng = MutantRng(o_.seed, static_cast<std::uint64_t>(i));
    Plan p;
    p.reader = &readers_[static_cast<std::size_t>(i) % readers_.size()];
    p.seed = rng.Pick(p.reader->seeds);
    p.text = Mutate(rng, originals_.at(p.seed), &p.log);
    return p;
  }

  std::string Describe(std::int64_t i, const Plan& p) const {
    std::string m;
    for (const std::string& s : p.log) m += (m.empty() ? "" : "; ") + s;
    return "seed " + std::to_string(o_.seed) + ", iteration " + std::to_string(i) + " (" +
           p.reader->kind + " reader, mutant of " + p.seed + ": " + m + ")";
  }

  std::string Keep(std::int64_t i, const Plan& p) const {
    const std::string kept = KeptPath(p.seed, i);
    WriteAll(kept, p.text);
    return kept;
  }

  void ReportFailure(std::int64_t i, const Plan& p, const std::string& what) const {
    const std::string kept = Keep(i, p);
    std::fprintf(stderr,
                 "idisim_fuzz: FAILURE: %s\n  %s\n  mutant kept at %s\n  reproduce: idisim_fuzz "
                 "--seed %llu --only %lld%s%s\n",
                 what.c_str(), Describe(i, p).c_str(), kept.c_str(),
                 static_cast<unsigned long long>(o_.seed), static_cast<long long>(i),
                 o_.reader.empty() ? "" : " --reader ", o_.reader.c_str());
    std::fflush(stderr);
  }

  /// Reads mutant i. Returns 0 accepted, 1 rejected with idisim::Error, 2 failure (reported).
  int RunOne(std::int64_t i) const {
    const Plan p = Make(i);
    const std::string mutant = MutantPath(p.seed);
    WriteAll(mutant, p.text);
    std::string failure;
    int outcome = 0;
    try {
      p.reader->read(mutant, (fs::path(work_) / p.seed).string());
    } catch (const Error& e) {
      outcome = 1;
      if (o_.verbose) std::fprintf(stderr, "  %lld rejected: %s\n", (long long)i, e.what());
    } catch (const std::exception& e) {
      failure = std::string("exception ") + typeid(e).name() + " (not idisim::Error): " + e.what();
    } catch (...) {
      failure = "an exception of unknown type (not idisim::Error)";
    }
    if (!failure.empty()) {
      ReportFailure(i, p, failure);
      return 2;
    }
    if (o_.verbose && outcome == 0) std::fprintf(stderr, "  %lld accepted\n", (long long)i);
    return outcome;
  }

  /// The child: reads mutants from sh->next on, until the end or too many failures.
  [[noreturn]] void Child(Shared* sh) const {
    for (std::int64_t i = sh->next; i < o_.iterations; ++i) {
      sh->started_ns = NowNs();
      sh->current = i;
      const int r = RunOne(i);
      (r == 0 ? sh->accepted : r == 1 ? sh->rejected : sh->failures) += 1;
      sh->current = -1;
      sh->next = i + 1;
      if (sh->failures >= o_.max_failures) break;
    }
    std::fflush(stderr);
    std::exit(0);  // not _exit: LeakSanitizer checks at exit
  }

  /// Runs every mutant; returns the number of failures.
  std::int64_t Run() {
    void* mem =
        ::mmap(nullptr, sizeof(Shared), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (mem == MAP_FAILED) throw std::runtime_error("idisim_fuzz: mmap failed");
    Shared* sh = new (mem) Shared{};
    sh->current = -1;
    const std::int64_t t0 = NowNs();
    std::int64_t last_progress = t0;
    while (sh->next < o_.iterations && sh->failures < o_.max_failures) {
      std::fflush(stderr);
      const pid_t pid = ::fork();
      if (pid < 0) throw std::runtime_error("idisim_fuzz: fork failed");
      if (pid == 0) Child(sh);
      int status = 0;
      bool hung = false;
      for (;;) {
        const pid_t w = ::waitpid(pid, &status, WNOHANG);
        if (w == pid) break;
        const std::int64_t now = NowNs();
        if (sh->current >= 0 && static_cast<double>(now - sh->started_ns) > o_.timeout_s * 1e9) {
          ::kill(pid, SIGKILL);
          ::waitpid(pid, &status, 0);
          hung = true;
          break;
        }
        if (now - last_progress > 30'000'000'000) {
          last_progress = now;
          const double s = static_cast<double>(now - t0) * 1e-9;
          std::fprintf(stderr, "idisim_fuzz: %lld of %lld mutants, %.0f s, %.1f mutants/s\n",
                       static_cast<long long>(sh->next.load()),
                       static_cast<long long>(o_.iterations), s,
                       static_cast<double>(sh->next.load()) / s);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      const bool clean = !hung && WIFEXITED(status) && WEXITSTATUS(status) == 0;
      if (clean) continue;
      std::string what;
      if (hung)
        what = "no result after " + std::to_string(o_.timeout_s) + " s (killed)";
      else if (WIFSIGNALED(status))
        what = std::string("crash: signal ") + std::to_string(WTERMSIG(status)) + " (" +
               strsignal(WTERMSIG(status)) + ")";
      else
        what = "the reader process ended with exit status " + std::to_string(WEXITSTATUS(status)) +
               " (a sanitizer report above, or an exit from the library)";
      const std::int64_t i = sh->current;
      sh->failures += 1;
      if (i >= 0) {
        ReportFailure(i, Make(i), what);
        sh->current = -1;
        sh->next = i + 1;
      } else {
        std::fprintf(stderr,
                     "idisim_fuzz: FAILURE: %s after the last mutant (at exit: e.g. a leak found "
                     "by LeakSanitizer in mutants before %lld)\n",
                     what.c_str(), static_cast<long long>(sh->next.load()));
      }
    }
    const double s = static_cast<double>(NowNs() - t0) * 1e-9;
    const std::int64_t done = sh->accepted + sh->rejected + sh->failures;
    std::printf(
        "idisim_fuzz: seed %llu: %lld mutants over %zu readers in %.1f s (%.1f mutants/s): %lld "
        "accepted, %lld rejected with idisim::Error, %lld failures\n",
        static_cast<unsigned long long>(o_.seed), static_cast<long long>(done), readers_.size(), s,
        static_cast<double>(done) / s, static_cast<long long>(sh->accepted.load()),
        static_cast<long long>(sh->rejected.load()), static_cast<long long>(sh->failures.load()));
    const std::int64_t failures = sh->failures;
    sh->~Shared();
    ::munmap(mem, sizeof(Shared));
    return failures;
  }

  /// --only I: mutant I in this process (for a debugger), kept.
  int RunOnly(std::int64_t i) const {
    const Plan p = Make(i);
    std::printf("idisim_fuzz: %s\n  mutant kept at %s\n", Describe(i, p).c_str(),
                Keep(i, p).c_str());
    std::fflush(stdout);
    const int r = RunOne(i);
    std::printf("idisim_fuzz: %s\n", r == 0   ? "accepted"
                                     : r == 1 ? "rejected (idisim::Error)"
                                              : "FAILURE");
    return r == 2 ? 1 : 0;
  }

  void Cleanup(bool failed) const {
    if (failed || o_.keep || o_.only >= 0) {
      std::fprintf(stderr, "idisim_fuzz: work tree kept at %s\n", work_.c_str());
      return;
    }
    std::error_code ec;
    fs::remove_all(work_, ec);
  }

 private:
  Options o_;
  std::vector<Reader> readers_;
  std::string work_;
  std::map<std::string, std::string> originals_;
};

const char* kUsage =
    "usage: idisim_fuzz [--iterations N] [--seed S] [--only I] [--reader KIND] [--timeout SEC]\n"
    "                   [--max-failures N] [--source DIR] [--work DIR] [--keep] [--verbose]\n"
    "Mutates the shipped model, scenario, recipe, measurement-set and trace files and reads each\n"
    "mutant with the CLI's loader; anything but success or idisim::Error is a failure.\n"
    "Readers (KIND): model, set, multi-model, scenario, recipe, target-recipe, measurement-set,\n"
    "trace. Exit 0: no failure; 1: failures; 2: bad command line.\n";

bool ParseInt(const char* s, std::int64_t* v) {
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0' || x < 0) return false;
  *v = x;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    const bool has_value = k + 1 < argc;
    std::int64_t v = 0;
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (a == "--keep") {
      o.keep = true;
    } else if (a == "--verbose") {
      o.verbose = true;
    } else if (has_value && a == "--iterations" && ParseInt(argv[k + 1], &v)) {
      o.iterations = v;
      ++k;
    } else if (has_value && a == "--seed" && ParseInt(argv[k + 1], &v)) {
      o.seed = static_cast<std::uint64_t>(v);
      ++k;
    } else if (has_value && a == "--only" && ParseInt(argv[k + 1], &v)) {
      o.only = v;
      ++k;
    } else if (has_value && a == "--max-failures" && ParseInt(argv[k + 1], &v) && v > 0) {
      o.max_failures = v;
      ++k;
    } else if (has_value && a == "--timeout" && ParseInt(argv[k + 1], &v) && v > 0) {
      o.timeout_s = static_cast<double>(v);
      ++k;
    } else if (has_value && a == "--source") {
      o.source = argv[++k];
    } else if (has_value && a == "--work") {
      o.work = argv[++k];
    } else if (has_value && a == "--reader") {
      o.reader = argv[++k];
    } else {
      std::fprintf(stderr, "idisim_fuzz: bad argument '%s'\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  try {
    Fuzzer f(o);
    f.Prepare();
    if (o.only >= 0) {
      const int r = f.RunOnly(o.only);
      f.Cleanup(true);
      return r;
    }
    const std::int64_t failures = f.Run();
    f.Cleanup(failures > 0);
    return failures > 0 ? 1 : 0;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "idisim_fuzz: %s\n%s", e.what(), kUsage);
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
