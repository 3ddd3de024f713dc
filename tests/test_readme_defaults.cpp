// README.md's `pcso bake` option table against the command line itself: every default the
// table states must be the one `pcso bake --help` prints (CLI11 shows it as `=VALUE` after the
// option's type), and every option whose help shows a default must be in the table. A default
// changed in the baker or the command line without the README, or the other way round, fails
// here with the option's name. Skipped when README.md is not beside the sources.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "run_tool.h"

namespace {

namespace fs = std::filesystem;

std::string trim(const std::string& s) {
  const size_t begin = s.find_first_not_of(" \t");
  if (begin == std::string::npos) return "";
  return s.substr(begin, s.find_last_not_of(" \t") - begin + 1);
}

struct ReadmeRow {
  std::string option;  // "--planes"
  std::string value;   // the default cell's first word: "144", "0", "unorm8", "off", "0.5-10"
  std::string cell;    // the whole default cell, for messages
};

// The rows of the first `| option | default | meaning |` table under "## Baking".
std::vector<ReadmeRow> readme_bake_table(const fs::path& readme, std::string* error) {
  std::ifstream in(readme);
  std::string line;
  bool in_section = false, in_table = false;
  std::vector<ReadmeRow> rows;
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) {
      if (in_table) break;
      in_section = line == "## Baking";
      continue;
    }
    if (!in_section) continue;
    if (!in_table) {
      in_table = line.rfind("| option | default |", 0) == 0;
      continue;
    }
    if (line.rfind("|", 0) != 0) break;  // the end of the table
    if (line.rfind("|---", 0) == 0) continue;
    std::vector<std::string> cells;
    std::stringstream cells_in(line.substr(1));
    for (std::string cell; std::getline(cells_in, cell, '|');) cells.push_back(trim(cell));
    static const std::regex option_name("^`(--[a-z0-9-]+)");
    std::smatch m;
    if (cells.size() < 2 || !std::regex_search(cells[0], m, option_name)) {
      *error = "README.md: a row of the `pcso bake` option table does not start with `--option`: " +
               line;
      return {};
    }
    rows.push_back({m[1], cells[1].substr(0, cells[1].find(' ')), cells[1]});
  }
  if (rows.empty()) *error = "README.md has no `| option | default |` table under \"## Baking\"";
  return rows;
}

struct HelpOption {
  std::string default_value;  // empty when the help shows none
  std::string text;           // everything the help says about the option
};

// The options of `pcso bake --help`, by long name. CLI11 writes each as
// `  [-x,]--name TYPE[=DEFAULT][ Excludes: ...]` then its description after a run of spaces
// (on the same line or the next ones, indented).
std::map<std::string, HelpOption> help_options(const std::string& help) {
  static const std::regex option_line("^  (?:-[a-zA-Z],)?(--[a-z0-9-]+)(.*)$");
  static const std::regex default_value("=(\\S+)");
  std::map<std::string, HelpOption> options;
  HelpOption* current = nullptr;
  std::stringstream lines(help);
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    if (std::regex_match(line, m, option_line)) {
      current = &options[m[1]];
      const std::string rest = m[2];
      const std::string header = rest.substr(0, rest.find("  "));
      std::smatch d;
      if (std::regex_search(header, d, default_value)) current->default_value = d[1];
      current->text = rest;
    } else if (current != nullptr && line.rfind("   ", 0) == 0) {
      current->text += " " + trim(line);
    } else {
      current = nullptr;
    }
  }
  return options;
}

bool same_value(const std::string& a, const std::string& b) {
  char* end_a = nullptr;
  char* end_b = nullptr;
  const double x = std::strtod(a.c_str(), &end_a), y = std::strtod(b.c_str(), &end_b);
  if (!a.empty() && !b.empty() && *end_a == '\0' && *end_b == '\0') return x == y;
  return a == b;
}

TEST(ReadmeDefaults, BakeOptionTableMatchesPcsoBakeHelp) {
  const fs::path readme = PCSO_README;
  if (!fs::is_regular_file(readme)) GTEST_SKIP() << "README.md not found at " << readme;

  std::string error;
  const std::vector<ReadmeRow> rows = readme_bake_table(readme, &error);
  ASSERT_TRUE(error.empty()) << error;

  std::string help;
  ASSERT_EQ(pcso::test::run_pcso_output({"bake", "--help"}, &help), 0) << help;
  const std::map<std::string, HelpOption> options = help_options(help);
  ASSERT_TRUE(options.count("--planes") && !options.at("--planes").default_value.empty())
      << "could not read the options and defaults of `pcso bake --help`:\n"
      << help;

  std::map<std::string, const ReadmeRow*> documented;
  for (const ReadmeRow& row : rows) {
    documented[row.option] = &row;
    const auto it = options.find(row.option);
    if (it == options.end()) {
      ADD_FAILURE() << "README.md lists " << row.option << ", which `pcso bake --help` does not";
      continue;
    }
    const HelpOption& o = it->second;
    if (!o.default_value.empty()) {
      EXPECT_TRUE(same_value(row.value, o.default_value))
          << row.option << ": README.md says the default is \"" << row.cell
          << "\", `pcso bake --help` says " << o.default_value;
    } else {
      // No default in the option's type column: "off" (unset unless given), or a word of what
      // the description calls the default ("(default: the far regime's 0.5-10)").
      const size_t at = o.text.find("default: ");
      const std::string stated =
          at == std::string::npos ? "" : o.text.substr(at, o.text.find(')', at) - at);
      bool stated_word = false;
      std::stringstream words(stated);
      for (std::string word; words >> word;) stated_word = stated_word || word == row.value;
      EXPECT_TRUE(row.value == "off" || stated_word)
          << row.option << ": README.md says the default is \"" << row.cell
          << "\", `pcso bake --help` shows no default"
          << (stated.empty() ? "" : " and says \"" + stated + "\"");
    }
  }
  for (const auto& [name, o] : options) {
    EXPECT_TRUE(o.default_value.empty() || documented.count(name))
        << name << ": `pcso bake --help` shows the default " << o.default_value
        << ", and README.md's option table does not list the option";
  }
}

}  // namespace
