#pragma once
// The writers of a run's files, as observers of the run loop, and the parts of a checkpoint.
//
//   energy.csv     one row per step (and step 0): the state energy, the integrated energy, powers
//   solver.csv     one row per step: iterations, sweeps, residuals, convergence, solver counts
//   residuals.csv  every fixed-point iteration's residual (--log-residuals)
//   error.csv      one row per step (and step 0): errors against the scene's exact solution
//   particles.pvd + vtk/particles_NNNNNN.vtp   snapshots (--vtk-every)
//
// Distributed: the files are rank 0's (the other ranks' tables are muted), except the snapshots,
// one vtk/particles_NNNNNN.pvtp per step with a piece vtk/particles_NNNNNN_rK.vtp per rank.
// A checkpoint holds the carried fields of all ranks, each rank writing its own (rank by rank,
// each in its order), with the ranks' counts and the partition: a restart on as many ranks continues
// with the same particles on the same ranks in the same order (byte for byte), on another
// number of ranks from an even split (the first sort migrates them).
//
// Everything a restart must continue with is a Persistent part: the run loop's clock, ledger,
// statistics and carried particle fields, and each writer's own state.
#include <algorithm>
#include <array>
#include <fstream>
#include <iterator>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "io/checkpoint.hpp"
#include "io/output.hpp"
#include "io/settings.hpp"
#include "parallel/collective.hpp"
#include "particles/distribution.hpp"
#include "run/run_loop.hpp"
#include "scenes/scene.hpp"

namespace impsph {

namespace fs = std::filesystem;

class Persistent {
 public:
  virtual ~Persistent() = default;
  virtual void save(CheckpointWriter& w) const = 0;
  virtual void restore(const CheckpointReader& r) = 0;
};

inline constexpr const char* energy_header = "step,t,t_c0,dt,Ek,Ec,E,Ek_int,Ec_int,E_int,Pk,Pc,iters,residual";
inline constexpr const char* solver_header =
    "step,iters,sweeps,residual,residual_max,residual_power,converged,relax_factor,sorts,restarts,backtracks,dt,rejected,"
    "krylov_iterations,preconditioner_applies";
inline constexpr const char* residual_header = "step,iter,residual";
inline constexpr const char* error_header = "step,t,t_c0,u_l2,rho_l2";

// What a run's tables are made from.
struct TableInputs {
  const OutputSettings& output;
  const Scene& scene;
};

// A table of the run, appended to its file (buffered until flush()). A checkpoint records its
// length and checksum; a restart finds that prefix in the checkpointed run's file and continues
// after it, so the continued table equals the uninterrupted run's byte for byte.
class Table : public Persistent {
 public:
  Table(RunFile file, const char* header) : file_(file_name(file)), rows_(std::string(header) + "\n") {}
  void add_row(const std::string& row) {
    if (!muted_) rows_.add(row + "\n");
  }
  // Not this rank's file (distributed runs: rank 0 writes the tables).
  void mute() { muted_ = true; }
  // Whether this run writes the file at all.
  virtual bool enabled() const { return true; }
  const std::string& file() const { return file_; }
  // The header and the rows so far (those written to the file and those still buffered).
  std::string content() const { return rows_.read_content(); }
  // A fresh run: the file in dir starts with what the table holds so far.
  void create(const fs::path& dir) { rows_.create(dir / file_); }
  // A restart: continue the file in dir from the checkpointed run's file in source_dir.
  void resume(const fs::path& dir, const fs::path& source_dir) {
    rows_.resume(dir / file_, source_dir / file_, saved_[0], saved_[1]);
  }
  void verify_resumable(const fs::path& source_dir) const { rows_.verify(source_dir / file_, saved_[0], saved_[1]); }
  void flush(bool sync) {
    if (rows_.is_open()) rows_.flush(sync);
  }
  // Rows of a step that did not complete are dropped (see AppendedFile::commit).
  void commit() { rows_.commit(); }
  void rollback() { rows_.rollback(); }
  void save(CheckpointWriter& w) const override {
    const std::array<std::uint64_t, 2> v{rows_.length(), rows_.checksum()};
    w.add_array("table." + file_, v.data(), v.size());
  }
  void restore(const CheckpointReader& r) override {
    const auto v = r.array<std::uint64_t>("table." + file_, 2);
    saved_ = {v[0], v[1]};
  }

