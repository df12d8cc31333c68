#pragma once
// Files a run writes. Summary, checkpoints and snapshots are written whole to a temporary name
// and renamed into place, so a reader (or a crash, or a full disk) never sees a half-written one;
// the tables and particles.pvd grow by appending (AppendedFile). The output directory is locked
// for a run (DirectoryLock).
#include <array>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/settings.hpp"

namespace impsph {

// Writes content to path atomically (a temporary renamed into place; sync: fsync before the
// rename, so it survives a power loss too); throws std::runtime_error naming the path and the
// reason, std::invalid_argument when path is a symbolic link or not a regular file. The files
// of the output directory, here and in AppendedFile, are opened without following links.
void write_file_atomic(const std::filesystem::path& path, const std::string& content, bool sync = true);
// Its two halves, for a file written otherwise (a checkpoint, by all ranks): the empty temporary
// (NAME.tmpPID, created anew; path checked as above), and its rename to path.
std::filesystem::path create_temporary(const std::filesystem::path& path);
void rename_into_place(const std::filesystem::path& tmp, const std::filesystem::path& path);

// Creates the directory if needed and checks that it is writable; throws std::runtime_error.
void prepare_output_dir(const std::filesystem::path& dir);

// Raised when another impsph run holds the output directory (exit 2).
struct OutputInUse : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// An exclusive lock on a run's output directory for the run's life: flock(2) on
// DIR/.impsph.lock, which records the holder's pid. The lock goes with the process (also on
// kill -9); the file stays. Throws OutputInUse naming the other process when it is held, and
// std::invalid_argument when the lock is a symbolic link or not a regular file of its own (it
// is opened without following links: nothing outside DIR is written).
class DirectoryLock {
 public:
  explicit DirectoryLock(const std::filesystem::path& dir);
  ~DirectoryLock();
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  int fd_ = -1;
};
inline constexpr const char* lock_file_name = ".impsph.lock";

// Space held for the run's last summary.json, so that a full disk still ends the run with its
// final status: DIR/.impsph.reserve, `bytes` zeros written (blocks of its own, not a sparse
// file or a promise) when the run claims the directory. replace() writes content over those
// blocks and renames the file onto target, which needs no new space on a file system that
// overwrites in place (ext4, xfs, tmpfs); where that still fails (copy-on-write file systems),
// the reserve is released and content written as a new file into the space it freed. The
// destructor removes the file when it was not used.
class SpaceReserve {
 public:
  SpaceReserve(const std::filesystem::path& dir, std::size_t bytes);  // throws std::runtime_error
  ~SpaceReserve();
  SpaceReserve(const SpaceReserve&) = delete;
  SpaceReserve& operator=(const SpaceReserve&) = delete;
  // Throws std::runtime_error naming both failures when neither way works.
  void replace(const std::filesystem::path& target, const std::string& content);

