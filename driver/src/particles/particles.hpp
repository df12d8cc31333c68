#pragma once
// The particles: one owning container of named per-particle fields, in structure-of-arrays form.
//
// The state (positions x, velocities u, densities rho, masses m, ids) and every module's scratch
// (an integrator's rates and mid state, a solver's history) are fields registered here by name.
// Modules keep handles, never pointers: they look their arrays up at every call, so when the
// neighbour search reorders the particles, apply() permutes every field in one place and nothing
// is left pointing at stale data. Fields marked carried are what the next step depends on; the
// checkpoint saves exactly those (by name), so nothing is listed twice. Vector fields registered
// as positions (the state's x, a mid-point or stage copy) are the ones a periodic wrap shifts
// together (Neighbourhood::prepare).
//
// Distributed runs (particles/distribution.hpp): a rank holds its owned particles, [0, size()),
// and while a halo exists ghosts after them, [size(), n_total()). Only the fields a sweep reads
// have ghost entries (with_ghosts(): the neighbourhood marks and fills them); every other field
// has exactly size() values, so a solver's arrays never move when the halo changes. A field with
// ghost entries may move at a sort (its ghost part is resized): nobody keeps pointers into it
// across calls. Migration replaces the owned set at the first sort of a step (reset_owned()).
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "impsph/aligned.hpp"
#include "errors.hpp"
#include "parallel/communicator.hpp"

namespace impsph {

template <class Real, int Dim>
class Distribution;

struct FieldId {
  int index = -1;
};

template <int Dim>
using VectorId = std::array<FieldId, std::size_t(Dim)>;

enum class Keep {
  scratch,  // rebuilt within a step
  carried,  // part of the state the next step starts from: checkpointed
  // Scratch that a step writes before it reads it (a solver's history): meaningless at a step's
  // first sort, which does not reorder it; later sorts within the step do.
  step_history,
};

// What the solvers see of the container: they work on flat arrays and know nothing of Dim.
template <class Real>
class FieldStore {
 public:
  virtual ~FieldStore() = default;
  virtual FieldId add(const std::string& name, Keep keep) = 0;
  virtual Real* data(FieldId f) = 0;
  virtual std::size_t size() const = 0;
  // The ranks the particles are spread over: the solvers' sums go through it.
  virtual const Communicator& comm() const { return serial_communicator(); }
};

template <class Real, int Dim>
class Particles final : public FieldStore<Real> {
 public:
  struct Field {
    std::string name;
    Keep keep;
    AlignedVector<Real> values;
    bool ghosted = false;  // has ghost entries: values.size() == n_total()
  };

  explicit Particles(std::size_t n = 0) : n_(n), id_(n) {
    x_ = add_vector("x", Keep::carried, /*position=*/true);
    for (int d = 0; d < Dim; ++d) u_[d] = add("u" + std::to_string(d), Keep::carried);
    rho_ = add("rho", Keep::carried);
    m_ = add("m", Keep::carried);
    for (std::size_t i = 0; i < n; ++i) id_[i] = std::uint32_t(i);
  }

  // The owned particles (all of them on one rank).
  std::size_t size() const override { return n_; }
  // Owned and ghosts.
  std::size_t n_total() const { return n_ + n_ghost_; }
  std::size_t n_ghost() const { return n_ghost_; }

  const Communicator& comm() const override { return *comm_; }
  void set_comm(const Communicator& c) { comm_ = &c; }
  // How the particles are spread over the ranks (null on one rank).
  Distribution<Real, Dim>* distribution() const { return dist_.get(); }
  void set_distribution(std::shared_ptr<Distribution<Real, Dim>> d) { dist_ = std::move(d); }

  // The field with ghost entries from now on: sized n_total() (the ghost values are what the
  // halo last put there, or zero).
  Real* with_ghosts(FieldId f) {
    Field& fd = fields_[std::size_t(f.index)];
    fd.ghosted = true;
    if (fd.values.size() != n_total()) fd.values.resize(n_total(), Real(0));
    return fd.values.data();
  }
  // The halo holds g ghosts: every field with ghost entries is resized.
  void set_ghosts(std::size_t g) {
    n_ghost_ = g;
    for (Field& f : fields_)
      if (f.ghosted) f.values.resize(n_total(), Real(0));
  }
  // Migration left n owned particles in every field (each resized to n by the caller) and ids.
  void reset_owned(std::size_t n) {
    for (const Field& f : fields_)
      if (f.values.size() != n) throw std::logic_error("particle field '" + f.name + "' not migrated");
    if (id_.size() != n) throw std::logic_error("particle ids not migrated");
    n_ = n;
    n_ghost_ = 0;
  }