 private:
  std::string file_;
  AppendedFile rows_;
  std::array<std::uint64_t, 2> saved_{};
  bool muted_ = false;
};

template <class Real, int Dim>
class EnergyTable final : public Table, public RunObserver<Real, Dim> {
 public:
  explicit EnergyTable(const TableInputs& in)
      : Table(RunFile::energy, energy_header), c0_(in.scene.c0), length_(in.scene.length) {}
  // The row of step 0 (a fresh run).
  void start(const RunLoop<Real, Dim>& loop) { row(loop, 0.0, Powers{}, 0, 0.0); }
  void on_step(const RunLoop<Real, Dim>& loop, const StepReport& r, double dt) override {
    row(loop, dt, r.powers, r.iters, r.residual);
  }

 private:
  void row(const RunLoop<Real, Dim>& loop, double dt, const Powers& p, int iters, double res) {
    const Ledger& l = loop.ledger;
    const Energies& e = l.now;
    const double t = loop.clock.t;
    add_row(fmt::format(
        "{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{},{:.9e}",
        loop.clock.step, t, t * c0_ / length_, dt, e.kinetic, e.compression, e.total(), l.ek_int, l.ec_int,
        l.integrated(), p.kinetic, p.compression, iters, res));
  }
  double c0_, length_;
};

template <class Real, int Dim>
class SolverTable final : public Table, public RunObserver<Real, Dim> {
 public:
  explicit SolverTable(const TableInputs&) : Table(RunFile::solver, solver_header) {}
  void on_step(const RunLoop<Real, Dim>& loop, const StepReport& r, double dt) override {
    add_row(fmt::format("{},{},{},{:.9e},{:.9e},{:.9e},{},{:.17g},{},{},{},{:.17g},{},{},{}", loop.clock.step, r.iters,
                        r.sweeps, r.residual, r.residual_max, r.residual_power, r.converged ? 1 : 0, r.relax_factor,
                        r.sorts, r.solver.restarts, r.solver.backtracks, dt, r.rejected, r.work.krylov,
                        r.work.applies));
  }
};

template <class Real, int Dim>
class ResidualLog final : public Table, public RunObserver<Real, Dim> {
 public:
  explicit ResidualLog(const TableInputs& in)
      : Table(RunFile::residuals, residual_header), enabled_(in.output.log_residuals) {}
  void on_iteration(long step, int it, double r) override {
    if (enabled_) add_row(fmt::format("{},{},{:.9e}", step, it, r));
  }
  // The rows of a completed step (rejected attempts included) are kept; an interrupted one's
  // are dropped with rollback().
  void on_step(const RunLoop<Real, Dim>&, const StepReport&, double) override { commit(); }
  bool enabled() const override { return enabled_; }

 private:
  bool enabled_;
};

// The relative L2 errors of the velocity and the density against an exact solution at time t:
// the mass-weighted RMS of the differences at the particles' positions, over the solution's
// scales. Summed in a fixed order (reduce.hpp): the same bits on any thread count.
template <class Real, int Dim>
std::array<double, 2> solution_errors(const Particles<Real, Dim>& P, const Model<Real, Dim>& model,
                                      const ExactSolution& exact, double t) {
  const auto x = P[P.x()], u = P[P.u()];
  const Real *rho = P[P.rho()], *m = P[P.m()];
  const auto s = global_sums<3>(P.comm(), P.size(), [&](std::size_t i) {
    std::array<double, 3> xi{};
    for (int d = 0; d < Dim; ++d) xi[std::size_t(d)] = double(x[d][i]);
    const PointState e = exact.at(xi, t);
    double du2 = 0;
    for (int d = 0; d < Dim; ++d) {
      const double du = double(u[d][i]) - e.u[std::size_t(d)];
      du2 += du * du;
    }
    const double dr = double(rho[i]) - (e.rho > 0 ? e.rho : model.density(e.p));
    return std::array<double, 3>{double(m[i]) * du2, double(m[i]) * dr * dr, double(m[i])};
  });
  return {std::sqrt(s[0] / s[2]) / exact.u_scale, std::sqrt(s[1] / s[2]) / exact.rho_scale};
}

// error.csv: after every step (and step 0) the errors against the scene's exact solution. A
// scene without one writes no file and checkpoints nothing for it.
template <class Real, int Dim>
class ErrorTable final : public Table, public RunObserver<Real, Dim> {
 public:
  explicit ErrorTable(const TableInputs& in)
      : Table(RunFile::errors, error_header), exact_(in.scene.exact), c0_(in.scene.c0), length_(in.scene.length) {}
  bool enabled() const override { return bool(exact_); }
  // The row of step 0 (a fresh run).
  void start(const RunLoop<Real, Dim>& loop) {
    if (enabled()) row(loop);
  }
  void on_step(const RunLoop<Real, Dim>& loop, const StepReport&, double) override {
    if (enabled()) row(loop);
  }
  void save(CheckpointWriter& w) const override {
    if (enabled()) Table::save(w);
  }
  void restore(const CheckpointReader& r) override {
    if (enabled()) Table::restore(r);
  }

