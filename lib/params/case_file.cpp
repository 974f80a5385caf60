#include "params/case_file.hpp"

#include <sstream>

#include "core/error.hpp"

namespace mhslide {

namespace {

std::string trim(const std::string& s) {
  auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// Removes a trailing comment that is not inside quotes.
std::string strip_comment(const std::string& s) {
  char quote = 0;
  for (std::size_t k = 0; k < s.size(); ++k) {
    char c = s[k];
    if (quote) { if (c == quote) quote = 0; }
    else if (c == '"' || c == '\'') quote = c;
    else if (c == '#') return s.substr(0, k);
  }
  return s;
}

std::string unquote(const std::string& v) {
  if (v.size() >= 2 && (v.front() == '"' || v.front() == '\'') && v.back() == v.front()) return v.substr(1, v.size() - 2);
  return v;
}

}  // namespace

std::vector<std::string> case_sections(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    line = trim(strip_comment(line));
    if (line.size() > 2 && line.front() == '[' && line.back() == ']') out.push_back(trim(line.substr(1, line.size() - 2)));
  }
  return out;
}

std::vector<CaseEntry> case_section_entries(const std::string& text, const std::string& section,
                                            const std::string& file) {
  std::vector<CaseEntry> out;
  std::istringstream in(text);
  std::string raw, current;
  int lineno = 0;
  while (std::getline(in, raw)) {
    ++lineno;
    std::string line = trim(strip_comment(raw));
    if (line.empty()) continue;
    if (line.front() == '[') {
      if (line.back() != ']') throw InputError(file + ":" + std::to_string(lineno) + ": malformed section header");
      current = trim(line.substr(1, line.size() - 2));
      continue;
    }
    auto eq = line.find('=');
    if (eq == std::string::npos)
      throw InputError(file + ":" + std::to_string(lineno) + ": expected 'key = value', got '" + line + "'");
    if (current != section) continue;
    CaseEntry e;
    e.key = unquote(trim(line.substr(0, eq)));
    std::string v = trim(line.substr(eq + 1));
    e.line = lineno;
    if (v.empty())
      throw InputError(file + ":" + std::to_string(lineno) + ": '" + e.key + " =' has no value (give one, or delete the line)");
    if (v.size() >= 2 && v.front() == '[' && v.back() == ']') {
      std::string inner = v.substr(1, v.size() - 2), item, joined;
      std::istringstream items(inner);
      while (std::getline(items, item, ',')) {
        item = unquote(trim(item));
        if (!item.empty()) joined += (joined.empty() ? "" : ",") + item;
      }
      v = joined;
    } else if (v == "true" || v == "false") {
      e.is_bool = true;
    } else {
      v = unquote(v);
    }
    e.value = v;
    out.push_back(e);
  }
  return out;
}

}  // namespace mhslide