  FieldId add(const std::string& name, Keep keep) override {
    for (const Field& f : fields_)
      if (f.name == name) throw std::logic_error("particle field '" + name + "' registered twice");
    try {
      fields_.push_back({name, keep, AlignedVector<Real>(n_, Real(0))});
    } catch (const std::bad_alloc&) {
      throw OutOfMemory("out of memory for the particle field '" + name + "': " + std::to_string(n_) + " values of " +
                        std::to_string(sizeof(Real)) + " bytes (" + std::to_string(n_ * sizeof(Real) >> 20) +
                        " MiB), after " + std::to_string(fields_.size()) + " fields");
    }
    return FieldId{int(fields_.size()) - 1};
  }
  // position: the field holds positions (shifted with x when a periodic axis wraps).
  VectorId<Dim> add_vector(const std::string& name, Keep keep, bool position = false) {
    VectorId<Dim> v;
    for (int d = 0; d < Dim; ++d) v[d] = add(name + std::to_string(d), keep);
    if (position) positions_.push_back(v);
    return v;
  }
  // Every vector field registered as positions, the state's x first.
  const std::vector<VectorId<Dim>>& positions() const { return positions_; }

  Real* data(FieldId f) override { return fields_[std::size_t(f.index)].values.data(); }
  const Real* data(FieldId f) const { return fields_[std::size_t(f.index)].values.data(); }
  Real* operator[](FieldId f) { return data(f); }
  const Real* operator[](FieldId f) const { return data(f); }
  std::array<Real*, Dim> operator[](const VectorId<Dim>& v) {
    std::array<Real*, Dim> p;
    for (int d = 0; d < Dim; ++d) p[d] = data(v[d]);
    return p;
  }
  std::array<const Real*, Dim> operator[](const VectorId<Dim>& v) const {
    std::array<const Real*, Dim> p;
    for (int d = 0; d < Dim; ++d) p[d] = data(v[d]);
    return p;
  }

  // The state's fields.
  const VectorId<Dim>& x() const { return x_; }
  const VectorId<Dim>& u() const { return u_; }
  FieldId rho() const { return rho_; }
  FieldId m() const { return m_; }
  // Index in the scene's original order.
  std::vector<std::uint32_t>& ids() { return id_; }
  const std::vector<std::uint32_t>& ids() const { return id_; }

  // Exchanges two fields' values in O(1) (e.g. an iterate and the map's value): the two names
  // trade storage, so arrays looked up before refer to the other name afterwards.
  void swap(FieldId a, FieldId b) { std::swap(fields_[std::size_t(a.index)].values, fields_[std::size_t(b.index)].values); }

  // Reorders every field and the ids: new[i] = old[perm[i]]. In place: a field's storage never
  // moves once registered, so arrays looked up before a re-sort (e.g. by a solver in the middle
  // of an update) stay valid and see the new order. With ghosts, perm covers n_total() (owned
  // among themselves first): fields without ghost entries take its owned part.
  // step_start: the first sort of a step, which leaves the Keep::step_history fields alone.
  void apply(const std::vector<std::size_t>& perm, bool step_start = false) {
    if (perm.size() != n_total()) throw std::logic_error("a permutation of the wrong length");
    tmp_.resize(n_total());
    for (Field& f : fields_) {
      if (step_start && f.keep == Keep::step_history) continue;
      const long long n = (long long)f.values.size();
      Real* v = f.values.data();
      Real* t = tmp_.data();
#pragma omp parallel
      {
#pragma omp for schedule(static)
        for (long long i = 0; i < n; ++i) t[i] = v[perm[std::size_t(i)]];
#pragma omp for schedule(static)
        for (long long i = 0; i < n; ++i) v[i] = t[i];
      }
    }
    const long long n = (long long)n_;
    std::vector<std::uint32_t> ids(n_);
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < n; ++i) ids[std::size_t(i)] = id_[perm[std::size_t(i)]];
    id_.swap(ids);
  }

  // The carried fields and the ids (the order included): what a step that is rolled back must
  // find again. Scratch fields are rebuilt by every step and are not kept.
  // Distributed, the owned set itself (a migration may have changed it): the ghosts are dropped.
  struct Snapshot {
    std::vector<AlignedVector<Real>> carried;
    std::vector<std::uint32_t> ids;
    std::size_t n = 0;
  };
  void save(Snapshot& s) const {
    s.carried.resize(fields_.size());
    for (std::size_t k = 0; k < fields_.size(); ++k)
      if (fields_[k].keep == Keep::carried) s.carried[k].assign(fields_[k].values.begin(), fields_[k].values.begin() + long(n_));
    s.ids = id_;
    s.n = n_;
  }
  void restore(const Snapshot& s) {
    n_ = s.n;
    n_ghost_ = 0;
    for (std::size_t k = 0; k < fields_.size(); ++k) {
      if (fields_[k].keep == Keep::carried) fields_[k].values = s.carried[k];
      fields_[k].values.resize(n_);
    }
    id_ = s.ids;
  }

  const std::vector<Field>& fields() const { return fields_; }
  std::vector<Field>& fields() { return fields_; }

 private:
  std::size_t n_, n_ghost_ = 0;
  const Communicator* comm_ = &serial_communicator();
  std::shared_ptr<Distribution<Real, Dim>> dist_;
  std::vector<Field> fields_;
  std::vector<std::uint32_t> id_;
  std::vector<VectorId<Dim>> positions_;
  VectorId<Dim> x_, u_;
  FieldId rho_, m_;
  AlignedVector<Real> tmp_;
};

}  // namespace impsph
