#include "scene/bonding.hpp"

#include <algorithm>
#include <cmath>

#include "core/constants.hpp"

namespace mhslide {

double median_diameter(const ParticleStore& p) {
  std::vector<double> d(p.radius.begin(), p.radius.end());
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return 2.0 * d[d.size() / 2];
}

double mean_disk_area(const ParticleStore& p) {
  double s = 0;
  for (double r : p.radius) s += kPi * r * r;
  return p.size() ? s / static_cast<double>(p.size()) : 0.0;
}

namespace {

// Elastic normal force of an unbonded contact at its current overlap (without touching history).
double current_normal_force(const UnbondedJiangParams& law, double overlap, double max_overlap) {
  double m = max_overlap;
  return hysteretic_normal_force({law.normal_stiffness, law.plastic_ratio}, overlap, m);
}

template <class Visit>
void for_each_pair(DemSystem& sys, Visit visit) {
  auto& c = sys.contacts;
  auto& p = sys.particles;
  for (uint32_t i = 0; i + 1 < c.start.size(); ++i)
    for (uint32_t e = c.start[i]; e < c.start[i + 1]; ++e) {
      const uint32_t j = c.partner[e];
      const double dx = p.x[j] - p.x[i], dy = p.y[j] - p.y[i];
      const double overlap = p.radius[i] + p.radius[j] - std::sqrt(dx * dx + dy * dy);
      visit(i, j, overlap, c.history[e]);
    }
}

}  // namespace

BondInstallReport install_contact_bonds(DemSystem& sys, const ContactBondParams& p, const PairFilter& filter) {
  BondInstallReport rep;
  const auto& law = sys.settings.jiang;
  for_each_pair(sys, [&](uint32_t i, uint32_t j, double overlap, ContactHistory& h) {
    if (overlap < 0.0 || h.bond >= 0 || !filter(i, j)) return;
    BondState b;
    b.kind = kContactBond;
    b.normal_stiffness = law.normal_stiffness;
    b.shear_stiffness = law.shear_stiffness;
    b.tensile_strength = p.normal_strength;
    b.shear_strength = p.shear_strength;
    b.normal_force = current_normal_force(law, overlap, h.max_overlap);
    b.zero_force_overlap = overlap - b.normal_force / b.normal_stiffness;
    b.shear_force = h.shear_force;
    h.bond = static_cast<int32_t>(sys.bonds.size());
    sys.bonds.push_back(b);
    ++rep.installed;
  });
  return rep;
}

BondInstallReport install_mh_bonds(DemSystem& sys, const MhBondParams& p, const PairFilter& filter,
                                   const BondEnvironment& env) {
  BondInstallReport rep;
  if (p.saturation <= 0.0) return rep;
  const auto& law = sys.settings.jiang;
  auto& ps = sys.particles;
  const double d50 = median_diameter(ps);
  const double area = mean_disk_area(ps);
  const double b_ref = p.reference_width > 0 ? p.reference_width
                                             : mh_bond_width(p.width, p.saturation, area, 0.5 * d50, 0.5 * d50, 0.0);
  const double max_gap = p.max_gap_ratio * d50;
  double sum_b = 0, sum_rc = 0, sum_q = 0;
  for_each_pair(sys, [&](uint32_t i, uint32_t j, double overlap, ContactHistory& h) {
    if (-overlap > max_gap || !filter(i, j)) return;
    if (h.bond >= 0 && sys.bonds[h.bond].kind == kMhBond) return;
    const double B = mh_bond_width(p.width, p.saturation, area, ps.radius[i], ps.radius[j], std::max(0.0, -overlap));
    if (!(B > 0)) return;
    const double cx = 0.5 * (ps.x[i] + ps.x[j]), cy = 0.5 * (ps.y[i] + ps.y[j]);
    const auto [temperature, pressure] = env(cx, cy);
    const double q = mh_strength(p.strength, temperature, pressure, p.strain_rate);
    BondState b;
    b.kind = kMhBond;
    b.normal_stiffness = law.normal_stiffness * std::pow(B / b_ref, p.stiffness_exponent);
    b.shear_stiffness = law.shear_stiffness * std::pow(B / b_ref, p.stiffness_exponent);
    b.rolling_stiffness = b.normal_stiffness * B * B / 12.0;
    mh_bond_strengths(p.envelope, q, B, b);
    // Keep the contact's current forces (section 2.1).
    if (h.bond >= 0) {
      const BondState& old = sys.bonds[h.bond];
      b.normal_force = old.normal_force;
      b.shear_force = old.shear_force;
      b.moment = 0.0;
      ++rep.replaced;
    } else {
      b.normal_force = overlap > 0 ? current_normal_force(law, overlap, h.max_overlap) : 0.0;
      b.shear_force = h.shear_force;
      b.moment = h.rolling_moment;
      ++rep.installed;
    }
    b.zero_force_overlap = overlap - b.normal_force / b.normal_stiffness;
    if (h.bond >= 0) sys.bonds[h.bond] = b;
    else {
      h.bond = static_cast<int32_t>(sys.bonds.size());
      sys.bonds.push_back(b);
    }
    sum_b += B;
    sum_rc += b.compressive_strength;
    sum_q += q;
  });
  const double n = static_cast<double>(rep.installed + rep.replaced);
  if (n > 0) {
    rep.mean_width = sum_b / n;
    rep.mean_compressive_strength = sum_rc / n;
    rep.mean_q_max = sum_q / n;
  }
  return rep;
}

}  // namespace mhslide
