// Holding (DemSystem::hold_below_y, the deposit's hold_depth_layers): disks in the cell rows below
// the line are held fixed, their mutual contacts are not evaluated, and their contacts with free
// disks still act on the free side. Checked on a settled deposit whose upper half is knocked down
// and left to settle again, held and not held.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <limits>

#include "integrate/dem_system.hpp"
#include "deposit_test_helpers.hpp"
#include "scene/deposit.hpp"

using namespace mhslide;
using Catch::Detail::Approx;

namespace {

DemSystem settled_deposit() {
  DemSystem sys;
  sys.settings.threads = 1;
  sys.settings.jiang.plastic_ratio = 0.6;
  const DepositParams dp = test::small_deposit_params();
  run_deposit(sys, dp);
  return sys;
}

// Knocks the disks above y_cut down at 0.05 m/s and lets them settle (local damping 0.7).
void knock_and_settle(DemSystem& sys, double y_cut, long steps) {
  for (std::size_t i = 0; i < sys.particles.size(); ++i)
    if (sys.particles.y[i] > y_cut) sys.particles.vy[i] = -0.05;
  sys.settings.local_damping = 0.7;
  sys.advance(static_cast<uint64_t>(steps));
}

}  // namespace

TEST_CASE("holding: held disks stay put, carry the free ones, and nothing held is the default bit for bit", "[verification]") {
  const DemSystem base = settled_deposit();
  double ymin = 1e300, ymax = -1e300, r50 = 0;
  for (std::size_t i = 0; i < base.particles.size(); ++i) {
    ymin = std::min(ymin, base.particles.y[i]);
    ymax = std::max(ymax, base.particles.y[i]);
    r50 += base.particles.radius[i];
  }
  r50 /= static_cast<double>(base.particles.size());
  const double y_cut = 0.5 * (ymin + ymax);
  const long steps = 20000;

  DemSystem plain = base, below_all = base, held = base;
  below_all.hold_below_y = ymin - 1.0;  // a line below every disk holds nothing
  below_all.rebuild_neighbors();
  CHECK(below_all.held_count() == 0);
  held.hold_below_y = y_cut;
  held.rebuild_neighbors();
  const std::size_t n_held = held.held_count();
  INFO("held " << n_held << " of " << held.particles.size());
  REQUIRE(n_held > held.particles.size() / 5);
  REQUIRE(n_held < held.particles.size());
  // The held disks are a prefix (sorted by cell row) and lie below the line.
  for (std::size_t i = 0; i < n_held; ++i) CHECK(held.particles.y[i] < y_cut);
  std::vector<double> hx(held.particles.x.begin(), held.particles.x.begin() + static_cast<long>(n_held));
  std::vector<double> hy(held.particles.y.begin(), held.particles.y.begin() + static_cast<long>(n_held));
  // (the plain run is rebuilt the same way, so that both start from the same lists)
  plain.rebuild_neighbors();

  knock_and_settle(plain, y_cut, steps);
  knock_and_settle(below_all, y_cut, steps);
  knock_and_settle(held, y_cut, steps);

  // Nothing held: the same bits as the default.
  bool same = plain.particles.size() == below_all.particles.size();
  for (std::size_t i = 0; same && i < plain.particles.size(); ++i)
    same = plain.particles.x[i] == below_all.particles.x[i] && plain.particles.y[i] == below_all.particles.y[i] &&
           plain.particles.vx[i] == below_all.particles.vx[i];
  CHECK(same);

  // Held disks did not move at all (held stays a prefix: rebuilds keep them in the lowest rows).
  REQUIRE(held.held_count() == n_held);
  bool still = true;
  for (std::size_t i = 0; i < n_held; ++i) still = still && held.particles.x[i] == hx[i] && held.particles.y[i] == hy[i];
  CHECK(still);

  // The free disks rest on the held ones: their contact forces carry their weight (0.5 %: the
  // settling criterion of the statics test), so the held-free contacts act on the free side.
  double weight = 0, support = 0, mean_y_held = 0, mean_y_plain = 0;
  std::size_t nf = 0;
  for (std::size_t i = n_held; i < held.particles.size(); ++i) {
    weight += held.particles.mass[i] * -held.gravity.y;  // the deposit's 10 g
    support += held.particles.fy[i];
    mean_y_held += held.particles.y[i];
    ++nf;
  }
  for (std::size_t i = 0; i < plain.particles.size(); ++i)
    if (plain.particles.y[i] > y_cut) mean_y_plain += plain.particles.y[i];
  mean_y_held /= static_cast<double>(nf);
  std::size_t np_above = 0;
  for (std::size_t i = 0; i < plain.particles.size(); ++i) np_above += plain.particles.y[i] > y_cut;
  mean_y_plain /= static_cast<double>(np_above);
  std::printf("[holding] %zu held of %zu; free weight %.5e N/m, support %.5e N/m; mean free height %.6f (held) "
              "%.6f (plain) m, r50 %.4f m\n",
              n_held, held.particles.size(), weight, support, mean_y_held, mean_y_plain, r50);
  CHECK(support == Approx(weight).epsilon(0.005));
  // A held bed is rigid, a free one compresses by its elastic overlap (~1e-3 r at 10 g); the
  // knocked disks rearrange differently on the two beds (measured: 4.6 % of a radius apart in
  // mean height). A held bed that failed to carry them would let them sink by a radius or more:
  // 10 % of a radius separates the two.
  CHECK(std::fabs(mean_y_held - mean_y_plain) < 0.1 * r50);
}