 private:
  void row(const RunLoop<Real, Dim>& loop) {
    const double t = loop.clock.t;
    const auto e = solution_errors(loop.particles(), loop.model(), exact_, t);
    add_row(fmt::format("{},{:.17g},{:.17g},{:.9e},{:.9e}", loop.clock.step, t, t * c0_ / length_, e[0], e[1]));
  }
  ExactSolution exact_;
  double c0_, length_;
};

// VTK snapshots every `every` steps and at the end of the run, listed in particles.pvd (appended
// before its closing tags, so a snapshot costs the same late in a run as early).
template <class Real, int Dim>
class VtkSeries final : public Persistent, public RunObserver<Real, Dim> {
 public:
  VtkSeries(fs::path dir, long every) : dir_(std::move(dir)), every_(every), pvd_(pvd_header(), pvd_footer()) {}
  bool enabled() const { return every_ > 0; }
  bool empty() const { return last_step_ < 0; }

  // A fresh run: particles.pvd in the output directory.
  void create() {
    if (enabled()) pvd_.create(dir_ / file_name(RunFile::pvd));
  }
  // A restart: particles.pvd continued from the checkpointed run's in source_dir; in another
  // directory the snapshots it lists are linked (or copied) into vtk/ too.
  void resume(const fs::path& source_dir) {
    if (!enabled() && saved_[0] == 0) return;
    if (saved_[0] == 0) {  // the checkpointed run wrote no snapshots
      pvd_.create(dir_ / file_name(RunFile::pvd));
      return;
    }
    pvd_.resume(dir_ / file_name(RunFile::pvd), source_dir / file_name(RunFile::pvd), saved_[0], saved_[1]);
    std::error_code ec;
    if (fs::equivalent(dir_, source_dir, ec)) return;
    const std::string text = pvd_.read_content();
    for (std::size_t at = text.find("file=\""); at != std::string::npos; at = text.find("file=\"", at + 1)) {
      const std::size_t b = at + 6, e = text.find('"', b);
      const std::string rel = text.substr(b, e - b);
      if (snapshot_step(fs::path(rel).filename().string()) < 0) continue;
      std::vector<std::string> files{rel};
      if (fs::path(rel).extension() == ".pvtp") {  // and its pieces, beside it
        std::ifstream in(source_dir / rel, std::ios::binary);
        const std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const fs::path sub = fs::path(rel).parent_path();
        for (std::size_t p = doc.find("Source=\""); p != std::string::npos; p = doc.find("Source=\"", p + 1)) {
          const std::size_t pb = p + 8, pe = doc.find('"', pb);
          files.push_back((sub / doc.substr(pb, pe - pb)).string());
        }
      }
      for (const std::string& file : files) {
        const fs::path from = source_dir / file, to = dir_ / file;
        // Not through a link in vtk/ (it would reach outside the directory).
        const fs::file_status st = fs::symlink_status(to, ec);
        if (fs::is_symlink(st) || (fs::exists(st) && !fs::is_regular_file(st)))
          throw std::invalid_argument(fmt::format("{} is a symbolic link or not a regular file: impsph writes only "
                                                  "regular files of its own in the output directory",
                                                  to.string()));
        if (fs::exists(st)) continue;
        fs::create_hard_link(from, to, ec);
        if (ec) fs::copy_file(from, to, ec);
        if (ec)
          throw std::runtime_error(fmt::format("cannot copy {} to {}: {}", from.string(), to.string(), ec.message()));
      }
    }
  }

  void verify_resumable(const fs::path& source_dir) const {
    if (saved_[0] > 0) pvd_.verify(source_dir / file_name(RunFile::pvd), saved_[0], saved_[1]);
  }

