#include "particles/particle_store.hpp"

#include <algorithm>

#include "core/constants.hpp"

namespace mhslide {

double disk_mass(double radius, double density) { return density * kPi * radius * radius; }
double disk_inertia(double radius, double density) { return 0.5 * disk_mass(radius, density) * radius * radius; }

void ParticleStore::add(uint64_t pid, double px, double py, double r, double rho, double pvx, double pvy,
                        double pomega, double pangle, int32_t pzone, int32_t pmonitor) {
  id.push_back(pid);
  x.push_back(px);
  y.push_back(py);
  vx.push_back(pvx);
  vy.push_back(pvy);
  angle.push_back(pangle);
  omega.push_back(pomega);
  radius.push_back(r);
  density.push_back(rho);
  zone.push_back(pzone);
  monitor.push_back(pmonitor);
}

void ParticleStore::update_derived() {
  const std::size_t n = size();
  mass.resize(n);
  inv_mass.resize(n);
  inv_inertia.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    mass[i] = disk_mass(radius[i], density[i]);
    inv_mass[i] = 1.0 / mass[i];
    inv_inertia[i] = 1.0 / disk_inertia(radius[i], density[i]);
  }
  fx.assign(n, 0.0);
  fy.assign(n, 0.0);
  torque.assign(n, 0.0);
  vx_pred = vx;
  vy_pred = vy;
  omega_pred = omega;
}

namespace {
template <class T>
void apply_order(std::vector<T>& v, const std::vector<uint32_t>& order, std::vector<T>& scratch) {
  if (v.size() != order.size()) return;
  scratch.resize(v.size());
  for (std::size_t k = 0; k < order.size(); ++k) scratch[k] = v[order[k]];
  v.swap(scratch);
}
template <class T>
void apply_keep(std::vector<T>& v, const std::vector<uint8_t>& keep) {
  if (v.size() != keep.size()) return;
  std::size_t w = 0;
  for (std::size_t k = 0; k < v.size(); ++k)
    if (keep[k]) v[w++] = v[k];
  v.resize(w);
}
}  // namespace

void ParticleStore::permute(const std::vector<uint32_t>& order) {
  std::vector<double> sd;
  std::vector<uint64_t> su;
  std::vector<int32_t> si;
  apply_order(id, order, su);
  for (auto* v : {&x, &y, &vx, &vy, &angle, &omega, &radius, &density, &mass, &inv_mass, &inv_inertia, &fx, &fy,
                  &torque, &vx_pred, &vy_pred, &omega_pred})
    apply_order(*v, order, sd);
  apply_order(zone, order, si);
  apply_order(monitor, order, si);
}

std::size_t ParticleStore::compact(const std::vector<uint8_t>& keep) {
  std::size_t before = size();
  apply_keep(id, keep);
  for (auto* v : {&x, &y, &vx, &vy, &angle, &omega, &radius, &density, &mass, &inv_mass, &inv_inertia, &fx, &fy,
                  &torque, &vx_pred, &vy_pred, &omega_pred})
    apply_keep(*v, keep);
  apply_keep(zone, keep);
  apply_keep(monitor, keep);
  return before - size();
}

void ParticleStore::clear() { *this = ParticleStore{}; }

uint64_t ParticleStore::next_id() const {
  uint64_t m = 0;
  for (auto v : id) m = std::max(m, v);
  return id.empty() ? 1 : m + 1;
}

double ParticleStore::total_mass() const {
  double s = 0;
  for (std::size_t i = 0; i < size(); ++i) s += disk_mass(radius[i], density[i]);
  return s;
}

double ParticleStore::kinetic_energy_translational() const {
  double s = 0;
  for (std::size_t i = 0; i < size(); ++i) s += 0.5 * disk_mass(radius[i], density[i]) * (vx[i] * vx[i] + vy[i] * vy[i]);
  return s;
}

double ParticleStore::kinetic_energy_rotational() const {
  double s = 0;
  for (std::size_t i = 0; i < size(); ++i) s += 0.5 * disk_inertia(radius[i], density[i]) * omega[i] * omega[i];
  return s;
}

}  // namespace mhslide
