// Episode parameters from YAML: the episode's table of knobs (tbe::episode_knobs) read from a
// file or from text, as flat keys (tools/example_config.yaml lists them, generated from the table
// by `tbe_sim config example`).
//
// Keys absent from the text keep the values of `base`. Unknown keys, duplicate keys, a second
// document, wrong types (a quoted "0.05" is a word, not a number), non-finite numbers, values
// outside a row's range and values that fail tbe::validate(EpisodeConfig) are InputErrors with a
// one-line message naming the file and the key.
#pragma once

#include <cstddef>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/task/episode.hpp"
#include "tbe/engine/task/knobs.hpp"

namespace tbe {

// Every EpisodeConfig parameter a user sets, one row each.
const KnobTable<EpisodeConfig>& episode_knobs();

EpisodeConfig load_episode_config(const std::filesystem::path& path,
                                  const EpisodeConfig& base = {});
// The same keys from YAML text (e.g. built by a host from its own settings); `name` stands for
// the file in messages.
EpisodeConfig parse_episode_config(const std::string& yaml, const std::string& name,
                                   const EpisodeConfig& base = {});

// ---- The loader behind every table -----------------------------------------------------------

// The YAML text of a config file. InputError ("PATH: no such file", "...: not a regular file")
// for a missing file, a directory, a FIFO or device, a path holding a NUL byte.
std::string read_config_file(const std::filesystem::path& path);

// The (row, value) pairs of YAML text, in the text's order, each value checked against its row's
// spec (`specs[row]`). InputError "NAME: key 'K' ..." for anything the header lists.
std::vector<std::pair<std::size_t, KnobValue>> read_knob_yaml(const std::string& yaml,
                                                              const std::string& name,
                                                              const std::vector<KnobSpec>& specs);

template <class Root>
std::vector<KnobSpec> knob_specs(const KnobTable<Root>& table) {
  std::vector<KnobSpec> out;
  out.reserve(table.size());
  for (const auto& k : table) out.push_back(k.spec);
  return out;
}

// Sets root's fields from YAML text through `table`; a section's own error is prefixed with
// the name. Does not validate the whole.
template <class Root>
void apply_knob_yaml(const std::string& yaml, const std::string& name, const KnobTable<Root>& table,
                     Root& root) {
  for (const auto& [row, value] : read_knob_yaml(yaml, name, knob_specs(table))) {
    try {
      table[row].set(root, value);
    } catch (const InputError& e) {
      throw InputError(name + ": " + e.what());
    }
  }
}

// `base` with the YAML text applied through `table`, then validate(Root) (found by argument-
// dependent lookup); every error prefixed with the name.
template <class Root>
Root parse_knob_config(const std::string& yaml, const std::string& name,
                       const KnobTable<Root>& table, const Root& base) {
  Root c = base;
  apply_knob_yaml(yaml, name, table, c);
  try {
    validate(c);
  } catch (const InputError& e) {
    throw InputError(name + ": " + e.what());
  }
  return c;
}

// Throws InputError "key 'K' must be ..." for the first row whose value is outside its spec.
template <class Root>
void check_knobs(const KnobTable<Root>& table, const Root& root) {
  for (const auto& k : table) {
    if (k.spec.kind == KnobKind::section) continue;  // a section checks itself when it is read
    if (const auto why = knob_problem(k.spec, k.get(root))) {
      throw InputError("key '" + std::string(k.spec.key) + "' " + *why);
    }
  }
}

// One row of knob_yaml: "key: value  # doc [unit]; domain".
std::string knob_yaml_line(const KnobSpec& spec, const KnobValue& value);

// A YAML file listing every row at its value in `root` with its doc, unit and domain as a
// comment; `header` (lines without '#') opens it as comments.
template <class Root>
std::string knob_yaml(const KnobTable<Root>& table, const Root& root, const std::string& header) {
  std::string out;
  std::size_t start = 0;
  while (start < header.size()) {
    const auto end = header.find('\n', start);
    out += "# " + header.substr(start, end - start) + "\n";
    if (end == std::string::npos) break;
    start = end + 1;
  }
  for (const auto& k : table) out += knob_yaml_line(k.spec, k.get(root));
  return out;
}

}  // namespace tbe