 private:
  std::filesystem::path path_;
  std::size_t bytes_ = 0;
  bool held_ = false;
};
inline constexpr const char* reserve_file_name = ".impsph.reserve";
inline constexpr std::size_t summary_reserve_bytes = 16 * 1024;  // a final summary is 3-4 KiB

// The files a run writes in its directory besides its checkpoints and vtk/ snapshots, one line
// each: X(RunFile id, file name). This is the one list of them: every writer takes its file's
// name from here (a Table is made with a RunFile, not a free name), and run_files() lists these
// names, so --overwrite removes every file a run can write and a new writer cannot be left out.
#define IMPSPH_EACH_RUN_FILE(X) \
  X(summary, "summary.json")    \
  X(energy, "energy.csv")       \
  X(solver, "solver.csv")       \
  X(residuals, "residuals.csv") \
  X(errors, "error.csv")        \
  X(pvd, "particles.pvd")

#define IMPSPH_RUN_FILE_ID_(ID, NAME) ID,
enum class RunFile { IMPSPH_EACH_RUN_FILE(IMPSPH_RUN_FILE_ID_) count };
#undef IMPSPH_RUN_FILE_ID_
#define IMPSPH_RUN_FILE_NAME_(ID, NAME) NAME,
inline constexpr std::array<const char*, std::size_t(RunFile::count)> run_file_names{
    IMPSPH_EACH_RUN_FILE(IMPSPH_RUN_FILE_NAME_)};
#undef IMPSPH_RUN_FILE_NAME_
inline const char* file_name(RunFile f) { return run_file_names[std::size_t(f)]; }

// The checkpoint file of a step, and the step of a checkpoint file name (-1: not one).
std::string checkpoint_name(long step);
long checkpoint_step(const std::string& file_name);
// The VTK snapshot of a step (in vtk/), and the step of a snapshot name (-1: not one).
std::string snapshot_name(long step);
long snapshot_step(const std::string& file_name);  // also of a .pvtp and of its pieces
// A distributed run's snapshot: one .pvtp per step, and one piece per rank beside it.
std::string parallel_snapshot_name(long step);
std::string snapshot_piece_name(long step, int rank);

// The files a run leaves in dir (run_file_names, vtk/ snapshots, checkpoints); nothing else
// the directory holds.
std::vector<std::filesystem::path> run_files(const std::filesystem::path& dir);
// Refuses (std::invalid_argument) a dir whose run files are symbolic links or not regular
// files, or whose vtk/ is a link: a run writes and removes them, and through a link that would
// reach outside dir.
void check_run_entries(const std::filesystem::path& dir);
// Removes them (and vtk/ if that leaves it empty); throws std::runtime_error.
void remove_run_files(const std::filesystem::path& dir);
// Removes the temporaries (NAME.tmpPID) a killed run left in dir and dir/vtk; returns how many.
std::size_t remove_stale_temporaries(const std::filesystem::path& dir);
// Keeps the `keep` newest checkpoints of dir at or before step (keep 0: all) and removes the
// older ones.
void prune_checkpoints(const std::filesystem::path& dir, long step, long keep);
// Removes the checkpoints and snapshots of the steps after step (a restart into its own
// directory continues from step: what came after it belongs to the abandoned continuation).
void remove_files_after(const std::filesystem::path& dir, long step);

// FNV-1a, 64 bits, continued from h (fnv1a_basis: from the start).
inline constexpr std::uint64_t fnv1a_basis = 1469598103934665603ull;
std::uint64_t fnv1a(const char* data, std::size_t n, std::uint64_t h = fnv1a_basis);

// A file that grows by appending: a header, rows, and an optional fixed footer that stays last
// (particles.pvd's closing tags). Rows are buffered and written by flush(), so the cost of a
// step's output does not depend on how long the run is. It keeps its length and a running
// checksum, which a checkpoint saves instead of the content; resume() finds that prefix again.
class AppendedFile {
 public:
  explicit AppendedFile(std::string header, std::string footer = "");
  void add(const std::string& text);
  // Rows added since the last commit() can be dropped again (a step that was rolled back).
  void commit();
  void rollback();
  // The content (header and rows, without the footer) so far, and its FNV-1a checksum.
  std::uint64_t length() const { return length_; }
  std::uint64_t checksum() const { return hash_; }
  // Starts path afresh with the content so far.
  void create(const std::filesystem::path& path);
  // Continues the file whose first `length` bytes hash to `checksum`: they are taken from
  // source (the checkpointed run's file; path itself, truncated, when it is the same) and the
  // file at path continues after them. Throws std::invalid_argument when source does not hold
  // that prefix.
  void resume(const std::filesystem::path& path, const std::filesystem::path& source, std::uint64_t length,
              std::uint64_t checksum);
  // resume()'s check alone: throws std::invalid_argument unless source holds that prefix.
  void verify(const std::filesystem::path& source, std::uint64_t length, std::uint64_t checksum) const;
  // Writes the buffered rows (and the footer after them); sync: fsync too. Throws
  // std::runtime_error and leaves the file as it was.
  void flush(bool sync);
  bool is_open() const { return !path_.empty(); }
  // The content as written so far (reads the file; for tests and restarts).
  std::string read_content() const;

 private:
  std::string header_, footer_, pending_;
  std::filesystem::path path_;
  std::uint64_t length_ = 0, hash_ = 0, written_ = 0;  // written_: content bytes in the file
  std::uint64_t commit_length_ = 0, commit_hash_ = 0;
};

// A particle snapshot for VTK: positions and fields, already in output order.
struct VtkSnapshot {
  std::size_t n = 0;
  bool single_precision = false;
  std::vector<double> points;    // 3 n (z = 0 in 2D)
  std::vector<double> velocity;  // 3 n
  std::vector<double> density, pressure;
  std::vector<std::uint32_t> id;
};

// VTK XML PolyData (.vtp), raw appended binary, readable by ParaView.
std::string vtp_document(const VtkSnapshot& s);

// The parallel PolyData (.pvtp) over pieces (file names relative to it) written by vtp_document.
std::string pvtp_document(const std::vector<std::string>& pieces, bool single_precision);

// A ParaView time-series collection (.pvd) over the snapshots written so far.
struct PvdEntry {
  double time;
  std::string file;
};
std::string pvd_document(const std::vector<PvdEntry>& entries);
// Its parts, for appending: the opening, one entry's line, the closing.
std::string pvd_header();
std::string pvd_entry(const PvdEntry& e);
std::string pvd_footer();

}  // namespace impsph
