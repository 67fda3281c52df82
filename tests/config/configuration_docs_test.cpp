// docs/configuration.md against the tables the loaders read: every declared key has its row,
// with the default, rule and meaning the code has.

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "qarm/config/config_schema.hpp"
#include "test_paths.hpp"

namespace qarm::config {
namespace {

std::string configuration_docs() {
  std::ifstream in(test::source_path("docs/configuration.md"));
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(ConfigurationDocs, ListEveryDeclaredKeyAsTheCodeHasIt) {
  const std::string docs = configuration_docs();
  ASSERT_FALSE(docs.empty());
  const auto keys = documented_keys();
  EXPECT_GT(keys.size(), 50u);
  for (const DocumentedKey& key : keys) {
    const std::string row = documentation_row(key);
    EXPECT_NE(docs.find("\n" + row + "\n"), std::string::npos)
        << "docs/configuration.md lacks this row, or has it otherwise:\n"
        << row;
  }
}

TEST(ConfigurationDocs, DefaultsComeFromTheStructs) {
  // One place for a default: what the table shows is what a default-constructed struct holds.
  bool rate = false, alphadot = false, substeps = false;
  for (const DocumentedKey& key : documented_keys()) {
    if (key.key == "loop.rate_hz") rate = key.default_text == "500";
    if (key.key == "adaptive_ppc.alphadot") alphadot = key.default_text == "`consistent_prediction`";
    if (key.key == "plant.substeps") substeps = key.default_text == "5";
  }
  EXPECT_TRUE(rate && alphadot && substeps);
}

}  // namespace
}  // namespace qarm::config
