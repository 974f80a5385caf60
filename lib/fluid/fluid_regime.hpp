#pragma once
// Which form of the fluid momentum equation a cell takes (docs/fluid.md, "Regimes"), and the
// fluid's boundary conditions per side of the grid.
//
// Dynamic: the full locally averaged equations (fluid inertia, advection, viscosity, drag).
// Drained: the pore fluid has no inertia of its own: Darcy drag balances the excess-pressure
// gradient, with storage from the fluid's compressibility (the u-p form of Biot's equations without
// the relative-acceleration term; Zienkiewicz, Chang & Bettess 1980, Geotechnique 30:385). The pore
// water's mass rides with the skeleton instead: each disk's inertial mass gains its share of the
// cell's pore water (drained_added_mass_density), its weight does not.
//
// The weight w of the dynamic form goes from 0 (dense soil) to 1 (open water) across a band of the
// 3D porosity with a C1 smoothstep, so that nothing jumps when disks cross it.
#include <algorithm>
#include <stdexcept>
#include <string>

namespace mhslide {

enum class FluidRegime { automatic, dynamic, drained };

struct FluidRegimeParams {
  FluidRegime regime = FluidRegime::automatic;
  // eps_3D at and below which a cell is drained (w = 0); the packed slope sits near 0.40.
  double drained_porosity = 0.60;
  // eps_3D at and above which a cell is dynamic (w = 1); a loose debris flow stays below it.
  double dynamic_porosity = 0.90;
};

inline FluidRegime parse_fluid_regime(const std::string& s) {
  if (s == "auto") return FluidRegime::automatic;
  if (s == "dynamic") return FluidRegime::dynamic;
  if (s == "drained") return FluidRegime::drained;
  throw std::invalid_argument("fluid_regime must be auto, dynamic or drained (got '" + s + "')");
}
inline const char* fluid_regime_name(FluidRegime r) {
  return r == FluidRegime::automatic ? "auto" : (r == FluidRegime::dynamic ? "dynamic" : "drained");
}

// Weight of the fluid's own inertia (and of its advection and viscosity) in a cell of porosity eps:
// 1 dynamic, 0 drained. `drained` drains every cell that holds solid; a cell without solid keeps its
// inertia in every regime (there is no drag to balance the pressure gradient there).
inline double fluid_inertia_weight(const FluidRegimeParams& p, double eps) {
  if (p.regime == FluidRegime::dynamic || eps >= 1.0) return 1.0;
  if (p.regime == FluidRegime::drained) return 0.0;
  const double s = std::clamp((eps - p.drained_porosity) / (p.dynamic_porosity - p.drained_porosity), 0.0, 1.0);
  return s * s * (3.0 - 2.0 * s);
}

// The pore water that rides with the disks of a cell, per unit disk area (kg/m^3): the cell's
// drained share of its fluid mass, (1 - w) eps_3D rho_f A_cell, over the cell's solid area
// (1 - eps_2D) A_cell. A disk of radius r then carries m_w = this x pi r^2, and its inertia factor
// m/(m + m_w) = rho_s/(rho_s + this) needs no radius.
inline double drained_added_mass_density(double weight, double eps_3d, double solid_fraction_2d, double fluid_density) {
  if (weight >= 1.0 || solid_fraction_2d <= 0.0) return 0.0;
  return (1.0 - weight) * eps_3d * fluid_density / solid_fraction_2d;
}

// Boundary of the fluid grid on one side. pressure: p' = excess_pressure there (0 is the static
// hydraulic pressure, the default; nonzero imposes an excess head: seepage, heave). impervious: no
// flow through the side (zero normal velocity; the pressure's normal gradient is then zero).
enum class BoundaryKind { pressure, impervious };
struct FluidBoundary {
  BoundaryKind kind = BoundaryKind::pressure;
  double excess_pressure = 0.0;  // Pa, for kind == pressure
};
// The four sides of the grid.
enum Side { kLeft = 0, kRight = 1, kBottom = 2, kTop = 3 };

}  // namespace mhslide
