#pragma once
// Files a run writes. Every file is written whole to a temporary name and renamed into place,
// so a reader (or a crash, or a full disk) never leaves a half-written file behind.
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/settings.hpp"

namespace impsph {

// Writes content to path atomically; throws std::runtime_error naming the path and the reason.
void write_file_atomic(const std::filesystem::path& path, const std::string& content);

// Creates the directory if needed and checks that it is writable; throws std::runtime_error.
void prepare_output_dir(const std::filesystem::path& dir);

// A CSV table kept in memory and saved whole.
class CsvTable {
 public:
  explicit CsvTable(std::string header) : text_(std::move(header) + "\n") {}
  void add_row(const std::string& row) {
    text_ += row;
    text_ += '\n';
  }
  void save(const std::filesystem::path& path) const { write_file_atomic(path, text_); }
  const std::string& text() const { return text_; }
  // A table saved before (e.g. in a checkpoint); throws std::invalid_argument unless it starts
  // with the expected header line.
  static CsvTable from_text(const std::string& text, const std::string& header) {
    if (text.compare(0, header.size() + 1, header + "\n") != 0)
      throw std::invalid_argument("a saved table does not start with the header " + header);
    CsvTable t(header);
    t.text_ = text;
    return t;
  }

 private:
  std::string text_;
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

// A ParaView time-series collection (.pvd) over the snapshots written so far.
struct PvdEntry {
  double time;
  std::string file;
};
std::string pvd_document(const std::vector<PvdEntry>& entries);

}  // namespace impsph