  void on_step(const RunLoop<Real, Dim>& loop, const StepReport&, double) override {
    if (every_ > 0 && loop.clock.step % every_ == 0) write(loop);
  }
  // The last state of a run that reached its end.
  void finish(const RunLoop<Real, Dim>& loop) {
    if (every_ > 0 && last_step_ != loop.clock.step) write(loop);
  }

  void write(const RunLoop<Real, Dim>& loop) {
    const Communicator& comm = loop.particles().comm();
    if (comm.distributed()) {
      // Each rank its piece; rank 0 the .pvtp over them, once every piece is there.
      const long step = loop.clock.step;
      collectively(comm, [&] {
        write_file_atomic(dir_ / "vtk" / snapshot_piece_name(step, comm.rank()), vtp_document(snapshot(loop)));
      });
      collectively(comm, [&] {
        if (!comm.root()) return;
        std::vector<std::string> pieces;
        for (int r = 0; r < comm.size(); ++r) pieces.push_back(snapshot_piece_name(step, r));
        const std::string name = parallel_snapshot_name(step);
        write_file_atomic(dir_ / "vtk" / name, pvtp_document(pieces, sizeof(Real) == 4));
        pvd_.add(pvd_entry({loop.clock.t, "vtk/" + name}));
        pvd_.commit();
        pvd_.flush(false);
      });
      last_step_ = step;
      return;
    }
    const std::string name = snapshot_name(loop.clock.step);
    write_file_atomic(dir_ / "vtk" / name, vtp_document(snapshot(loop)));
    pvd_.add(pvd_entry({loop.clock.t, "vtk/" + name}));
    pvd_.commit();
    pvd_.flush(false);
    last_step_ = loop.clock.step;
  }
  void flush(bool sync) {
    if (pvd_.is_open()) pvd_.flush(sync);
  }

  void save(CheckpointWriter& w) const override {
    const std::array<std::uint64_t, 3> v{last_step_ < 0 ? 0 : pvd_.length(), pvd_.checksum(),
                                         std::uint64_t(last_step_ + 1)};
    w.add_array("particles.pvd", v.data(), v.size());
  }
  void restore(const CheckpointReader& r) override {
    const auto v = r.array<std::uint64_t>("particles.pvd", 3);
    saved_ = {v[0], v[1]};
    last_step_ = long(v[2]) - 1;
  }

 private:
  // Positions and fields in the scene's original particle order (distributed: this rank's, by id).
  static VtkSnapshot snapshot(const RunLoop<Real, Dim>& loop) {
    const Particles<Real, Dim>& P = loop.particles();
    const std::size_t n = P.size();
    const auto x = P[P.x()], u = P[P.u()];
    const Real* rho = P[P.rho()];
    std::vector<std::uint32_t> id = P.ids();
    if (P.comm().distributed()) {  // the rank of each id among this rank's
      std::vector<std::uint32_t> sorted(id);
      std::sort(sorted.begin(), sorted.end());
      for (auto& v : id) v = std::uint32_t(std::lower_bound(sorted.begin(), sorted.end(), v) - sorted.begin());
    }
    VtkSnapshot v;
    v.n = n;
    v.single_precision = sizeof(Real) == 4;
    v.points.assign(3 * n, 0.0);
    v.velocity.assign(3 * n, 0.0);
    v.density.resize(n);
    v.pressure.resize(n);
    v.id.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t o = id[i];
      for (int d = 0; d < Dim; ++d) {
        v.points[3 * o + std::size_t(d)] = double(x[d][i]);
        v.velocity[3 * o + std::size_t(d)] = double(u[d][i]);
      }
      v.density[o] = double(rho[i]);
      v.pressure[o] = double(loop.model().pressure(rho[i]));
      v.id[o] = P.ids()[i];
    }
    return v;
  }

  fs::path dir_;
  long every_;
  long last_step_ = -1;
  AppendedFile pvd_;
  std::array<std::uint64_t, 2> saved_{};
};

// The run's tables, the one list of them: RunCore (app/run_core.hpp) makes each from the
// TableInputs, observes it, mutes it off rank 0, checkpoints it, starts it (its start(loop), if
// it has one: the row of step 0) and creates or resumes its file.
template <class Real, int Dim>
using RunTables = std::tuple<EnergyTable<Real, Dim>, SolverTable<Real, Dim>, ResidualLog<Real, Dim>, ErrorTable<Real, Dim>>;

