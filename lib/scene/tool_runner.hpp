#pragma once
// The frame every stage executable shares (docs/architecture.md, "The stages"): --config/--section
// case files, --in/--out, --threads, --help and --version (exit 0), the input's format and stage
// checked before anything else, CLI11 parse errors and bad input -> exit 2, failures while
// running -> exit 1, each with a one-line message naming the cause and the fix.
#include <functional>
#include <string>
#include <vector>

#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "params/parameter_set.hpp"

namespace mhslide {

struct ToolSpec {
  std::string name;         // executable and default config section
  std::string description;  // first line of --help
  std::vector<std::string> input_stages;  // empty: the tool takes no --in
  bool input_required = false;
  bool output_is_folder = false;  // --out names a folder the tool fills (postprocess), not a state file
};

struct ToolContext {
  std::string tool;
  std::string in_path, out_path;
  std::string config_path, config_text, section;
  std::string command_line;
  std::string started;  // ISO 8601 UTC
  long threads = 0;
  // The options this run was given (command line or case file), by their long names.
  std::vector<std::string> given;
  bool was_given(const std::string& key) const;
  // This run's provenance entry with the given status (finished = now).
  ProvenanceEntry provenance(const std::string& status = "ok") const;
};

std::string iso8601_now();

// Checkpoints of long stages: <out without .h5>.checkpoint.h5.
std::string checkpoint_path_for(const std::string& out_path);
// The command line less the options that may differ between a run and its resumption (--resume,
// --threads, --checkpoint_minutes, --stop_after_checkpoint): part of a checkpoint's fingerprint.
std::string resumable_command(const std::string& command_line);
// The input's identity in a checkpoint fingerprint: its disk count, time and last provenance entry.
std::string input_identity(const StateFile& in, std::size_t disks);
// What a checkpoint must match to be resumed: the tool's own case-file section (its key = value
// entries, so edits elsewhere in the file or in comments do not invalidate it) and the resumable
// command line.
std::string checkpoint_fingerprint(const ToolContext& ctx);
// The stamp every checkpoint carries in its /checkpoint group: the fingerprint and the thread
// count it was written with. check_checkpoint_stamp refuses (InputError) a checkpoint of other
// inputs or options, and warns when the thread count differs (no longer bit-identical).
void stamp_checkpoint(hid_t checkpoint_group, const std::string& fingerprint, uint64_t threads);
void check_checkpoint_stamp(hid_t checkpoint_group, const std::string& path, const std::string& fingerprint,
                            uint64_t threads);

// The contact law of a stage that reads a state file (docs/state-format.md, "The contact law a
// file was made with"): each material key the run was not given takes the input's recorded value
// (told when it differs from this tool's default); a key given with another value than the
// input's is kept and warned about, naming both. Files from before the record change nothing.
void reconcile_contact_law(const StateFile& in, const ToolContext& ctx, UnbondedJiangParams& law);

int run_tool(int argc, char** argv, const ToolSpec& spec,
             const std::function<void(ParameterSet&, ToolContext&)>& declare,
             const std::function<void(ToolContext&)>& body);

}  // namespace mhslide
