#pragma once
// Writing files so that none is ever lost or left half-written (docs/state-format.md, "Atomic
// write"): temporaries named <path>.tmp.<host>.<pid> in the target's folder, flushed to disk and
// renamed into place; the stale temporaries of runs of this host that died mid-write removed.
#include <string>

namespace mhslide {

// <path>.tmp.<host>.<pid>: the host tells a shared folder's temporaries of other machines apart.
std::string temp_path_for(const std::string& path);
// Whether process pid still runs (a zombie counts as gone).
bool process_alive(long pid);
// Removes the temporaries of path made on this host by processes that are gone (a killed run's
// full-size litter; issue 17); another host's and a running process's are left alone.
void remove_stale_temporaries(const std::string& path);
// Flushes a closed file to disk (so a crash cannot leave a renamed but empty file).
void sync_file(const std::string& path);
// rename(tmp, path); InputError naming path on failure.
void rename_into_place(const std::string& tmp, const std::string& path);
// Writes text to path (truncating) and syncs it; InputError on failure.
void write_text_file(const std::string& path, const std::string& text);

}  // namespace mhslide