template <class Tables, std::size_t... I>
Tables make_tables(const TableInputs& in, std::index_sequence<I...>) {
  return Tables(((void)I, in)...);
}
template <class Tables>
Tables make_tables(const TableInputs& in) {
  return make_tables<Tables>(in, std::make_index_sequence<std::tuple_size_v<Tables>>{});
}

// The run loop's own state: clock, ledger, statistics, and the carried particle fields by name.
template <class Real, int Dim>
class RunState final : public Persistent {
 public:
  explicit RunState(RunLoop<Real, Dim>& loop) : loop_(loop) {}

  void save(CheckpointWriter& w) const override {
    const Particles<Real, Dim>& P = loop_.particles();
    const Ledger& l = loop_.ledger;
    const std::array<double, 7> ledger{loop_.clock.t, l.E0, l.ek_int, l.ec_int, l.momentum_scale,
                                       l.max_state_vs_int, l.max_momentum};
    w.add_array("ledger", ledger.data(), ledger.size());
    const std::array<long, 6> counts{loop_.clock.step, loop_.stats.sweeps, loop_.stats.sorts, loop_.stats.unconverged,
                                     loop_.stats.iters_total, long(loop_.stats.iters_max)};
    w.add_array("counts", counts.data(), counts.size());
    w.add_array("worst_residual", &loop_.stats.worst_residual, 1);
    const auto cr = loop_.control.state_reals();
    const auto cc = loop_.control.state_counts();
    w.add_array("control.reals", cr.data(), cr.size());
    w.add_array("control.counts", cc.data(), cc.size());
    if (loop_.control.cheapest()) {
      const std::vector<double> costs = loop_.control.cost_state();
      w.add_array("control.costs", costs.data(), costs.size());
    }
    // Each rank its own particles (the writer puts them in rank order).
    const std::size_t n = P.size();
    w.add_particles("id", P.ids().data(), n);
    for (const auto& f : P.fields())
      if (f.keep == Keep::carried) w.add_particles("field." + f.name, f.values.data(), n);
    const Communicator& comm = P.comm();
    if (!comm.distributed()) return;
    // The ranks' counts and the partition, for a restart on as many ranks.
    std::vector<double> each(std::size_t(comm.size()), 0.0);
    each[std::size_t(comm.rank())] = double(n);
    comm.sum(each.data(), each.size());
    const std::vector<std::uint64_t> ranks(each.begin(), each.end());
    w.add_array("decomposition.counts", ranks.data(), ranks.size());
    const std::vector<double> part = P.distribution() ? P.distribution()->partition_state() : std::vector<double>{};
    w.add_array("decomposition.partition", part.data(), part.size());
  }

