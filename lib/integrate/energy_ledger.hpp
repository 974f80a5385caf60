#pragma once
// The DEM energy ledger (docs/architecture.md /history energy_*): work done on the disks and energy
// dissipated, J per metre of thickness, accumulated by DemSystem::advance since reset(). Together
// with the state energies DemSystem::kinetic_energy() and DemSystem::elastic_energy() it closes:
//
//   kinetic + elastic - (kinetic_0 + elastic_0) - (work_gravity + work_walls + work_external)
//     + dissipated() = 0
//
// up to the time-integration error (DemSystem::energy_residual()). Every term is computed on its
// own, none is a remainder:
// - work_gravity, work_external and local_damping are the work of those forces in each half kick,
//   force x (v_before + v_after)/2 x dt/2 with the velocities the kick produced (the implicit drag
//   at the new velocity), so with the kinetic energy they balance to round-off;
// - dashpot is the work the dashpot forces take out of the disks in the kicks (same rule) plus
//   their share at moving walls; work_walls is -(reaction) . (wall displacement) with the mean of
//   the reactions before and after the step (the trapezoid the kicks amount to);
// - friction, hysteresis, rolling and bond_breakage come from the contact laws at every update
//   (contact/contact_state.hpp) and elastic_energy() from the springs' state.
//   Friction and rolling use PFC's slip-energy rule (mean of the old and new capped force x slip
//   increment); hysteresis is (1 - s_p) K_n (delta^2 - delta_max^2)/2 when the overlap passes its
//   maximum; a contact whose disks separate releases its shear and rolling springs into friction
//   and rolling. bond_breakage is the bond springs' energy at the start of the breaking step plus
//   the work the applied forces did on the contact over that step, less what the handed-over
//   unbonded springs store (contact/bonded_jiang.hpp).
// What is left is the integrator's own error: at a contact's first and last step (the force has a
// kink inside the step) each contact gains or loses up to (omega dt)^2/4 of its collision energy,
// with either sign (they mostly cancel over many contacts); it shrinks as dt^2. Measured closures
// are in tests/verification/test_energy_ledger.cpp.
//
// Not booked: changes made to the state between advance() calls (positions or velocities set by
// hand, held disks, bonds installed: call DemSystem::reset_energy_ledger() after installing), and
// the energy of disks removed from the domain (settings.use_domain).
//
// Off (enabled = false) the kernels run their ledger-free instantiations and pay nothing (the
// trajectory is the same to the bit either way). Sums over threads are combined in thread order,
// so the ledger is deterministic for a given thread count.
namespace mhslide {

struct EnergyLedger {           // J per metre of thickness, accumulated since reset()
  bool enabled = false;         // off: the kernels pay nothing (template flag)
  double work_gravity = 0;      // work of the body force (gravity, less the static buoyancy when on) on the disks
  double work_walls = 0;        // work of moving walls on the system: sum over walls of (-reaction) . v_wall dt
  double work_external = 0;     // work of DemSystem::external (coupling forces, incl. the implicit drag) on the disks
  double dashpot = 0;           // dissipated in normal/shear/rolling dashpots (particle and wall contacts, bonds)
  double friction = 0;          // Coulomb sliding (also the shear spring energy of a contact that separates)
  double hysteresis = 0;        // plastic normal loading (hysteretic spring, K_n vs K_un)
  double rolling = 0;           // rolling-moment cap slip (Jiang), also a separating contact's rolling spring
  double bond_breakage = 0;     // elastic energy of bond springs released when a bond breaks
  double local_damping = 0;     // non-viscous local damping (when settings.local_damping > 0)

  // Zeroes all accumulators (keeps enabled).
  void reset() {
    const bool on = enabled;
    *this = EnergyLedger{};
    enabled = on;
  }
  double work() const { return work_gravity + work_walls + work_external; }
  // Sum of the dissipation terms.
  double dissipated() const { return dashpot + friction + hysteresis + rolling + bond_breakage + local_damping; }
  // The closure residual for the state energies now and at reset().
  double residual(double kinetic, double elastic, double kinetic0, double elastic0) const {
    return kinetic + elastic - (kinetic0 + elastic0) - work() + dissipated();
  }
};

}  // namespace mhslide
