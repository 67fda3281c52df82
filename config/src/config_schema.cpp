#include "qarm/config/config_schema.hpp"

#include "key_table.hpp"

namespace qarm::config {

std::vector<DocumentedKey> documented_keys() {
  std::vector<DocumentedKey> out;
  document_daemon_keys(out);
  document_gain_keys(out);
  document_scenario_keys(out);
  return out;
}

std::string documentation_row(const DocumentedKey& key) {
  std::string row = "|";
  for (const std::string& cell : {"`" + key.key + "`", key.type, key.default_text, key.rule, key.meaning}) {
    row += cell.empty() ? " |" : " " + cell + " |";
  }
  return row;
}

}  // namespace qarm::config