  // Each rank reads its share of the particles only (and checks them with the others).
  void restore(const CheckpointReader& r) override {
    Particles<Real, Dim>& P = loop_.particles();
    if (r.real_bytes() != sizeof(Real) || r.dim() != std::uint32_t(Dim)) r.fail("precision or dimension mismatch");
    const std::uint64_t n = r.particles();
    const std::size_t scene_count = std::size_t(P.comm().sum((long long)P.size()));
    if (n != scene_count) r.fail("holds " + std::to_string(n) + " particles, the scene has " + std::to_string(scene_count));
    const auto ledger = r.array<double>("ledger", 7);
    const auto counts = r.array<long>("counts", 6);
    loop_.clock.t = ledger[0];
    Ledger& l = loop_.ledger;
    l.E0 = ledger[1];
    l.ek_int = ledger[2];
    l.ec_int = ledger[3];
    l.momentum_scale = ledger[4];
    l.max_state_vs_int = ledger[5];
    l.max_momentum = ledger[6];
    loop_.clock.step = counts[0];
    loop_.stats.sweeps = counts[1];
    loop_.stats.sorts = counts[2];
    loop_.stats.unconverged = counts[3];
    loop_.stats.iters_total = counts[4];
    loop_.stats.iters_max = int(counts[5]);
    loop_.stats.worst_residual = r.array<double>("worst_residual", 1)[0];
    const auto cr = r.array<double>("control.reals", 3);
    const auto cc = r.array<long>("control.counts", 5);
    loop_.control.set_state({cr[0], cr[1], cr[2]}, {cc[0], cc[1], cc[2], cc[3], cc[4]});
    if (loop_.control.cheapest() && r.has("control.costs"))
      loop_.control.set_cost_state(r.array<double>("control.costs", r.blob("control.costs").size() / sizeof(double)));
    // This rank's share: all of them on one rank; distributed, the checkpointed run's own shares
    // on as many ranks as it had (and its partition), else an even split.
    std::size_t first = 0, count = n;
    const Communicator& comm = P.comm();
    if (comm.distributed()) {
      const auto share = shares(r, n);
      first = share[std::size_t(comm.rank())];
      count = share[std::size_t(comm.rank()) + 1] - first;
      for (auto& f : P.fields()) f.values.resize(count);
      P.ids().resize(count);
      P.reset_owned(count);
      if (Distribution<Real, Dim>* D = P.distribution()) {
        const bool same = r.has("decomposition.counts") &&
                          r.blob("decomposition.counts").size() == std::size_t(comm.size()) * sizeof(std::uint64_t);
        D->set_partition_state(same && r.has("decomposition.partition")
                                   ? r.array<double>("decomposition.partition",
                                                     r.blob("decomposition.partition").size() / sizeof(double))
                                   : std::vector<double>{});
      }
    }
    r.read_particles("id", first, count, P.ids().data());
    for (auto& f : P.fields())
      if (f.keep == Keep::carried) r.read_particles("field." + f.name, first, count, f.values.data());
    r.verify();
    if (!ids_are_a_permutation(comm, P.ids().data(), count, n)) r.fail("particle ids are not a permutation");
    const auto& C = P;
    try {
      check_physical<Real, Dim>(C[P.x()], C[P.u()], C[P.rho()], P.size(), "the saved state", comm);
    } catch (const Diverged& e) {
      r.fail(e.what());
    }
    l.now = loop_.model().energies(P);
  }

 private:
  // Whether the ids of all ranks (count here, n in all) are 0 .. n-1, each once: all below n, and
  // or-ed over the ranks every one present, in blocks, so that no rank holds a bitmap of all n.
  static bool ids_are_a_permutation(const Communicator& comm, const std::uint32_t* id, std::size_t count,
                                    std::uint64_t n) {
    if (comm.any(std::any_of(id, id + count, [n](std::uint32_t v) { return v >= n; }))) return false;
    std::vector<std::uint32_t> sorted(id, id + count);
    std::sort(sorted.begin(), sorted.end());
    constexpr std::uint64_t block = std::uint64_t(1) << 26;  // ids a round: 8 MiB of bits
    std::vector<std::uint64_t> bits;
    std::size_t k = 0;
    for (std::uint64_t lo = 0; lo < n; lo += block) {
      const std::uint64_t hi = std::min(n, lo + block);
      bits.assign(std::size_t((hi - lo + 63) / 64), 0);
      for (; k < sorted.size() && sorted[k] < hi; ++k) bits[(sorted[k] - lo) / 64] |= std::uint64_t(1) << ((sorted[k] - lo) % 64);
      comm.bit_or(bits.data(), bits.size());
      for (std::size_t w = 0; w < bits.size(); ++w) {
        const std::uint64_t in_word = std::min<std::uint64_t>(64, hi - lo - 64 * w);
        if (bits[w] != (in_word == 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << in_word) - 1)) return false;
      }
    }
    return true;
  }

  // The first particle of every rank's share, and the end: [share[r], share[r + 1]).
  std::vector<std::size_t> shares(const CheckpointReader& r, std::size_t n) const {
    const int R = loop_.particles().comm().size();
    std::vector<std::size_t> s(std::size_t(R) + 1, 0);
    if (r.has("decomposition.counts") && r.blob("decomposition.counts").size() == std::size_t(R) * sizeof(std::uint64_t)) {
      const auto c = r.array<std::uint64_t>("decomposition.counts", std::size_t(R));
      for (int k = 0; k < R; ++k) s[std::size_t(k) + 1] = s[std::size_t(k)] + std::size_t(c[std::size_t(k)]);
      if (s.back() != n) r.fail("the ranks' counts do not add up to the particles");
      return s;
    }
    for (int k = 0; k <= R; ++k) s[std::size_t(k)] = std::size_t((unsigned long long)n * unsigned(k) / unsigned(R));
    return s;
  }

  RunLoop<Real, Dim>& loop_;
};

}  // namespace impsph
