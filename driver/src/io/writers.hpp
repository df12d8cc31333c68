#pragma once
// The writers of a run's files, as observers of the run loop, and the parts of a checkpoint.
//
//   energy.csv     one row per step (and step 0): the state energy, the integrated energy, powers
//   solver.csv     one row per step: iterations, sweeps, residuals, convergence, solver counts
//   residuals.csv  every fixed-point iteration's residual (--log-residuals)
//   error.csv      one row per step (and step 0): errors against the scene's exact solution
//   particles.pvd + vtk/particles_NNNNNN.vtp   snapshots (--vtk-every)
//
// Everything a restart must continue with is a Persistent part: the run loop's clock, ledger,
// statistics and carried particle fields, and each writer's own state.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "io/checkpoint.hpp"
#include "io/output.hpp"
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
    "step,iters,sweeps,residual,residual_max,residual_power,converged,relax_factor,sorts,restarts,backtracks,dt,rejected";
inline constexpr const char* residual_header = "step,iter,residual";
inline constexpr const char* error_header = "step,t,t_c0,u_l2,rho_l2";

// A table of the run, appended to its file (buffered until flush()). A checkpoint records its
// length and checksum; a restart finds that prefix in the checkpointed run's file and continues
// after it, so the continued table equals the uninterrupted run's byte for byte.
class Table : public Persistent {
 public:
  Table(std::string file, const char* header) : file_(std::move(file)), rows_(std::string(header) + "\n") {}
  void add_row(const std::string& row) { rows_.add(row + "\n"); }
  const std::string& file() const { return file_; }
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
};

template <class Real, int Dim>
class EnergyTable final : public Table, public RunObserver<Real, Dim> {
 public:
  // time_unit: t_c0 = t / time_unit.
  explicit EnergyTable(double c0, double length) : Table("energy.csv", energy_header), c0_(c0), length_(length) {}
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
  SolverTable() : Table("solver.csv", solver_header) {}
  void on_step(const RunLoop<Real, Dim>& loop, const StepReport& r, double dt) override {
    add_row(fmt::format("{},{},{},{:.9e},{:.9e},{:.9e},{},{:.17g},{},{},{},{:.17g},{}", loop.clock.step, r.iters,
                        r.sweeps, r.residual, r.residual_max, r.residual_power, r.converged ? 1 : 0, r.relax_factor,
                        r.sorts, r.solver.restarts, r.solver.backtracks, dt, r.rejected));
  }
};

