// The one YAML document of a config file, read strictly: invalid YAML and a second document are
// one-line errors naming the file.
#pragma once

#include <string>

#include <yaml-cpp/yaml.h>

namespace tbe {

// The document of `yaml` (`file` names it in errors): InputError for invalid YAML or a second
// document ("---" after content, content after "...").
YAML::Node single_document(const std::string& yaml, const std::string& file);

}  // namespace tbe
