// Checkpoint files under mpirun -np R (CheckpointWriter::write, CheckpointReader::from_file):
//
//   checkpoint_io identity DIR
//       the file R ranks write (uneven shares) is byte for byte what one process writes for the
//       same particles; it reads back on every rank with another split, on one process too; a
//       flipped byte of one rank's particles is caught on every rank. Exit 0 when all holds.
//   checkpoint_io bandwidth DIR PARTICLES BYTES_PER_PARTICLE
//       writes and reads back a checkpoint of PARTICLES particles (a u32 id and doubles), each rank
//       an even share; prints a CSV row: ranks,particles,file_bytes,write_s,read_s,peak_rss_mib
//       (the largest over the ranks).
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/checkpoint.hpp"
#include "parallel/communicator.hpp"

namespace {

using impsph::CheckpointReader;
using impsph::CheckpointWriter;
using impsph::Communicator;
namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void barrier(const Communicator& c) { c.sum(0LL); }

int identity(const Communicator& c, const fs::path& dir) {
  const std::size_t N = 1009, R = std::size_t(c.size()), me = std::size_t(c.rank());
  // Uneven shares: rank r holds [N r^2 / R^2, N (r+1)^2 / R^2).
  const auto bound = [&](std::size_t r) { return N * r * r / (R * R); };
  const std::size_t first = bound(me), count = bound(me + 1) - first;
  std::vector<std::uint32_t> id(N);
  std::vector<double> x(N), u(N);
  for (std::size_t k = 0; k < N; ++k) {
    id[k] = std::uint32_t((k * 7919) % N);
    x[k] = 0.5 * double(k) + 1e-3;
    u[k] = -1.0 / double(k + 1);
  }
  const std::string config = "{\"nx\": 8}";
  const std::vector<std::uint64_t> shares(R, 7);
  const auto fill = [&](CheckpointWriter& w, std::size_t from, std::size_t n) {
    w.add_text("config", config);
    w.add_particles("id", id.data() + from, n);
    w.add_particles("field.x0", x.data() + from, n);
    w.add_array("decomposition.counts", shares.data(), shares.size());
    w.add_particles("field.u0", u.data() + from, n);
  };
  bool ok = true;
  const auto expect = [&](bool b, const char* what) {
    if (!b) std::fprintf(stderr, "checkpoint_io: rank %zu of %zu: %s\n", me, R, what);
    ok = ok && b;
  };
  const fs::path file = dir / "ranks.impsph";
  CheckpointWriter w(8, 2, c);
  fill(w, first, count);
  w.write(file);
  barrier(c);
  if (c.root()) {
    CheckpointWriter one(8, 2);
    fill(one, 0, N);
    expect(slurp(file) == one.finish(), "the file differs from what one process writes");
    const CheckpointReader alone = CheckpointReader::from_file(file.string());
    expect(alone.array<double>("field.u0", N) == u, "one process reads other values");
    alone.verify();
  }
  // Read back with an even split.
  {
    const CheckpointReader r = CheckpointReader::from_file(file.string(), c);
    expect(r.particles() == N && r.blob("config") == config, "the header or a blob differs");
    const std::size_t a = N * me / R, n = N * (me + 1) / R - a;
    std::vector<double> got(n);
    r.read_particles("field.x0", a, n, got.data());
    expect(std::equal(got.begin(), got.end(), x.begin() + long(a)), "a slice reads back other values");
    r.verify();  // id and field.u0 were not read: verify reads them
  }
  // One flipped byte in the last rank's particles: refused on every rank.
  const fs::path bad = dir / "flipped.impsph";
  if (c.root()) {
    std::string b = slurp(file);
    b[b.size() - 8] = char(b[b.size() - 8] ^ 4);
    std::ofstream(bad, std::ios::binary) << b;
  }
  barrier(c);
  bool refused = false;
  try {
    const CheckpointReader r = CheckpointReader::from_file(bad.string(), c);
    std::vector<double> got(count);
    r.read_particles("field.u0", first, count, got.data());
    r.verify();
  } catch (const impsph::CheckpointError& e) {
    refused = std::string(e.what()).find("checksum mismatch") != std::string::npos;
  }
  expect(refused, "a flipped byte was not refused");
  return c.any(!ok) ? 1 : 0;
}

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int bandwidth(const Communicator& c, const fs::path& dir, std::size_t N, std::size_t bytes_per_particle) {
  const std::size_t R = std::size_t(c.size()), me = std::size_t(c.rank());
  const std::size_t first = N * me / R, n = N * (me + 1) / R - first, fields = (bytes_per_particle - 4) / 8;
  std::vector<std::uint32_t> id(n);
  std::vector<std::vector<double>> f(fields, std::vector<double>(n));
  for (std::size_t k = 0; k < n; ++k) {
    id[k] = std::uint32_t(first + k);
    for (std::size_t j = 0; j < fields; ++j) f[j][k] = double(first + k) + double(j);
  }
  const fs::path file = dir / "bandwidth.impsph";
  barrier(c);
  auto t0 = std::chrono::steady_clock::now();
  {
    CheckpointWriter w(8, 2, c);
    w.add_text("config", "{}");
    w.add_particles("id", id.data(), n);
    for (std::size_t j = 0; j < fields; ++j) w.add_particles("field.f" + std::to_string(j), f[j].data(), n);
    w.write(file);
  }
  barrier(c);
  const double write_s = seconds(t0);
  t0 = std::chrono::steady_clock::now();
  {
    const CheckpointReader r = CheckpointReader::from_file(file.string(), c);
    r.read_particles("id", first, n, id.data());
    for (std::size_t j = 0; j < fields; ++j) r.read_particles("field.f" + std::to_string(j), first, n, f[j].data());
    r.verify();
  }
  barrier(c);
  const double read_s = seconds(t0);
  struct rusage ru {};
  ::getrusage(RUSAGE_SELF, &ru);
  const double rss = c.max(double(ru.ru_maxrss) / 1024.0);
  if (c.root())
    std::printf("%zu,%zu,%ju,%.4f,%.4f,%.1f\n", R, N, std::uintmax_t(fs::file_size(file)), write_s, read_s, rss);
  barrier(c);
  if (c.root()) fs::remove(file);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  impsph::start_parallel(argc, argv);
  int rc = 2;
  try {
    const Communicator& c = impsph::world();
    const std::string mode = argc > 2 ? argv[1] : "";
    if (mode == "identity") rc = identity(c, argv[2]);
    if (mode == "bandwidth" && argc == 5) rc = bandwidth(c, argv[2], std::stoul(argv[3]), std::stoul(argv[4]));
    if (rc == 2) std::fprintf(stderr, "usage: checkpoint_io identity DIR | bandwidth DIR PARTICLES BYTES_PER_PARTICLE\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "checkpoint_io: %s\n", e.what());
    rc = 1;
  }
  impsph::end_parallel();
  return rc;
}
