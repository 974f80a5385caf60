#pragma once
// The small settled deposit the DEM verification tests share: a 0.15 x 0.12 m box, 0.1 m of the
// study's grains (d 6-9 mm, d50 7.6 mm) in 3 layers at 10 g, about 280 disks.
#include "scene/deposit.hpp"

namespace mhslide::test {

inline DepositParams small_deposit_params() {
  DepositParams dp;
  dp.box_width = 0.15;
  dp.box_height = 0.12;
  dp.deposit_height = 0.1;
  dp.layers = 3;
  dp.gravity = 9.81 * 10;
  dp.psd.d_min = 0.006;
  dp.psd.d50 = 0.0076;
  dp.psd.d_max = 0.009;
  return dp;
}

}  // namespace mhslide::test
