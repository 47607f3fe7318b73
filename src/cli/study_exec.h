// Execution of a study's runs (cli/study.cpp): a thread pool over the runs of one process, and the
// same under MPI (ranks take runs from rank 0, dynamic scheduling; only rank 0 collects).
// SPDX-License-Identifier: MIT
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace idisim::cli {

/// What a run left: its outputs as text (the table and the plots are made from these, whether
/// the run ran now or was found complete), and how it ended.
struct RunRecord {
  int index = -1;
  int exit_code = -1;     ///< of the idisim child (0 ok, 3 diverged, other: failed)
  bool complete = false;  ///< a result (exit 0 or 3): summary.json is there
  bool resumed = false;   ///< found complete with the same input hash, not rerun
  std::string summary;    ///< summary.json
  std::string trace;      ///< compact trace CSV (transient: cycle,speed_rpm,fuel_mg)
  std::string error;      ///< failed: the end of the run's log
  int rank = 0;           ///< the MPI rank that ran it
  std::string ToJson() const;
  static RunRecord FromJson(const std::string& text);
};

/// Progress on stderr: runs done/total, resumed, failed, elapsed, ETA. Thread-safe.
class Progress {
 public:
  Progress(int total, bool quiet);
  void Done(const RunRecord& r, const std::string& name);
  void Final();
  int failed() const { return failed_; }
  int resumed() const { return resumed_; }

 private:
  void Print(bool final);
  int total_, done_ = 0, resumed_ = 0, failed_ = 0, executed_ = 0;
  bool quiet_, tty_, printed_final_ = false;
  double t0_, last_ = -1e9;
};

/// The MPI world as the study sees it (size 1, rank 0 without MPI).
struct World {
  int rank = 0;
  int size = 1;
  bool mpi = false;
};

/// Initialises MPI when the build has it and `use` is true (MPI_THREAD_FUNNELED: only the calling
/// thread talks to MPI) and finalises it when destroyed.
class MpiSession {
 public:
  explicit MpiSession(bool use);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  const World& world() const { return world_; }
  /// Rank 0's string to every rank (no-op without MPI).
  void Broadcast(std::string* s) const;
  /// Rank 0's int to every rank.
  void Broadcast(int* v) const;

 private:
  World world_;
};

/// Runs `execute(i)` for i = 0 .. n - 1 on `jobs` threads of every rank and returns, on rank 0,
/// every record by index (other ranks: empty). `name(i)` names a run for progress lines.
std::vector<RunRecord> ExecuteRuns(const MpiSession& mpi, int n, int jobs,
                                   const std::function<RunRecord(int)>& execute,
                                   const std::function<std::string(int)>& name, Progress* progress);

/// Whether this build has MPI.
bool BuiltWithMpi();

}  // namespace idisim::cli
