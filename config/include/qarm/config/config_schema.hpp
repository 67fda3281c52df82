#pragma once
// The configuration keys declared in tables (config/src/key_table.hpp): each with its type and
// unit, default, rule and meaning, as docs/configuration.md lists them. A test checks the
// document against this list, so a default or a rule changed in the code shows in the docs.

#include <string>
#include <vector>

namespace qarm::config {

struct DocumentedKey {
  std::string key;           ///< dotted, as in the document: `loop.rate_hz`, `adaptive_ppc.alphadot`
  std::string type;          ///< type and unit: "number, Hz"
  std::string default_text;  ///< "500", "`run`", "required"
  std::string rule;          ///< "in [10, 10000]"
  std::string meaning;
};

/// Every declared key of config/qarmd.yaml, the gain files and the scenario files.
std::vector<DocumentedKey> documented_keys();

/// The row docs/configuration.md has for `key`: "| `key` | type | default | rule | meaning |".
std::string documentation_row(const DocumentedKey& key);

}  // namespace qarm::config
