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
#include <array>
#include <cstddef>
#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "impsph/aligned.hpp"

namespace impsph {

// An allocation that failed, named: what needed the memory and how much (a std::bad_alloc).
class OutOfMemory : public std::bad_alloc {
 public:
  explicit OutOfMemory(std::string what) : what_(std::move(what)) {}
  const char* what() const noexcept override { return what_.c_str(); }

 private:
  std::string what_;
};

struct FieldId {
  int index = -1;
};

template <int Dim>
using VectorId = std::array<FieldId, std::size_t(Dim)>;

enum class Keep {
  scratch,  // rebuilt within a step
  carried,  // part of the state the next step starts from: checkpointed
};

// What the solvers see of the container: they work on flat arrays and know nothing of Dim.
template <class Real>
class FieldStore {
 public:
  virtual ~FieldStore() = default;
  virtual FieldId add(const std::string& name, Keep keep) = 0;
  virtual Real* data(FieldId f) = 0;
  virtual std::size_t size() const = 0;
};

template <class Real, int Dim>
class Particles final : public FieldStore<Real> {
 public:
  struct Field {
    std::string name;
    Keep keep;
    AlignedVector<Real> values;
  };

  explicit Particles(std::size_t n = 0) : n_(n), id_(n) {
    x_ = add_vector("x", Keep::carried, /*position=*/true);
    for (int d = 0; d < Dim; ++d) u_[d] = add("u" + std::to_string(d), Keep::carried);
    rho_ = add("rho", Keep::carried);
    m_ = add("m", Keep::carried);
    for (std::size_t i = 0; i < n; ++i) id_[i] = std::uint32_t(i);
  }

  std::size_t size() const override { return n_; }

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
  // of an update) stay valid and see the new order.
  void apply(const std::vector<std::size_t>& perm) {
    if (perm.size() != n_) throw std::logic_error("a permutation of the wrong length");
    tmp_.resize(n_);
    const long long n = (long long)n_;
    for (Field& f : fields_) {
      Real* v = f.values.data();
      Real* t = tmp_.data();
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < n; ++i) t[i] = v[perm[std::size_t(i)]];
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < n; ++i) v[i] = t[i];
    }
    std::vector<std::uint32_t> ids(n_);
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < n; ++i) ids[std::size_t(i)] = id_[perm[std::size_t(i)]];
    id_.swap(ids);
  }

  // The carried fields and the ids (the order included): what a step that is rolled back must
  // find again. Scratch fields are rebuilt by every step and are not kept.
  struct Snapshot {
    std::vector<AlignedVector<Real>> carried;
    std::vector<std::uint32_t> ids;
  };
  void save(Snapshot& s) const {
    s.carried.resize(fields_.size());
    for (std::size_t k = 0; k < fields_.size(); ++k)
      if (fields_[k].keep == Keep::carried) s.carried[k] = fields_[k].values;
    s.ids = id_;
  }
  void restore(const Snapshot& s) {
    for (std::size_t k = 0; k < fields_.size(); ++k)
      if (fields_[k].keep == Keep::carried) fields_[k].values = s.carried[k];
    id_ = s.ids;
  }

  const std::vector<Field>& fields() const { return fields_; }
  std::vector<Field>& fields() { return fields_; }

 private:
  std::size_t n_;
  std::vector<Field> fields_;
  std::vector<std::uint32_t> id_;
  std::vector<VectorId<Dim>> positions_;
  VectorId<Dim> x_, u_;
  FieldId rho_, m_;
  AlignedVector<Real> tmp_;
};

}  // namespace impsph
