#include "task/yaml_document.hpp"

#include <string>
#include <string_view>

#include "tbe/engine/core/errors.hpp"

namespace tbe {
namespace {

// Outside comments, blank lines and directives: whether a config has content, and whether a
// second document follows ("---" after content, content after "..."). Read from the text: on some
// invalid input yaml-cpp's LoadAll loops and Load is empty (tests/fuzz/regressions/config/).
struct DocumentShape {
  bool content = false;
  bool second = false;
};
DocumentShape document_shape(const std::string& yaml) {
  DocumentShape d;
  bool ended = false;
  std::size_t start = 0;
  while (start < yaml.size()) {
    std::size_t end = yaml.find('\n', start);
    if (end == std::string::npos) end = yaml.size();
    const std::string_view line(yaml.data() + start, end - start);
    start = end + 1;
    const auto marker = [&](const char* m) {
      return line.rfind(m, 0) == 0 &&
             (line.size() == 3 || line[3] == ' ' || line[3] == '\t' || line[3] == '\r');
    };
    if (marker("---")) {
      if (d.content || ended) d.second = true;
      continue;
    }
    if (marker("...")) {
      ended = true;
      continue;
    }
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string_view::npos || line[first] == '#' || line[first] == '%') continue;
    if (ended) d.second = true;
    d.content = true;
  }
  return d;
}

}  // namespace

// The one document of `yaml`; InputError for invalid YAML or a second document.
YAML::Node single_document(const std::string& yaml, const std::string& file) {
  const DocumentShape shape = document_shape(yaml);
  if (shape.second) throw InputError(file + ": holds more than one YAML document");
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw InputError(file + ": not valid YAML (line " + std::to_string(e.mark.line + 1) + ")");
  }
  if (root.IsNull() && shape.content) throw InputError(file + ": not valid YAML");
  return root;
}

}  // namespace tbe