template <class Real, int Dim>
class ResidualLog final : public Table, public RunObserver<Real, Dim> {
 public:
  explicit ResidualLog(bool enabled) : Table("residuals.csv", residual_header), enabled_(enabled) {}
  void on_iteration(long step, int it, double r) override {
    if (enabled_) add_row(fmt::format("{},{},{:.9e}", step, it, r));
  }
  // The rows of a completed step (rejected attempts included) are kept; an interrupted one's
  // are dropped with rollback().
  void on_step(const RunLoop<Real, Dim>&, const StepReport&, double) override { commit(); }
  bool enabled() const { return enabled_; }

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
  const auto s = deterministic_sums<3>(P.size(), [&](std::size_t i) {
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
  ErrorTable(ExactSolution exact, double c0, double length)
      : Table("error.csv", error_header), exact_(std::move(exact)), c0_(c0), length_(length) {}
  bool enabled() const { return bool(exact_); }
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
    if (enabled()) pvd_.create(dir_ / "particles.pvd");
  }
  // A restart: particles.pvd continued from the checkpointed run's in source_dir; in another
  // directory the snapshots it lists are linked (or copied) into vtk/ too.
  void resume(const fs::path& source_dir) {
    if (!enabled() && saved_[0] == 0) return;
    if (saved_[0] == 0) {  // the checkpointed run wrote no snapshots
      pvd_.create(dir_ / "particles.pvd");
      return;
    }
    pvd_.resume(dir_ / "particles.pvd", source_dir / "particles.pvd", saved_[0], saved_[1]);
    std::error_code ec;
    if (fs::equivalent(dir_, source_dir, ec)) return;
    const std::string text = pvd_.read_content();
    for (std::size_t at = text.find("file=\""); at != std::string::npos; at = text.find("file=\"", at + 1)) {
      const std::size_t b = at + 6, e = text.find('"', b);
      const std::string rel = text.substr(b, e - b);
      if (snapshot_step(fs::path(rel).filename().string()) < 0) continue;
      const fs::path from = source_dir / rel, to = dir_ / rel;
      if (fs::exists(to, ec)) continue;
      fs::create_hard_link(from, to, ec);
      if (ec) fs::copy_file(from, to, ec);
      if (ec) throw std::runtime_error(fmt::format("cannot copy {} to {}: {}", from.string(), to.string(), ec.message()));
    }
  }

  void verify_resumable(const fs::path& source_dir) const {
    if (saved_[0] > 0) pvd_.verify(source_dir / "particles.pvd", saved_[0], saved_[1]);
  }

  void on_step(const RunLoop<Real, Dim>& loop, const StepReport&, double) override {
    if (every_ > 0 && loop.clock.step % every_ == 0) write(loop);
  }
  // The last state of a run that reached its end.
  void finish(const RunLoop<Real, Dim>& loop) {
    if (every_ > 0 && last_step_ != loop.clock.step) write(loop);
  }

  void write(const RunLoop<Real, Dim>& loop) {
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
  // Positions and fields in the scene's original particle order.
  static VtkSnapshot snapshot(const RunLoop<Real, Dim>& loop) {
    const Particles<Real, Dim>& P = loop.particles();
    const std::size_t n = P.size();
    const auto x = P[P.x()], u = P[P.u()];
    const Real* rho = P[P.rho()];
    const auto& id = P.ids();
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
      v.id[o] = std::uint32_t(o);
    }
    return v;
  }

  fs::path dir_;
  long every_;
  long last_step_ = -1;
  AppendedFile pvd_;
  std::array<std::uint64_t, 2> saved_{};
};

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
    const std::uint64_t n = P.size();
    w.add_array("n", &n, 1);
    w.add_array("id", P.ids().data(), P.size());
    for (const auto& f : P.fields())
      if (f.keep == Keep::carried) w.add_array("field." + f.name, f.values.data(), f.values.size());
  }

  void restore(const CheckpointReader& r) override {
    Particles<Real, Dim>& P = loop_.particles();
    if (r.real_bytes() != sizeof(Real) || r.dim() != std::uint32_t(Dim)) r.fail("precision or dimension mismatch");
    const auto n = r.array<std::uint64_t>("n", 1)[0];
    if (n != P.size()) r.fail("holds " + std::to_string(n) + " particles, the scene has " + std::to_string(P.size()));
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
    const auto id = r.array<std::uint32_t>("id", P.size());
    std::vector<bool> seen(P.size(), false);
    for (std::size_t i = 0; i < P.size(); ++i) {
      if (id[i] >= P.size() || seen[id[i]]) r.fail("particle ids are not a permutation");
      seen[id[i]] = true;
    }
    std::copy(id.begin(), id.end(), P.ids().begin());
    for (auto& f : P.fields()) {
      if (f.keep != Keep::carried) continue;
      const auto v = r.array<Real>("field." + f.name, P.size());
      std::copy(v.begin(), v.end(), f.values.begin());
    }
    const auto& C = P;
    try {
      check_physical<Real, Dim>(C[P.x()], C[P.u()], C[P.rho()], P.size(), "the saved state");
    } catch (const Diverged& e) {
      r.fail(e.what());
    }
    l.now = loop_.model().energies(P);
  }

 private:
  RunLoop<Real, Dim>& loop_;
};

}  // namespace impsph
