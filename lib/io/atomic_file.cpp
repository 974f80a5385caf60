#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "core/progress.hpp"

namespace mhslide {

namespace fs = std::filesystem;

namespace {
// This host's name as a file-name part ('/' would make a folder of it).
std::string host_name() {
  char buf[256] = {0};
  if (::gethostname(buf, sizeof buf - 1) != 0 || buf[0] == '\0') return "host";
  std::string h = buf;
  for (auto& c : h)
    if (c == '/') c = '_';
  return h;
}

}  // namespace

std::string temp_path_for(const std::string& path) { return path + ".tmp." + host_name() + "." + std::to_string(::getpid()); }

// Whether process pid still runs: kill(pid, 0) answers for zombies too (a killed run whose parent
// has not reaped it, e.g. under a container's init), so /proc's state 'Z' counts as gone.
bool process_alive(long pid) {
  if (::kill(static_cast<pid_t>(pid), 0) != 0) return errno != ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  if (!std::getline(stat, text)) return true;
  const auto close = text.rfind(')');  // the command name may hold spaces and parentheses
  return !(close != std::string::npos && close + 2 < text.size() && text[close + 2] == 'Z');
}

// A killed run leaves its full-size temporary behind (issue 17). Before writing path, the
// temporaries of path made on this host by processes that are gone are removed; another host's
// (its pids mean nothing here) and a running process's are left alone.
void remove_stale_temporaries(const std::string& path) {
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  const std::string prefix = p.filename().string() + ".tmp." + host_name() + ".";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string pid_text = name.substr(prefix.size());
    if (pid_text.size() > 9 || pid_text.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::stol(pid_text);
    if (pid <= 0 || pid == ::getpid() || process_alive(pid)) continue;
    std::error_code rm;
    if (fs::remove(entry.path(), rm))
      log_info("removed " + entry.path().string() + ", the temporary of a run that ended without finishing");
  }
}

// Flushes a closed file to disk before it is renamed into place, so a crash cannot leave a
// renamed but empty file.
void sync_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

void rename_into_place(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw InputError("cannot write " + path + ": renaming " + tmp + " failed (" + std::strerror(errno) + ")");
}

void write_text_file(const std::string& path, const std::string& text) {
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError("cannot create " + path + " (" + std::strerror(errno) + ")");
    out << text;
    out.flush();
    if (!out) throw InputError("cannot write " + path + " (" + std::strerror(errno) + ")");
  }
  sync_file(path);
}

}  // namespace mhslide
