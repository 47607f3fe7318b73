// `idisim study STUDY.json --out DIR [-j N]`: parametric studies, designs and ensembles
// (docs/studies.md). Every run is an ordinary `idisim transient` (or `simulate`) run in its own
// directory, called on one of this process's threads (or, with --isolate, a child process of the
// binary); the table, the plots and the ensemble statistics are made from what the runs wrote, so
// they are the same whatever -j, the MPI ranks, the isolation or a resume.
// SPDX-License-Identifier: MIT
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "cli/commands.h"
#include "cli/study_exec.h"
#include "core/console.h"
#include "core/errors.h"
#include "io/files.h"
#include "io/html_report.h"
#include "io/key_suggest.h"
#include "io/model_json.h"
#include "io/outputs.h"
#include "io/study_json.h"
#include "io/text.h"
#include "io/version.h"
#include "study/designs.h"

extern char** environ;

namespace idisim::cli {
namespace {

namespace fs = std::filesystem;
using io::Json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------------------------------------
// Children: spawned runs, and the signals that end them with the study.

constexpr int kMaxChildren = 1024;
std::atomic<pid_t> g_children[kMaxChildren];
std::atomic<int> g_next_slot{0};
struct sigaction g_previous[3];
const int kSignals[3] = {SIGINT, SIGTERM, SIGHUP};

extern "C" void ForwardSignal(int sig) {
  for (auto& c : g_children) {
    const pid_t p = c.load();
    if (p > 0) ::kill(p, SIGTERM);
  }
  for (int k = 0; k < 3; ++k)
    if (kSignals[k] == sig) {
      if (g_previous[k].sa_handler != SIG_DFL && g_previous[k].sa_handler != SIG_IGN &&
          !(g_previous[k].sa_flags & SA_SIGINFO)) {
        g_previous[k].sa_handler(sig);
      }
    }
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

void ArmForwarding() {
  for (int k = 0; k < 3; ++k) {
    struct sigaction sa {};
    sa.sa_handler = ForwardSignal;
    sigemptyset(&sa.sa_mask);
    ::sigaction(kSignals[k], &sa, &g_previous[k]);
  }
}

// Puts back the handlers ArmForwarding replaced when the study ends (a process that goes on, such
// as a Python session, keeps its own Ctrl-C handling).
struct ForwardingScope {
  bool armed = false;
  void Arm() {
    ArmForwarding();
    armed = true;
  }
  ~ForwardingScope() {  // unless the stage, released before, has put back its own already
    if (!armed) return;
    for (int k = 0; k < 3; ++k) {
      struct sigaction now {};
      ::sigaction(kSignals[k], nullptr, &now);
      if (now.sa_handler == ForwardSignal) ::sigaction(kSignals[k], &g_previous[k], nullptr);
    }
  }
};

std::string SelfExe() {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) throw Error("cannot find the idisim binary (/proc/self/exe)");
  buf[n] = '\0';
  return buf;
}

// Runs argv with stdin from /dev/null and stdout and stderr into `log`; returns the exit status
// (128 + signal if killed, -1 if it could not start).
int Spawn(const std::vector<std::string>& args, const std::string& log) {
  thread_local int slot = g_next_slot++ % kMaxChildren;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 2, 1);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  g_children[slot] = pid;
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  g_children[slot] = 0;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

// Runs one study run in this process, on the calling thread, as `idisim transient` (or `simulate`)
// would run it: its messages (and gnuplot's) into `log`, an input error as the command line's
// exit 2 with main()'s wording, any other exception as 70. Returns the exit status.
int RunHere(const std::function<int()>& command, const std::string& log) {
  std::FILE* f = std::fopen(log.c_str(), "w");
  if (!f) throw Error(log + ": cannot create the run's log: " + std::strerror(errno));
  std::setvbuf(f, nullptr, _IOLBF, BUFSIZ);  // whole lines before gnuplot appends its own
  int rc = 70;
  {
    const ConsoleScope scope(f, log);
    try {
      rc = command();
    } catch (const Error& e) {
      std::fprintf(f, "idisim: error: %s\n", e.what());
      rc = 2;
    } catch (const std::exception& e) {
      std::fprintf(f, "idisim: internal error: %s\n", e.what());
      rc = 70;
    }
  }
  if (std::fclose(f) != 0) throw Error(log + ": cannot write the run's log");
  return rc;
}

// ---------------------------------------------------------------------------------------------
// Small text helpers.

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::size_t a = 0;
  for (;;) {
    const std::size_t b = line.find(',', a);
    out.push_back(line.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return out;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t a = 0;
  while (a < text.size()) {
    std::size_t b = text.find('\n', a);
    if (b == std::string::npos) b = text.size();
    out.push_back(text.substr(a, b - a));
    a = b + 1;
  }
  return out;
}

// Selected columns of one of our CSV files (no quoted cells), as CSV text.
std::string SelectColumns(const std::string& csv, const std::vector<std::string>& wanted) {
  const std::vector<std::string> lines = Lines(csv);
  if (lines.empty()) return "";
  const std::vector<std::string> head = SplitCsvLine(lines[0]);
  std::vector<std::size_t> idx;
  std::string out;
  for (const auto& w : wanted) {
    const auto it = std::find(head.begin(), head.end(), w);
    if (it == head.end()) continue;
    idx.push_back(static_cast<std::size_t>(it - head.begin()));
    out += (out.empty() ? "" : ",") + w;
  }
  out += "\n";
  for (std::size_t l = 1; l < lines.size(); ++l) {
    if (lines[l].empty()) continue;
    const std::vector<std::string> cells = SplitCsvLine(lines[l]);
    for (std::size_t k = 0; k < idx.size(); ++k)
      out += (k ? "," : "") + (idx[k] < cells.size() ? cells[idx[k]] : std::string());
    out += "\n";
  }
  return out;
}

// A parsed compact trace: header and numeric columns.
struct Trace {
  std::vector<std::string> head;
  std::vector<std::vector<double>> col;  // col[k][row]
  std::vector<std::vector<std::string>> text;
};
Trace ParseTrace(const std::string& csv) {
  Trace t;
  const std::vector<std::string> lines = Lines(csv);
  if (lines.empty()) return t;
  t.head = SplitCsvLine(lines[0]);
  t.col.assign(t.head.size(), {});
  t.text.assign(t.head.size(), {});
  for (std::size_t l = 1; l < lines.size(); ++l) {
    if (lines[l].empty()) continue;
    const std::vector<std::string> cells = SplitCsvLine(lines[l]);
    for (std::size_t k = 0; k < t.head.size(); ++k) {
      const std::string c = k < cells.size() ? cells[k] : "";
      t.text[k].push_back(c);
      t.col[k].push_back(c.empty() ? kNaN : std::strtod(c.c_str(), nullptr));
    }
  }
  return t;
}

std::string CsvCell(const Json& v) {
  if (v.is_null()) return "";
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number()) return v.dump();
  std::string s = v.is_string() ? v.get<std::string>() : v.dump();
  if (s.find_first_of(",\"\n\r") == std::string::npos &&
      (s.empty() || (s.front() != ' ' && s.back() != ' ')))
    return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// A table of JSON cells: columns in order of first appearance.
struct Table {
  std::vector<std::string> columns;
  std::vector<std::map<std::string, Json>> rows;
  void Add(std::vector<std::pair<std::string, Json>> row) {
    std::map<std::string, Json> r;
    for (auto& [k, v] : row) {
      if (std::find(columns.begin(), columns.end(), k) == columns.end()) columns.push_back(k);
      r[k] = std::move(v);
    }
    rows.push_back(std::move(r));
  }
  const Json* Get(std::size_t row, const std::string& c) const {
    const auto it = rows[row].find(c);
    return it == rows[row].end() ? nullptr : &it->second;
  }
  std::string Csv() const {
    std::string s;
    for (std::size_t k = 0; k < columns.size(); ++k)
      s += (k ? "," : "") + CsvCell(Json(columns[k]));
    s += "\n";
    for (std::size_t r = 0; r < rows.size(); ++r) {
      for (std::size_t k = 0; k < columns.size(); ++k) {
        const Json* v = Get(r, columns[k]);
        s += (k ? "," : "") + (v ? CsvCell(*v) : std::string());
      }
      s += "\n";
    }
    return s;
  }
  Json Records() const {
    Json a = Json::array();
    for (std::size_t r = 0; r < rows.size(); ++r) {
      Json o = Json::object();
      for (const auto& c : columns) {
        const Json* v = Get(r, c);
        o[c] = v ? *v : Json(nullptr);
      }
      a.push_back(o);
    }
    return a;
  }
};

// The summary figures of a run (every scalar of summary.json, the per-cylinder finals as
// cyl<N>_<key>, the number of warnings), without the timing fields (which differ from run to
// run) and the definitions (text).
std::vector<std::pair<std::string, Json>> SummaryFigures(const Json& s) {
  static const std::set<std::string> kSkip = {"timing", "idisim_version", "git_revision",
                                              "integrator"};
  std::vector<std::pair<std::string, Json>> out;
  for (auto it = s.begin(); it != s.end(); ++it) {
    const std::string& k = it.key();
    const Json& v = it.value();
    if (kSkip.count(k) || (k.size() > 11 && k.substr(k.size() - 11) == "_definition")) continue;
    if (k == "warnings" && v.is_array()) {
      out.emplace_back("warnings_count", Json(v.size()));
      continue;
    }
    if (k == "cylinders" && v.is_array()) {
      for (std::size_t i = 0; i < v.size(); ++i)
        for (auto c = v[i].begin(); c != v[i].end(); ++c)
          if (c.key() != "cylinder" && !c.value().is_structured())
            out.emplace_back("cyl" + std::to_string(i + 1) + "_" + c.key(), c.value());
      continue;
    }
    if (v.is_structured()) continue;
    out.emplace_back(k, v);
  }
  return out;
}

std::string Tail(const std::string& text, std::size_t lines) {
  std::vector<std::string> l = Lines(text);
  std::string out;
  for (std::size_t k = l.size() > lines ? l.size() - lines : 0; k < l.size(); ++k)
    out += (out.empty() ? "" : " | ") + l[k];
  return out;
}

std::string SafeColumn(const std::string& s) {
  std::string o;
  for (char c : s) o += (c == ',' || c == '"' || c == '\n' || c == '\r') ? '_' : c;
  return o;
}

// ---------------------------------------------------------------------------------------------
// Plots and ensemble outputs (rank 0, into the stage).

struct Outputs {
  std::string dir;  // stage directory with '/'
  std::vector<std::string> files;
  std::vector<std::pair<int, std::string>> owned;  // (design index, file)
  int current = -1;                                // the design being written
  bool plots = true;
  struct PlotJob {
    std::string sub, gp, script, png;
    int owner;
  };
  std::vector<PlotJob> queued;
  void Write(const std::string& name, const std::string& content) {
    io::WriteFileAtomic(dir + name, content);
    files.push_back(name);
    owned.emplace_back(current, name);
  }
  // The script now; the picture by RunPlots, on several threads.
  void Plot(const std::string& sub, const std::string& gp, const std::string& script,
            const std::string& png) {
    io::WriteFileAtomic(dir + sub + gp, script);
    files.push_back(sub + gp);
    owned.emplace_back(current, sub + gp);
    if (plots) queued.push_back({sub, gp, script, png, current});
  }
  void RunPlots(int jobs) {
    std::vector<std::string> warnings(queued.size());
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> threads;
    for (int k = 0; k < std::max(1, std::min<int>(jobs, static_cast<int>(queued.size()))); ++k)
      threads.emplace_back([&] {
        for (std::size_t i = next++; i < queued.size(); i = next++)
          warnings[i] =
              io::WritePlot(dir + queued[i].sub, queued[i].gp, queued[i].script, queued[i].png);
      });
    for (auto& t : threads) t.join();
    for (std::size_t i = 0; i < queued.size(); ++i) {
      if (warnings[i].empty()) {
        files.push_back(queued[i].sub + queued[i].png);
        owned.emplace_back(queued[i].owner, queued[i].sub + queued[i].png);
      } else {
        std::fprintf(stderr, "idisim study: warning: plot skipped: %s\n", warnings[i].c_str());
      }
    }
    queued.clear();
  }
};

const char* kPlotHead =
    "set datafile separator ','\nset terminal pngcairo size 1200,%H% noenhanced\n"
    "set output '%PNG%'\n";

std::string PlotHead(const std::string& png, int height) {
  return io::FillTemplate(kPlotHead, {{"%H%", std::to_string(height)}, {"%PNG%", png}});
}

// Overlay of the traces and KPI-against-parameter plot of one sweep.
void SweepOutputs(const io::Study& st, const io::StudyDesign& d, const std::vector<RunRecord>& recs,
                  const Table& table, const std::vector<std::size_t>& table_row, Outputs* out) {
  const bool tr = st.kind == io::StudyRunKind::kTransient;
  // Traces side by side: per run its x and y columns (runs differ in length).
  std::vector<Trace> traces;
  std::vector<std::string> labels;
  std::size_t rows = 0;
  std::map<std::string, int> seen;  // column names unique (the plot script names them)
  for (std::size_t k : d.runs) {
    traces.push_back(recs[k].complete ? ParseTrace(recs[k].trace) : Trace{});
    labels.push_back(io::UniqueName(SafeColumn(st.runs[k].label), &seen));
    if (!traces.back().col.empty()) rows = std::max(rows, traces.back().col[0].size());
  }
  std::string head;
  std::vector<std::string> cols = tr ? std::vector<std::string>{"cycle", "speed_rpm", "fuel"}
                                     : std::vector<std::string>{"theta_deg", "p_main_bar"};
  std::string fuel_name = "fuel_mg";
  for (const auto& t : traces)
    if (t.head.size() == 3) fuel_name = t.head[2];
  for (std::size_t r = 0; r < traces.size(); ++r)
    for (std::size_t c = 0; c < cols.size(); ++c)
      head += std::string(head.empty() ? "" : ",") + labels[r] + "_" +
              (tr && c == 2 ? fuel_name : cols[c]);
  std::string csv = head + "\n";
  for (std::size_t i = 0; i < rows; ++i) {
    std::string line;
    for (std::size_t r = 0; r < traces.size(); ++r)
      for (std::size_t c = 0; c < cols.size(); ++c) {
        const Trace& t = traces[r];
        const std::string cell = c < t.text.size() && i < t.text[c].size() ? t.text[c][i] : "";
        line += std::string((r == 0 && c == 0) ? "" : ",") + cell;
      }
    csv += line + "\n";
  }
  const std::string base = d.name;
  out->Write("plots/" + base + "_traces.csv", csv);
  const std::string title =
      st.name + ": " + d.name + " (" + d.pointers[0] +
      (d.pointers.size() > 1
           ? " and " + std::to_string(d.pointers.size() - 1) + " more moved together"
           : "") +
      ")";
  std::string gp = "# gnuplot script written by idisim study; data: " + base + "_traces.csv\n" +
                   PlotHead(base + "_overlay.png", tr ? 900 : 600) + "set multiplot layout " +
                   (tr ? "2" : "1") + ",1 title " + io::GnuplotQuoted(title) +
                   "\nset grid\nset key outside right\n";
  // Each run's columns by name: its x column and its column `ycol` of `cols`.
  auto column = [&](std::size_t r, std::size_t c) {
    return io::GnuplotQuoted(labels[r] + "_" + (tr && c == 2 ? fuel_name : cols[c]));
  };
  auto curves = [&](int ycol) {
    std::string s = "plot ";
    for (std::size_t r = 0; r < traces.size(); ++r)
      s += std::string(r ? ", " : "") + "'" + base + "_traces.csv' using " + column(r, 0) + ":" +
           column(r, static_cast<std::size_t>(ycol)) + " with lines lw 2 title " +
           io::GnuplotQuoted(st.runs[d.runs[r]].label);
    return s + "\n";
  };
  if (tr) {
    gp += "set xlabel 'cycle (0 = load change)'\nset ylabel 'speed [rpm]'\n" + curves(1);
    gp += std::string("set ylabel '") +
          (fuel_name == "total_fuel_mg" ? "fuel, all cylinders [mg/cycle]" : "fuel [mg/cycle]") +
          "'\n" + curves(2);
  } else {
    gp +=
        "set xrange [-90:120]\nset xlabel 'crank angle [deg], 0 = firing TDC'\n"
        "set ylabel 'main-chamber pressure [bar]'\n" +
        curves(1);
  }
  gp += "unset multiplot\n";
  out->Plot("plots/", base + "_overlay.gp", gp, base + "_overlay.png");

  // KPI against the (first) parameter.
  const std::vector<std::string> kpis =
      tr ? std::vector<std::string>{"speed_droop_pct", "recovery_period_s", "min_speed_rpm",
                                    "min_speed_cycle", "equilibrium_cycle", "final_fuel_mg"}
         : std::vector<std::string>{"imep_net_bar", "pmax_main_bar", "ca50_deg", "bsfc_g_kwh"};
  bool numeric = true;
  for (std::size_t k : d.runs) numeric = numeric && st.runs[k].parameters[0].second.is_number();
  Table kt;
  for (std::size_t r = 0; r < d.runs.size(); ++r) {
    const io::StudyRun& run = st.runs[d.runs[r]];
    std::vector<std::pair<std::string, Json>> row;
    row.emplace_back("run", Json(run.name));
    row.emplace_back("label", Json(run.label));
    row.emplace_back(d.pointers[0], numeric ? run.parameters[0].second : Json(r));
    for (const auto& k : kpis) {
      const Json* v = table.Get(table_row[d.runs[r]], k);
      row.emplace_back(k, v ? *v : Json(nullptr));
    }
    kt.Add(row);
  }
  out->Write("plots/" + base + "_kpi.csv", kt.Csv());
  // Columns by name: the parameter, the first two figures, the runs' labels as tics.
  const std::string xt = numeric ? "" : ":xtic(stringcolumn('label'))";
  std::string kg = "# gnuplot script written by idisim study; data: " + base + "_kpi.csv\n" +
                   PlotHead(base + "_kpi.png", 500) + "set multiplot layout 1,2 title " +
                   io::GnuplotQuoted(title) + "\nset grid\nset key off\nset xlabel " +
                   io::GnuplotQuoted(d.pointers[0]) + "\n";
  if (!numeric) kg += "set xrange [-0.5:" + std::to_string(d.runs.size()) + "-0.5]\n";
  const char* ylabels[2][2] = {{"speed droop [%]", "recovery period [s]"},
                               {"IMEP net [bar]", "p_max main chamber [bar]"}};
  for (int p = 0; p < 2; ++p)
    kg += std::string("set ylabel '") + ylabels[tr ? 0 : 1][p] + "'\nplot '" + base +
          "_kpi.csv' using " + io::GnuplotQuoted(d.pointers[0]) + ":" +
          io::GnuplotQuoted(kpis[static_cast<std::size_t>(p)]) + xt +
          " with linespoints lw 2 pt 7 ps 1.2\n";
  kg += "unset multiplot\n";
  out->Plot("plots/", base + "_kpi.gp", kg, base + "_kpi.png");
}

// ensembles/<design>_draws.csv: the parameter values of every sample.
void WriteDraws(const io::Study& st, const io::StudyDesign& d,
                const std::vector<std::size_t>& samples, Outputs* out) {
  const io::EnsembleSpec& e = d.ensemble;
  const std::size_t np = e.parameters.size();
  std::vector<std::string> head{"sample", "run"};
  for (const auto& p : e.parameters) head.push_back(p.name);
  Table t;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    std::vector<std::pair<std::string, Json>> row{{"sample", Json(i + 1)},
                                                  {"run", Json(st.runs[samples[i]].name)}};
    for (std::size_t q = 0; q < np; ++q)
      row.emplace_back(e.parameters[q].name, Json(e.draws[i][q]));
    t.Add(row);
  }
  if (samples.empty()) t.columns = head;
  out->Write("ensembles/" + d.name + "_draws.csv", t.Csv());
}

// ensembles/<design>_kpis.csv and the kpis of <design>.json: each numeric figure of the runs'
// summaries over the samples (Monte Carlo) and, if asked, linearised.
Json EnsembleKpis(const io::Study& st, const io::StudyDesign& d, const std::vector<RunRecord>& recs,
                  const Table& table, const std::vector<std::size_t>& table_row,
                  std::size_t nominal, const std::vector<std::size_t>& samples,
                  const std::vector<std::array<std::size_t, 2>>& fd, Outputs* out) {
  const io::EnsembleSpec& e = d.ensemble;
  const std::size_t np = e.parameters.size();
  // KPIs: the numeric figures of the nominal run's summary.
  std::vector<std::string> kpis;
  for (const auto& c : table.columns) {
    if (std::find(st.parameter_pointers.begin(), st.parameter_pointers.end(), c) !=
        st.parameter_pointers.end())
      continue;
    if (c == "exit_code" || c == "warnings_count") continue;
    bool num = false;
    for (std::size_t k : d.runs) {
      const Json* v = table.Get(table_row[k], c);
      if (v && v->is_number() && !v->is_boolean()) num = true;
      if (v && (v->is_string() || v->is_boolean())) {
        num = false;
        break;
      }
    }
    if (num) kpis.push_back(c);
  }
  auto value = [&](std::size_t run, const std::string& c) {
    if (run == SIZE_MAX || !recs[run].complete) return kNaN;
    const Json* v = table.Get(table_row[run], c);
    return v && v->is_number() ? v->get<double>() : kNaN;
  };
  Json kj = Json::array();
  Table kt;
  const double z95 = study::NormalQuantile(0.95);
  for (const auto& c : kpis) {
    std::vector<double> v;
    for (std::size_t k : samples) v.push_back(value(k, c));
    const study::SampleStats s = study::Describe(v);
    Json o;
    o["kpi"] = c;
    o["nominal"] = io::NumberOrNull(value(nominal, c));
    Json mc;
    mc["n"] = s.n;
    mc["missing"] = s.missing;
    mc["mean"] = io::NumberOrNull(s.mean);
    mc["std"] = io::NumberOrNull(s.std);
    mc["q05"] = io::NumberOrNull(s.q05);
    mc["q50"] = io::NumberOrNull(s.q50);
    mc["q95"] = io::NumberOrNull(s.q95);
    mc["min"] = io::NumberOrNull(s.min);
    mc["max"] = io::NumberOrNull(s.max);
    o["monte_carlo"] = mc;
    double lin_std = kNaN;
    if (e.linearised) {
      std::vector<double> g(np);
      Json sens = Json::object();
      bool ok = true;
      for (std::size_t q = 0; q < np; ++q) {
        const double h = e.fd_step_sigma * e.parameters[q].sigma;
        g[q] = h > 0 ? (value(fd[q][0], c) - value(fd[q][1], c)) / (2 * h) : 0.0;
        ok = ok && std::isfinite(g[q]);
        sens[e.parameters[q].name] = io::NumberOrNull(g[q]);
      }
      if (ok) lin_std = std::sqrt(std::max(0.0, study::LinearisedVariance(g, e.covariance)));
      Json lj;
      lj["std"] = io::NumberOrNull(lin_std);
      lj["q05"] = io::NumberOrNull(value(nominal, c) - z95 * lin_std);
      lj["q95"] = io::NumberOrNull(value(nominal, c) + z95 * lin_std);
      lj["sensitivities"] = sens;
      o["linearised"] = lj;
    }
    kj.push_back(o);
    std::vector<std::pair<std::string, Json>> row{{"kpi", Json(c)},
                                                  {"nominal", io::NumberOrNull(value(nominal, c))},
                                                  {"mc_n", Json(s.n)},
                                                  {"mc_mean", io::NumberOrNull(s.mean)},
                                                  {"mc_std", io::NumberOrNull(s.std)},
                                                  {"mc_q05", io::NumberOrNull(s.q05)},
                                                  {"mc_q50", io::NumberOrNull(s.q50)},
                                                  {"mc_q95", io::NumberOrNull(s.q95)}};
    if (e.linearised) {
      row.emplace_back("lin_std", io::NumberOrNull(lin_std));
      row.emplace_back("lin_q05", io::NumberOrNull(value(nominal, c) - z95 * lin_std));
      row.emplace_back("lin_q95", io::NumberOrNull(value(nominal, c) + z95 * lin_std));
    }
    kt.Add(row);
  }
  out->Write("ensembles/" + d.name + "_kpis.csv", kt.Csv());
  return kj;
}

// ensembles/<design>.json: how the ensemble was drawn and its KPIs.
Json EnsembleJson(const io::StudyDesign& d, int failed, const Json& kj) {
  const io::EnsembleSpec& e = d.ensemble;
  Json j;
  j["design"] = d.name;
  j["from"] = e.from;
  j["from_sha256"] = io::Sha256File(e.from);
  j["covariance_source"] = e.covariance_source;
  j["samples"] = e.samples;
  j["seed"] = e.seed;
  j["distribution"] = "multivariate normal N(fitted values, covariance), file units";
  j["factorization"] = e.factorization;
  Json ps = Json::array();
  for (const auto& p : e.parameters)
    ps.push_back(
        {{"name", p.name}, {"pointers", p.pointers}, {"value", p.value}, {"sigma", p.sigma}});
  j["parameters"] = ps;
  j["covariance"] = e.covariance;
  j["not_drawn"] = e.notes;
  j["runs_failed"] = failed;
  j["quantile_definition"] =
      "linear interpolation between order statistics at p (n - 1) (numpy's default); statistics "
      "over the samples whose figure is defined (n), missing = samples without it";
  if (e.linearised) {
    j["fd_step_sigma"] = e.fd_step_sigma;
    j["linearised_definition"] =
        "central differences g_i = (y(theta + h_i e_i) - y(theta - h_i e_i)) / (2 h_i), h_i = "
        "fd_step_sigma sigma_i; std = sqrt(g^T Sigma g); q05/q95 = nominal -/+ 1.6449 std (normal)";
  }
  j["kpis"] = kj;
  return j;
}

// plots/<design>_band.csv, .gp, .png: the 5-95 % band of the samples' speed and fuel per cycle,
// their median and the nominal run (transients).
void EnsembleBand(const io::Study& st, const io::StudyDesign& d, const std::vector<RunRecord>& recs,
                  std::size_t nominal, const std::vector<std::size_t>& samples, Outputs* out) {
  // The band of the per-cycle traces (transients).
  struct Series {
    std::vector<double> cycle, speed, fuel;
  };
  auto series = [&](std::size_t k) {
    Series s;
    if (!recs[k].complete) return s;
    const Trace t = ParseTrace(recs[k].trace);
    if (t.col.size() < 3) return s;
    s.cycle = t.col[0];
    s.speed = t.col[1];
    s.fuel = t.col[2];
    return s;
  };
  const Series nom = series(nominal);
  std::vector<Series> ss;
  for (std::size_t k : samples) {
    Series s = series(k);
    if (!s.cycle.empty()) ss.push_back(std::move(s));
  }
  double c_lo = 1e300, c_hi = -1e300;
  for (const Series* s : {&nom}) {
    if (s->cycle.empty()) continue;
    c_lo = std::min(c_lo, s->cycle.front());
    c_hi = std::max(c_hi, s->cycle.back());
  }
  for (const auto& s : ss) {
    c_lo = std::min(c_lo, s.cycle.front());
    c_hi = std::max(c_hi, s.cycle.back());
  }
  if (c_lo > c_hi) return;
  // A run's value at a cycle; after its last cycle (it has stopped) its last value.
  auto at = [](const Series& s, const std::vector<double>& y, double c) {
    if (s.cycle.empty()) return kNaN;
    if (c <= s.cycle.front()) return y.front();
    if (c >= s.cycle.back()) return y.back();
    const std::size_t i = static_cast<std::size_t>(
        std::lower_bound(s.cycle.begin(), s.cycle.end(), c) - s.cycle.begin());
    return y[i];
  };
  io::CsvTable band({"cycle", "speed_q05_rpm", "speed_q50_rpm", "speed_q95_rpm",
                     "speed_nominal_rpm", "fuel_q05_mg", "fuel_q50_mg", "fuel_q95_mg",
                     "fuel_nominal_mg"});
  for (double c = c_lo; c <= c_hi; c += 1) {
    std::vector<double> sp, fu;
    for (const auto& s : ss) {
      sp.push_back(at(s, s.speed, c));
      fu.push_back(at(s, s.fuel, c));
    }
    const study::SampleStats a = study::Describe(sp), b = study::Describe(fu);
    band.AddRow(
        {c, a.q05, a.q50, a.q95, at(nom, nom.speed, c), b.q05, b.q50, b.q95, at(nom, nom.fuel, c)});
  }
  out->Write("plots/" + d.name + "_band.csv", band.ToString());
  const std::string title = st.name + ": " + d.name + ", " + std::to_string(ss.size()) +
                            " draws of the calibrated parameters (5-95 % band, median, nominal)";
  std::string gp = "# gnuplot script written by idisim study; data: " + d.name + "_band.csv\n" +
                   PlotHead(d.name + "_band.png", 900) + "set multiplot layout 2,2 title " +
                   io::GnuplotQuoted(title) +
                   "\nset grid\nset key top right\nset xlabel 'cycle (0 = load change)'\n"
                   "set style fill transparent solid 0.3 noborder\n";
  const std::string f = "'" + d.name + "_band.csv'";
  // Left the traces, right their deviation from the nominal run (a narrow band shows there).
  // Columns of a quantity q by name: q_q05, q_q50, q_q95, q_nominal (with its unit).
  const auto panels = [&](const std::string& what, const std::string& q, const std::string& unit,
                          const std::string& colour) {
    const std::string lc = " lc rgb '" + colour + "' title ";
    const auto c = [&](const char* k) { return "\"" + q + "_" + k + "_" + unit + "\""; };
    return "set ylabel '" + what + "'\nplot " + f + " using \"cycle\":" + c("q05") + ":" +
           c("q95") + " with filledcurves" + lc + "'5-95 %', " + f +
           " using \"cycle\":" + c("q50") + " with lines lw 2" + lc + "'median', " + f +
           " using \"cycle\":" + c("nominal") +
           " with lines lw 2 dt 2 lc rgb 'black' title 'nominal'\n";
  };
  const auto deviation = [&](const std::string& what, const std::string& q, const std::string& unit,
                             const std::string& colour) {
    const std::string lc = " lc rgb '" + colour + "' title ";
    const auto dev = [&](const char* k) {
      return "(column(\"" + q + "_" + k + "_" + unit + "\")-column(\"" + q + "_nominal_" + unit +
             "\"))";
    };
    return "set ylabel '" + what + "'\nplot " + f + " using \"cycle\":" + dev("q05") + ":" +
           dev("q95") + " with filledcurves" + lc + "'5-95 %', " + f +
           " using \"cycle\":" + dev("q50") + " with lines lw 2" + lc + "'median'\n";
  };
  gp += panels("speed [rpm]", "speed", "rpm", "#4477aa");
  gp += deviation("speed - nominal [rpm]", "speed", "rpm", "#4477aa");
  gp += "set key bottom right\n" + panels("fuel [mg/cycle]", "fuel", "mg", "#cc6677");
  gp += "set key top right\n" + deviation("fuel - nominal [mg/cycle]", "fuel", "mg", "#cc6677");
  gp += "unset multiplot\n";
  out->Plot("plots/", d.name + "_band.gp", gp, d.name + "_band.png");
}

// Statistics, draws and the band of one ensemble.
void EnsembleOutputs(const io::Study& st, const io::StudyDesign& d,
                     const std::vector<RunRecord>& recs, const Table& table,
                     const std::vector<std::size_t>& table_row, Outputs* out) {
  const io::EnsembleSpec& e = d.ensemble;
  const std::size_t np = e.parameters.size();
  std::size_t nominal = 0;
  std::vector<std::size_t> samples;
  std::vector<std::array<std::size_t, 2>> fd(np, {SIZE_MAX, SIZE_MAX});
  for (std::size_t k : d.runs) {
    const io::StudyRun& r = st.runs[k];
    if (r.role == "nominal") nominal = k;
    if (r.role == "sample") samples.push_back(k);
    if (r.role == "fd_plus") fd[r.index][0] = k;
    if (r.role == "fd_minus") fd[r.index][1] = k;
  }
  WriteDraws(st, d, samples, out);
  const Json kj = EnsembleKpis(st, d, recs, table, table_row, nominal, samples, fd, out);
  int failed = 0;
  for (std::size_t k : d.runs) failed += recs[k].complete ? 0 : 1;
  out->Write("ensembles/" + d.name + ".json", EnsembleJson(d, failed, kj).dump(2) + "\n");
  if (st.kind == io::StudyRunKind::kTransient) EnsembleBand(st, d, recs, nominal, samples, out);
}

// ---------------------------------------------------------------------------------------------
// One run.

struct RunPlan {
  std::string hash;  // of the inputs
  Json hash_inputs;  // what went into it
  Json values;       // the table's parameter values (array by study.parameter_pointers)
};

// The page's key figures: each ensemble's spread of the figures.
void EnsembleFiguresSection(const io::Study& st, const std::string& dir, io::HtmlReport* h) {
  using io::CellText;
  std::vector<std::vector<std::string>> rows;
  h->Heading("Key figures");
  for (const auto& d : st.designs) {
    if (d.kind != "ensemble") continue;
    const std::string path = dir + "ensembles/" + d.name + ".json";
    if (!fs::is_regular_file(path)) continue;
    const Json e = Json::parse(io::ReadFileToString(path));
    if (!e.contains("kpis") || !e["kpis"].is_array()) continue;
    // Per figure: the nominal run, the Monte Carlo statistics, the linearised estimate.
    const std::vector<std::string> head{"figure",
                                        "nominal",
                                        "n",
                                        "mean",
                                        "std",
                                        "q05",
                                        "q50",
                                        "q95",
                                        "min",
                                        "max",
                                        "linearised std",
                                        "linearised q05",
                                        "linearised q95"};
    rows.clear();
    for (const auto& k : e["kpis"]) {
      const Json mc = k.value("monte_carlo", Json::object());
      const Json lin = k.value("linearised", Json::object());
      auto cell = [](const Json& obj, const char* key) {
        return obj.is_object() && obj.contains(key) ? CellText(obj[key]) : std::string();
      };
      rows.push_back({CellText(k.value("kpi", Json())), cell(k, "nominal"), cell(mc, "n"),
                      cell(mc, "mean"), cell(mc, "std"), cell(mc, "q05"), cell(mc, "q50"),
                      cell(mc, "q95"), cell(mc, "min"), cell(mc, "max"), cell(lin, "std"),
                      cell(lin, "q05"), cell(lin, "q95")});
    }
    h->Table(head, rows, "ensemble " + d.name + ": spread of the figures");
  }
}

// The page's table of the runs (the key columns of results.csv, the first 200 runs).
void RunsSection(const io::Study& st, const Table& table, io::HtmlReport* h) {
  using io::CellText;
  std::vector<std::vector<std::string>> rows;
  const bool transient = st.kind == io::StudyRunKind::kTransient;
  std::vector<std::string> cols{"design", "run", "run_status"};
  for (const auto& p : st.parameter_pointers) cols.push_back(p);
  for (const char* k :
       transient ? std::vector<const char*>{"speed_droop_pct", "min_speed_rpm", "final_speed_rpm",
                                            "final_fuel_mg", "recovery_period_s", "stalled",
                                            "within_windows"}
                 : std::vector<const char*>{"imep_net_bar", "pmax_main_bar", "ca50_deg",
                                            "indicated_efficiency", "bsfc_g_kwh"})
    if (std::find(table.columns.begin(), table.columns.end(), k) != table.columns.end())
      cols.push_back(k);
  constexpr std::size_t kMaxRows = 200;
  for (std::size_t r = 0; r < table.rows.size() && r < kMaxRows; ++r) {
    std::vector<std::string> row;
    for (const auto& c : cols) {
      const Json* v = table.Get(r, c);
      row.push_back(v ? CellText(*v) : "");
    }
    rows.push_back(row);
  }
  h->Table(cols, rows, "runs (every column in results.csv)");
  if (table.rows.size() > kMaxRows)
    h->Note("the first " + std::to_string(kMaxRows) + " of " + std::to_string(table.rows.size()) +
            " runs; results.csv has them all");
}

// report.html of a study: the inputs, the counts, the failures, the table (its key columns) and
// every picture the study drew.
std::string StudyHtml(const io::Study& st, const StudyArgs& o, const Json& sj, const Table& table,
                      const std::string& dir, const std::vector<std::string>& files,
                      bool plots_flag) {
  using io::CellText;
  io::HtmlReport h("idisim study: " + st.name);
  const int failed = sj["runs_failed"].get<int>();
  h.Status(failed > 0
               ? std::to_string(failed) + " of " + std::to_string(st.runs.size()) + " runs failed"
               : "all " + std::to_string(st.runs.size()) + " runs complete",
           failed == 0);
  if (!st.description.empty()) h.Paragraph(st.description);
  h.Heading("Inputs");
  std::vector<io::HtmlReport::KeyValue> kv{{"study", st.name},
                                           {"kind", sj["kind"].get<std::string>()},
                                           {"runs", std::to_string(st.runs.size())},
                                           {"runs resumed", CellText(sj["runs_resumed"])},
                                           {"designs", std::to_string(st.designs.size())}};
  for (const auto& b : io::BuildRows()) kv.push_back(b);
  h.KeyValues(kv);
  // The study file and every scenario and model file its runs read (--model and
  // --cylinder-model among them).
  std::vector<io::InputFile> inputs{{"study", o.study, sj["study_sha256"].get<std::string>()}};
  std::set<std::string> seen;
  for (const auto& r : st.runs)
    for (const auto& [role, path] :
         {std::pair<const char*, const std::string*>{"scenario", &r.scenario},
          {"model", &r.model},
          {"cylinder model", &r.cylinder_model}})
      if (!path->empty() && seen.insert(*path).second)
        inputs.push_back({role, *path, io::Sha256File(*path)});
  h.Inputs(inputs);
  std::vector<std::vector<std::string>> rows;
  for (const auto& d : sj["designs"])
    rows.push_back({CellText(d["name"]), CellText(d["kind"]), CellText(d["runs"])});
  h.Table({"design", "kind", "runs"}, rows, "designs");
  if (failed > 0) {
    h.Heading("Failed runs");
    rows.clear();
    for (const auto& f : sj["failures"])
      rows.push_back({CellText(f["run"]), CellText(f["exit_code"]), CellText(f["error"])});
    h.Table({"run", "exit code", "error"}, rows);
  }
  h.Heading("Warnings");
  {
    std::vector<std::string> warnings;
    for (const auto& w : sj["warnings"]) warnings.push_back(w.get<std::string>());
    // The runs' own warnings are counted per run in the table (warnings_count).
    int runs_warned = 0;
    for (const auto& row : table.rows)
      for (const auto& [k, v] : row)
        if (k == "warnings_count" && v.is_number() && v.get<double>() > 0) ++runs_warned;
    if (runs_warned > 0)
      warnings.push_back(std::to_string(runs_warned) +
                         " run(s) warned (results.csv: warnings_count; each run's summary.json "
                         "and run.log say what)");
    h.Warnings(warnings);
  }
  EnsembleFiguresSection(st, dir, &h);
  RunsSection(st, table, &h);
  h.Heading("Plots");
  if (!plots_flag) {
    h.Note("no plots: the run was made with --no-plot");
  } else {
    int n = 0;
    for (const auto& f : files)
      if (f.size() > 4 && f.substr(f.size() - 4) == ".png") {
        h.Image(dir + f, f);
        ++n;
      }
    if (n == 0) h.Note("no plots: this study draws none");
  }
  return h.ToString();
}

bool UnderMpiLauncher() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMI_RANK", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

// Every run of the study loaded and checked (on up to `threads_max` threads) and its input hash
// and table values: the first bad run is a ConfigError naming it.
void PlanRuns(const io::Study& st, bool plot, int threads_max, std::vector<RunPlan>* plans) {
  const int n = static_cast<int>(st.runs.size());
  plans->resize(st.runs.size());
  std::vector<std::string> errors(st.runs.size());
  std::mutex sha_mutex;
  std::map<std::string, std::string> sha;
  auto sha_of = [&](const std::string& f) -> Json {
    if (f.empty()) return Json(nullptr);
    std::lock_guard<std::mutex> lock(sha_mutex);
    auto it = sha.find(f);
    if (it == sha.end()) it = sha.emplace(f, io::Sha256File(f)).first;
    return Json(it->second);
  };
  std::atomic<int> next{0};
  const io::JsonFileCache cache;  // every run reads the same few files
  auto validate = [&] {
    for (int i = next++; i < n; i = next++) {
      const io::StudyRun& r = st.runs[i];
      RunPlan& p = (*plans)[i];
      try {
        Json h;
        std::vector<std::optional<Json>> vals;
        if (st.kind == io::StudyRunKind::kTransient) {
          const io::LoadedScenario ls =
              io::LoadScenario(r.scenario, r.model, r.sets, r.cylinder_model);
          h["command"] = "transient";
          h["scenario_sha256"] = sha_of(r.scenario);
          h["model_sha256"] = sha_of(ls.scenario.model_path);
          h["cylinder_model_sha256"] =
              ls.multi_cylinder ? sha_of(ls.cylinder_model_path) : Json(nullptr);
          vals = io::ResolvedValues(ls, st.parameter_pointers);
        } else {
          const io::LoadedModel m = io::LoadModel(r.model, r.sets);
          h["command"] = "simulate";
          h["model_sha256"] = sha_of(r.model);
          vals = io::ResolvedValues(m, st.parameter_pointers);
        }
        h["sets"] = r.sets;
        h["per_degree"] = st.per_degree;
        h["plot"] = plot;
        h["idisim_version"] = IDISIM_VERSION;
        p.hash_inputs = h;
        p.hash = io::Sha256Hex(h.dump());
        p.values = Json::array();
        for (const auto& v : vals) p.values.push_back(v ? *v : Json(nullptr));
      } catch (const Error& e) {
        errors[i] = r.where + ", run " + r.design + "/" + r.name + ": " + e.what();
      }
    }
  };
  std::vector<std::thread> threads;
  for (int k = 0; k < std::max(1, std::min(threads_max, n)); ++k) threads.emplace_back(validate);
  for (auto& t : threads) t.join();
  for (const auto& e : errors)
    if (!e.empty()) throw ConfigError(e);
}

// What killed runs left: their private directories (the caller holds the lock of `out`).
void RemoveDeadRunFolders(const std::string& out) {
  std::error_code ec;
  const fs::path runs_dir = fs::path(out) / "runs";
  if (fs::is_directory(runs_dir, ec))
    for (const auto& d : fs::directory_iterator(runs_dir, ec)) {
      if (!d.is_directory()) continue;
      for (const auto& e : fs::directory_iterator(d.path(), ec)) {
        const std::string nm = e.path().filename().string();
        if (!nm.empty() && nm[0] == '.' &&
            (nm.find(".part-") != std::string::npos || nm.find(".old-") != std::string::npos))
          fs::remove_all(e.path(), ec);
      }
    }
}

// A finished run's summary and its compact trace (transient: cycle, speed, fuel; simulate:
// θ and p_main) into `rec`.
void ReadRunResult(const fs::path& dir, bool transient, RunRecord* rec) {
  std::error_code ec;
  const fs::path s = dir / "summary.json";
  if (!fs::is_regular_file(s, ec)) return;
  rec->summary = io::ReadFileToString(s.string());
  if (transient) {
    const fs::path c = dir / "cycles.csv";
    if (fs::is_regular_file(c, ec)) {
      const std::string text = io::ReadFileToString(c.string());
      const bool multi =
          text.substr(0, text.find('\n')).find(",total_fuel_mg,") != std::string::npos;
      rec->trace = SelectColumns(text, {"cycle", "speed_rpm", multi ? "total_fuel_mg" : "fuel_mg"});
    }
  } else {
    const fs::path c = dir / "trace.csv";
    if (fs::is_regular_file(c, ec))
      rec->trace = SelectColumns(io::ReadFileToString(c.string()), {"theta_deg", "p_main_bar"});
  }
}

// The study's table (one row per run, in the study's order) and what it counts.
struct StudyTable {
  Table table;
  std::vector<std::size_t> table_row;  ///< the table's row of each run
  int failed = 0, resumed = 0;
  Json failures = Json::array();
  std::vector<std::string> warnings;
};

// The table of the runs' records: their design, status, parameter values and summary figures,
// and whether they lie inside the study's windows. A window whose figure no complete run has is a
// warning (printed).
StudyTable BuildStudyTable(const io::Study& st, const std::vector<RunPlan>& plans,
                           const std::vector<RunRecord>& recs) {
  const int n = static_cast<int>(st.runs.size());
  StudyTable t;
  t.table_row.resize(st.runs.size());
  // Window figures that some complete run has, and the figure names of the runs (for a
  // suggestion when a window names a figure no run has).
  std::set<std::string> window_figures_seen;
  std::vector<std::string> figure_names;
  for (int i = 0; i < n; ++i) {
    const io::StudyRun& r = st.runs[i];
    const RunRecord& rec = recs[i];
    std::vector<std::pair<std::string, Json>> row{
        {"design", Json(r.design)},
        {"run", Json(r.name)},
        {"run_status", Json(rec.complete ? "complete" : "failed")},
        {"exit_code", Json(rec.exit_code)}};
    for (std::size_t k = 0; k < st.parameter_pointers.size(); ++k)
      row.emplace_back(st.parameter_pointers[k], plans[i].values[k]);
    if (rec.complete && !rec.summary.empty()) {
      const auto figures = SummaryFigures(Json::parse(rec.summary));
      for (const auto& kv : figures) row.push_back(kv);
      for (const auto& kv : figures) {
        if (kv.second.is_number()) window_figures_seen.insert(kv.first);
        if (figure_names.size() < figures.size()) figure_names.push_back(kv.first);
      }
      if (!st.windows.empty()) {
        bool inside = true;
        double worst = 0;
        for (const auto& [k, lohi] : st.windows) {
          const auto it = std::find_if(figures.begin(), figures.end(),
                                       [&](const auto& f) { return f.first == k; });
          const double w_lo = lohi.first, w_hi = lohi.second;
          if (it == figures.end() || !it->second.is_number()) {
            inside = false;
            worst = kNaN;
            continue;
          }
          const double v = it->second.get<double>();
          inside = inside && w_lo <= v && v <= w_hi;
          worst = std::max(worst, std::fabs(v - 0.5 * (w_lo + w_hi)) / (0.5 * (w_hi - w_lo)));
        }
        row.emplace_back("within_windows", Json(inside));
        row.emplace_back("worst_window_ratio", io::NumberOrNull(worst));
      }
    } else {
      ++t.failed;
      t.failures.push_back(
          {{"run", r.design + "/" + r.name}, {"exit_code", rec.exit_code}, {"error", rec.error}});
    }
    t.resumed += rec.resumed ? 1 : 0;
    t.table_row[i] = t.table.rows.size();
    t.table.Add(row);
  }
  // A window whose figure no complete run has is a misspelling or a figure of another kind
  // of run: every row is outside it. Say so, with the nearest figure.
  for (const auto& [k, lohi] : st.windows) {
    if (figure_names.empty() || window_figures_seen.count(k)) continue;
    const std::string hint = io::Suggest(k, figure_names);
    t.warnings.push_back("/windows/" + k + ": no run has the figure " + k +
                         (hint.empty() ? "" : " (did you mean " + hint + "?)") +
                         "; within_windows is false for every run");
    std::fprintf(stderr, "idisim study: warning: %s\n", t.warnings.back().c_str());
  }
  return t;
}

// Each design's outputs (sweeps' tables and plots, ensembles' statistics and bands), the plots
// drawn on `jobs` threads; study.json's /designs with every design's files.
Json DesignOutputs(const io::Study& st, const std::vector<RunRecord>& recs, const Table& table,
                   const std::vector<std::size_t>& table_row, int jobs, Outputs* out_ptr) {
  Outputs& out = *out_ptr;
  Json designs = Json::array();
  for (const auto& d : st.designs) {
    out.current = static_cast<int>(designs.size());
    if (d.kind == "sweep") SweepOutputs(st, d, recs, table, table_row, &out);
    if (d.kind == "ensemble") {
      io::EnsureDirectory(out.dir + "ensembles");
      EnsembleOutputs(st, d, recs, table, table_row, &out);
    }
    Json dj;
    dj["name"] = d.name;
    dj["kind"] = d.kind;
    dj["pointers"] = d.pointers;
    dj["runs"] = d.runs.size();
    if (d.seed) dj["seed"] = *d.seed;
    designs.push_back(dj);
  }
  out.RunPlots(jobs);
  for (std::size_t k = 0; k < st.designs.size(); ++k) {
    std::vector<std::string> files;
    for (const auto& [owner, name] : out.owned)
      if (owner == static_cast<int>(k)) files.push_back(name);
    designs[k]["outputs"] = files;
  }
  return designs;
}

// study.json.
Json StudyJson(const io::Study& st, const StudyArgs* o, const StudyTable& t, const Json& designs,
               int jobs, int ranks, double wall) {
  const bool transient = st.kind == io::StudyRunKind::kTransient;
  const int n = static_cast<int>(st.runs.size());
  Json sj;
  sj["name"] = st.name;
  sj["description"] = st.description;
  sj["study_file"] = o->study;
  sj["study_sha256"] = io::Sha256File(o->study);
  sj["kind"] = transient ? "transient" : "simulate";
  sj["runs"] = n;
  sj["runs_resumed"] = t.resumed;
  sj["runs_failed"] = t.failed;
  sj["failures"] = t.failures;
  sj["warnings"] = t.warnings;
  sj["jobs"] = jobs;
  sj["mpi_ranks"] = ranks;
  sj["timing"] = {{"wall_s", wall}};
  sj["designs"] = designs;
  sj["parameter_columns"] = st.parameter_pointers;
  sj["table"] =
      "results.csv and results.json: one row per run (design, run, run_status, "
      "exit_code, the value of every pointer the study varies, and every summary "
      "figure of the run but its timing); the run's files are in runs/<design>/<run>/";
  sj["idisim_version"] = IDISIM_VERSION;
  sj["git_revision"] = io::GitRevision();
  return sj;
}

// One run of the study in its hidden folder `part`: the command line it is (`args`, the --out value
// at `out_at`), run as a child process (isolate) or on this thread. Returns its exit code.
int RunOne(const io::Study& st, const io::StudyRun& r, const std::string& exe, bool isolate,
           bool plot, const fs::path& part, std::vector<std::string>* args, std::size_t* out_at) {
  const bool transient = st.kind == io::StudyRunKind::kTransient;
  *args = {exe, transient ? "transient" : "simulate"};
  if (transient) {
    args->push_back(r.scenario);
    if (!r.model.empty()) args->insert(args->end(), {"--model", r.model});
    if (!r.cylinder_model.empty())
      args->insert(args->end(), {"--cylinder-model", r.cylinder_model});
  } else {
    args->push_back(r.model);
  }
  for (const auto& s : r.sets) args->insert(args->end(), {"--set", s});
  *out_at = args->size() + 1;
  args->insert(args->end(), {"--out", part.string()});
  if (!plot) args->push_back("--no-plot");
  if (transient && st.per_degree) args->push_back("--per-degree");
  // An ensemble's runs share one integrator, the fixed grid: its linearised estimate takes
  // central differences of them (error-controlled steps would add noise of the tolerance's size).
  const bool fixed_steps = !transient && !r.role.empty();
  if (fixed_steps) args->push_back("--fixed-steps");
  int rc = 0;
  if (isolate) {
    rc = Spawn(*args, (part / "run.log").string());
  } else if (transient) {
    TransientArgs a;
    a.scenario = r.scenario;
    a.model = r.model;
    a.cylinder_model = r.cylinder_model;
    a.sets = r.sets;
    a.out = part.string();
    a.no_plot = !plot;
    a.per_degree = st.per_degree;
    rc = RunHere([&] { return RunTransient(a); }, (part / "run.log").string());
  } else {
    SimulateArgs a;
    a.model = r.model;
    a.sets = r.sets;
    a.out = part.string();
    a.no_plot = !plot;
    a.fixed_steps = fixed_steps;
    rc = RunHere([&] { return RunSimulate(a); }, (part / "run.log").string());
  }
  return rc;
}

// What every run of a study shares.
struct RunContext {
  const StudyArgs* o = nullptr;
  const io::Study* st = nullptr;
  const std::vector<std::string>* hash = nullptr;  ///< each run's input hash
  std::string exe;
  bool plot = false, transient = false;
  int rank = 0;
};

// Run i of the study: resumed when a complete result of the same inputs is in place, else run in
// a hidden folder that is recorded (run.json) and moved into place; a run that cannot be recorded
// (a full disk) leaves no folder.
RunRecord ExecuteRun(const RunContext& c, int i) {
  const io::StudyRun& r = c.st->runs[i];
  RunRecord rec;
  rec.index = i;
  rec.rank = c.rank;
  fs::path part;  // the run's hidden folder, until it is moved into place
  try {
    std::error_code ec;
    const fs::path ddir = fs::path(c.o->out) / "runs" / r.design;
    const fs::path final_dir = ddir / r.name;
    // A complete result of the same inputs: not rerun.
    if (!c.o->force && fs::is_regular_file(final_dir / "run.json", ec)) {
      try {
        const Json rj = Json::parse(io::ReadFileToString((final_dir / "run.json").string()));
        if (rj.value("status", "") == "complete" && rj.value("input_hash", "") == (*c.hash)[i] &&
            fs::is_regular_file(final_dir / "summary.json", ec)) {
          rec.resumed = true;
          rec.complete = true;
          rec.exit_code = rj.value("exit_code", 0);
          ReadRunResult(final_dir, c.transient, &rec);
          return rec;
        }
      } catch (const std::exception&) {  // unreadable: run it again
      }
    }
    fs::create_directories(ddir, ec);
    const std::string tag = std::to_string(c.rank) + "-" + std::to_string(::getpid());
    part = ddir / ("." + r.name + ".part-" + tag);
    fs::remove_all(part, ec);
    if (!fs::create_directories(part, ec))
      throw Error(part.string() + ": cannot create: " + ec.message());
    std::vector<std::string> args;
    std::size_t out_at = 0;
    const int rc = RunOne(*c.st, r, c.exe, c.o->isolate, c.plot, part, &args, &out_at);
    rec.exit_code = rc;
    rec.complete = (rc == 0 || rc == 3) && fs::is_regular_file(part / "summary.json", ec);
    Json rj;
    rj["study_file"] = c.st->path;
    rj["design"] = r.design;
    rj["run"] = r.name;
    rj["status"] = rec.complete ? "complete" : "failed";
    rj["exit_code"] = rc;
    rj["input_hash"] = (*c.hash)[i];
    rj["rank"] = c.rank;
    args[out_at] = final_dir.string();
    args[0] = "idisim";
    rj["command"] = args;
    io::WriteFileAtomic((part / "run.json").string(), rj.dump(2) + "\n");
    // Into place: the old directory aside, the new one in, the old one removed.
    const fs::path old = ddir / ("." + r.name + ".old-" + tag);
    if (fs::exists(final_dir, ec)) {
      fs::remove_all(old, ec);
      fs::rename(final_dir, old, ec);
      if (ec) throw Error(final_dir.string() + ": cannot move aside: " + ec.message());
    }
    fs::rename(part, final_dir, ec);
    if (ec) throw Error(final_dir.string() + ": cannot move into place: " + ec.message());
    fs::remove_all(old, ec);
    if (rec.complete)
      ReadRunResult(final_dir, c.transient, &rec);
    else
      rec.error = Tail(io::ReadFileToString((final_dir / "run.log").string()), 3);
  } catch (const std::exception& e) {
    rec.complete = false;
    rec.error = e.what();
    // A run that could not be recorded (a full disk) leaves no half-written folder: it is
    // simply not there, and the next study runs it.
    std::error_code ec;
    if (!part.empty()) fs::remove_all(part, ec);
  }
  return rec;
}

// Rank 0 after the runs: the table, the designs' outputs, study.json and report.html, committed
// together; the console line. Returns the exit code.
int FinishStudy(const StudyArgs* o, const io::Study& st, const std::vector<RunPlan>& plans,
                const std::vector<RunRecord>& recs, int jobs, int ranks, bool run_plots_flag,
                std::chrono::steady_clock::time_point t0, io::OutputStage* stage,
                CommandResult* result) {
  const int n = static_cast<int>(st.runs.size());
  const StudyTable t = BuildStudyTable(st, plans, recs);
  const Table& table = t.table;
  const int failed = t.failed, resumed = t.resumed;
  Outputs out;
  out.dir = stage->dir();
  out.plots = run_plots_flag;
  io::EnsureDirectory(out.dir + "plots");
  out.Write("results.csv", table.Csv());
  out.Write("results.json", table.Records().dump(2) + "\n");
  const Json designs = DesignOutputs(st, recs, table, t.table_row, jobs, &out);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Json sj = StudyJson(st, o, t, designs, jobs, ranks, wall);
  io::WriteFileAtomic(out.dir + "study.json", sj.dump(2) + "\n");
  io::WriteFileAtomic(out.dir + "report.html",
                      StudyHtml(st, *o, sj, table, out.dir, out.files, run_plots_flag));
  stage->Commit();
  if (result) {
    result->exit_code = failed > 0 ? 3 : 0;
    result->out = o->out;
    result->documents.emplace("study.json", sj);
    result->documents.emplace("results.json", table.Records());
  }
  std::fprintf(stderr, "idisim study: %d runs (%d resumed, %d failed) in %.1f s; %sresults.csv\n",
               n, resumed, failed, wall, (o->out + "/").c_str());
  return failed > 0 ? 3 : 0;
}

}  // namespace

int RunStudy(const StudyArgs& study_args, CommandResult* result) {
  const StudyArgs* o = &study_args;
  MpiSession mpi(o->allow_mpi && BuiltWithMpi() && UnderMpiLauncher());
  const World& w = mpi.world();
  const bool root = w.rank == 0;
  const auto t0 = std::chrono::steady_clock::now();
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = o->jobs > 0 ? o->jobs : (w.size > 1 ? 1 : cores);
  const bool run_plots_flag = !o->no_plot;
  io::StudyLoadOptions lo;
  lo.model_override = o->model;
  lo.cylinder_model_override = o->cylinder_model;
  lo.max_runs = o->yes ? 0 : o->max_runs;

  // Rank 0 loads the study and every run, and takes the output directory; the others wait for
  // its word, so that bad input stops every rank before anything runs.
  io::Study st;
  std::vector<RunPlan> plans;
  ForwardingScope forwarding;  // declared before the stage: restored after it is gone
  std::unique_ptr<io::OutputStage> stage;
  std::string error, hashes;
  if (root) {
    try {
      st = io::LoadStudy(o->study, lo);
      const bool plot = st.run_plots && run_plots_flag;
      PlanRuns(st, plot, jobs * w.size, &plans);
      // Nothing of the study may be a file it reads.
      for (const char* f : {"results.csv", "results.json", "study.json"})
        io::RefuseOverwritingInput(o->out + "/" + f, o->study, "study file");
      io::CheckOutputDirectory(o->out);
      io::EnsureDirectory(o->out);
      for (const char* f : {"report.html"})
        io::RefuseOverwritingInput(o->out + "/" + f, o->study, "study file");
      stage = std::make_unique<io::OutputStage>(o->out);
      forwarding.Arm();
      RemoveDeadRunFolders(o->out);
      Json hl = Json::array();
      for (const auto& p : plans) hl.push_back(p.hash);
      hashes = hl.dump();
    } catch (const Error& e) {
      error = e.what();
      if (error.empty()) error = "error";
    }
  }
  mpi.Broadcast(&error);
  if (!error.empty()) {
    if (root) throw ConfigError(error);
    return 2;
  }
  mpi.Broadcast(&hashes);
  if (!root) st = io::LoadStudy(o->study, lo);  // the same study, read by every rank
  const std::vector<std::string> hash = Json::parse(hashes).get<std::vector<std::string>>();
  const int n = static_cast<int>(st.runs.size());
  const bool transient = st.kind == io::StudyRunKind::kTransient;
  const bool plot = st.run_plots && run_plots_flag;
  if (root && !o->quiet)
    std::fprintf(
        stderr, "idisim study: %s: %d runs in %zu designs, %d thread%s%s\n", st.name.c_str(), n,
        st.designs.size(), jobs, jobs == 1 ? "" : "s",
        w.size > 1 ? (" on each of " + std::to_string(w.size) + " MPI ranks").c_str() : "");
  const std::string exe = !o->isolate || !o->idisim_exe.empty() ? o->idisim_exe : SelfExe();

  RunContext ctx;
  ctx.o = o;
  ctx.st = &st;
  ctx.hash = &hash;
  ctx.exe = exe;
  ctx.plot = plot;
  ctx.transient = transient;
  ctx.rank = w.rank;
  auto execute = [&](int i) { return ExecuteRun(ctx, i); };
  std::unique_ptr<Progress> progress;
  if (root) progress = std::make_unique<Progress>(n, o->quiet);
  std::optional<io::JsonFileCache> run_cache;  // in-process runs read the same few files
  if (!o->isolate) run_cache.emplace();
  const std::vector<RunRecord> recs = ExecuteRuns(
      mpi, n, jobs, execute, [&](int i) { return st.runs[i].design + "/" + st.runs[i].name; },
      progress.get());
  int rc = 0;
  std::exception_ptr failure;  // rank 0's, after the other ranks have been told (no hang)
  if (root) try {
      progress->Final();
      rc = FinishStudy(o, st, plans, recs, jobs, w.size, run_plots_flag, t0, stage.get(), result);
    } catch (const Error& e) {
      // Nothing of the study's own outputs is in place (they commit together); the runs that
      // completed are, each in its own folder, and a second run resumes them. The same error
      // type (ConfigError, DataError) with that said.
      int kept = 0;
      for (const RunRecord& rec : recs) kept += rec.complete ? 1 : 0;
      const std::string what =
          std::string(e.what()) + "; the study's tables, plots and report were not written (" +
          std::to_string(kept) + " complete run" + (kept == 1 ? "" : "s") + " under " + o->out +
          "/runs are kept: run the study again to resume them)";
      if (dynamic_cast<const ConfigError*>(&e))
        failure = std::make_exception_ptr(ConfigError(what));
      else if (dynamic_cast<const DataError*>(&e))
        failure = std::make_exception_ptr(DataError(what));
      else
        failure = std::make_exception_ptr(Error(what));
      rc = 2;
    } catch (...) {
      failure = std::current_exception();
      rc = 70;
    }
  mpi.Broadcast(&rc);
  if (failure) std::rethrow_exception(failure);
  return rc;
}

Runner RegisterStudy(CLI::App& app) {
  auto o = std::make_shared<StudyArgs>();
  auto* cmd = app.add_subcommand(
      "study", "parametric studies, designs of experiments and ensembles from a study file");
  cmd->add_option("study", o->study, "study file (JSON, docs/studies.md)")->required();
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_option("-j,--jobs", o->jobs,
                  "runs at a time (default: all cores; under MPI: 1 per rank)")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--model", o->model, "replaces the study's /base/model");
  cmd->add_option("--cylinder-model", o->cylinder_model,
                  "replaces the study's /base/cylinder_model (multi-cylinder models)");
  cmd->add_option("--max-runs", o->max_runs,
                  "refuse a study with more runs than this (default 2000)")
      ->check(CLI::Range(1L, io::kStudyHardMaxRuns));
  cmd->add_flag("--yes", o->yes, "run however many runs the study has");
  cmd->add_flag("--force", o->force, "rerun runs whose directory already holds their result");
  cmd->add_flag("--quiet", o->quiet, "no progress on stderr");
  cmd->add_flag("--isolate", o->isolate,
                "run every run as a child process of the idisim binary (default: on this "
                "process's threads; the outputs are the same)");
  cmd->add_flag("--no-plot", o->no_plot, "do not run gnuplot (the scripts are written)");
  return [o]() -> int { return RunStudy(*o); };
}

}  // namespace idisim::cli
