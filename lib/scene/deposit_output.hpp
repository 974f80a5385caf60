#pragma once
// Writes the deposit report into a state file under /results/deposit (documented in
// docs/state-format.md).
#include <hdf5.h>

#include <cstddef>
#include <string>

#include "scene/deposit.hpp"

namespace mhslide {
void write_deposit_report(hid_t file, const DepositReport& rep);
// Refuses (InputError) a deposit checkpoint written with another case or options.
void check_deposit_fingerprint(const std::string& checkpoint_path, const std::string& fingerprint);
// The report on stderr: disks, steps, each layer's void ratios, the interior void ratio.
void print_deposit_report(const DepositReport& rep, std::size_t disks, double dt, double target_void_ratio);
}
