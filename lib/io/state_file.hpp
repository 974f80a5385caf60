#pragma once
// State files: the HDF5 contract between stages (docs/architecture.md, "State file format (HDF5),
// version 1"; every dataset with its unit is in docs/state-format.md). A file holds the particles,
// the contact history, the walls and, under /state, the engine's own bookkeeping (neighbour
// lists, reference positions, forces of the last evaluation), so a run resumed from it continues
// bit for bit. Each write also leaves an .xdmf sidecar so ParaView opens the particles directly.
#include <hdf5.h>

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "integrate/dem_system.hpp"

namespace mhslide {

inline constexpr const char* kStateFormat = "mhslide-state";
inline constexpr int64_t kStateFormatVersion = 1;
// The wall-id offset: in /contacts/j a disk-wall contact stores wall index + 2^62, so walls never
// collide with particle ids (which must stay below it).
inline constexpr uint64_t kWallIdOffset = uint64_t{1} << 62;

// One stage run, stored as the group /provenance/<k>_<stage>.
struct ProvenanceEntry {
  std::string tool, version, git, command, config, started, finished, status;
  std::string stage;  // names the group; empty = tool. Filled from the group name on read.
};

struct StateHeader {
  std::string stage;      // the stage that wrote the file
  double time = 0;        // the stage clock, model-scale s
  double gravity = 9.81;  // current magnitude, m/s^2 (gravity points along -y)
  double scale_N = 1;     // centrifuge factor
};

struct StateFile {
  StateHeader header;
  std::vector<ProvenanceEntry> provenance;
  int64_t format_version = 0;
  double dt = 0;                     // the writer's time step (/state dt), 0 if absent
  bool lists_restored = false;       // /state neighbour lists matched and were restored
  bool forces_restored = false;      // /state forces matched and were restored
  std::size_t contacts_read = 0;     // /contacts records passed to the system
  std::size_t contacts_skipped = 0;  // records naming unknown particle ids or walls
  // /parameters/contact_law: the law the file was made with (key, value); empty for files written
  // before it was recorded.
  std::vector<std::pair<std::string, double>> contact_law;
};

// Writes sys as a state file at path, atomically: everything goes to <path>.tmp.<pid> in the same
// folder and is renamed over path only once complete (on error the temporary is removed and the
// error rethrown; an existing file at path is left untouched). extra(file) runs last, before the
// file is closed, so a stage can add /history, /frames, /results. Then the sidecar
// <path without .h5>.xdmf is written, also atomically.
// /state is written only for what is consistent with the particles (lists of a system that has
// not been initialized, or whose particles were added or removed since, are left out); a tool that
// edits particles in place should call sys.contacts.clear() before writing.
void write_state(const std::string& path, const DemSystem& sys, const StateHeader& h,
                 const std::vector<ProvenanceEntry>& provenance, const std::function<void(hid_t file)>& extra = {});

// Reads a state file into sys (particles, walls, time, gravity = {0, -gravity}, step_count;
// contacts become pending records; /state, when it matches, restores the lists and forces
// verbatim and sets sys.lists_restored / sys.forces_restored). Call sys.initialize() afterwards.
// allowed_stages, if not empty, lists the stages this tool accepts as input. Every problem is an
// InputError naming the file and the fix.
StateFile read_state(const std::string& path, DemSystem& sys, const std::vector<std::string>& allowed_stages);

// The stage that wrote the file (after the same file, format and version checks as read_state).
std::string read_stage(const std::string& path);

// The sidecar's path: <path without .h5>.xdmf (or <path>.xdmf when path does not end in .h5).
std::string xdmf_path_for(const std::string& h5_path);
// Once a run's output is safely in place: its checkpoint, the checkpoint's sidecar, and the
// temporaries of both that runs of this host killed mid-write left behind.
void remove_checkpoint_files(const std::string& checkpoint_path);

}  // namespace mhslide
