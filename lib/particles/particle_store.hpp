#pragma once
// Structure-of-arrays store of the disks. Disks have unit thickness (1 m, docs/physics.md decisions):
// mass rho*pi*r^2, moment of inertia m r^2/2. Forces and energies are per metre of thickness.
#include <cstdint>
#include <vector>

namespace mhslide {

struct ParticleStore {
  std::vector<uint64_t> id;       // stable across stages
  std::vector<double> x, y;       // m
  std::vector<double> vx, vy;     // m/s
  std::vector<double> angle;      // rad
  std::vector<double> omega;      // rad/s (counter-clockwise positive)
  std::vector<double> radius;     // m
  std::vector<double> density;    // kg/m^3
  std::vector<int32_t> zone;      // 0 ground, 1 MH-bearing layer
  std::vector<int32_t> monitor;   // 0 none, 1..4 = A..D

  // Derived and working arrays (not stored in state files).
  std::vector<double> mass, inv_mass, inv_inertia;  // kg, 1/kg, 1/(kg m^2)
  std::vector<double> fx, fy, torque;               // N/m, N m/m: contact forces of this step
  std::vector<double> vx_pred, vy_pred, omega_pred; // velocity estimate at the end of the step

  std::size_t size() const { return id.size(); }
  void add(uint64_t pid, double px, double py, double r, double rho, double pvx = 0.0, double pvy = 0.0,
           double pomega = 0.0, double pangle = 0.0, int32_t pzone = 0, int32_t pmonitor = 0);
  // Recomputes mass and inertia from radius and density and sizes the working arrays.
  void update_derived();
  // Applies a permutation: new position k holds the particle that was at order[k].
  void permute(const std::vector<uint32_t>& order);
  // Removes the particles with keep[k] == 0; returns how many were removed.
  std::size_t compact(const std::vector<uint8_t>& keep);
  void clear();
  uint64_t next_id() const;
  double total_mass() const;
  double kinetic_energy_translational() const;  // J/m
  double kinetic_energy_rotational() const;     // J/m
};

double disk_mass(double radius, double density);     // rho pi r^2 (per metre)
double disk_inertia(double radius, double density);  // m r^2 / 2

}  // namespace mhslide
