#pragma once
// Case files (pipelines/<case>.toml): one section per stage run, `key = value` lines. The reader
// handles the TOML subset the cases use (sections, numbers, booleans, quoted strings, one-line
// arrays, comments) and turns the chosen section into option arguments, so the one parameter
// declaration serves the case-file key and the command-line option alike.
#include <string>
#include <utility>
#include <vector>

namespace mhslide {

struct CaseEntry {
  std::string key, value;  // value unquoted; arrays joined by ','
  bool is_bool = false;
  int line = 0;
};

// All sections' names and the entries of one section. Throws InputError if the file cannot be
// read or a line is malformed (naming file and line).
std::vector<std::string> case_sections(const std::string& text);
std::vector<CaseEntry> case_section_entries(const std::string& text, const std::string& section,
                                            const std::string& file_for_messages);

}  // namespace mhslide
