#pragma once
// Writes the deposit report into a state file under /results/deposit (documented in
// docs/state-format.md).
#include <hdf5.h>

#include "scene/deposit.hpp"

namespace mhslide {
void write_deposit_report(hid_t file, const DepositReport& rep);
}
