// Every command's --help, walked as a new user reads it: every option and
// positional has a description, says its default (=VALUE, REQUIRED, or the
// word "default" in its text; flags need none), and the text fits a
// 100-column terminal.

#include <gtest/gtest.h>

#include <sstream>

#include "tests/tools/rigcal/run_rigcal.h"

namespace rigcal::cli {
namespace {

struct HelpEntry {
  std::string name_line;
  std::string description;
};

// The option and positional entries of a help text (HelpFormatter's layout:
// "  NAME ..." then the description indented by six spaces).
std::vector<HelpEntry> Entries(const std::string& help) {
  std::vector<HelpEntry> entries;
  std::istringstream in(help);
  bool in_list = false;
  for (std::string line; std::getline(in, line);) {
    if (line == "Options:" || line == "Positionals:") {
      in_list = true;
      continue;
    }
    if (!in_list || line.empty()) continue;
    if (line.rfind("      ", 0) == 0 && !entries.empty()) {
      entries.back().description += line.substr(6) + " ";
    } else if (line.rfind("  ", 0) == 0 && line.size() > 2 && line[2] != ' ') {
      entries.push_back({line.substr(2), ""});
    }
  }
  return entries;
}

TEST(Help, EveryOptionOfEveryCommandHasTextAndSaysItsDefault) {
  std::vector<std::vector<std::string>> helps;
  for (const Command& c : Commands()) helps.push_back({std::string(c.name), "--help"});
  helps.push_back({"calibrate", "--daemon", "--help"});
  for (const std::vector<std::string>& args : helps) {
    const std::string command = args[0] + (args.size() > 2 ? " " + args[1] : "");
    const CliRun r = Rigcal(args);
    ASSERT_EQ(r.status, 0) << command << ": " << r.err;
    const std::vector<HelpEntry> entries = Entries(r.out);
    EXPECT_GE(entries.size(), 2u) << command << ":\n" << r.out;
    for (const HelpEntry& e : entries) {
      EXPECT_FALSE(e.description.empty()) << command << ": '" << e.name_line << "' has no text";
      // A value-taking option: a TYPE after its names.
      const bool takes_value = e.name_line.find(' ') != std::string::npos;
      if (!takes_value) continue;
      const bool says_default = e.name_line.find('=') != std::string::npos ||
                                e.name_line.find("REQUIRED") != std::string::npos ||
                                e.description.find("default") != std::string::npos;
      EXPECT_TRUE(says_default) << command << ": '" << e.name_line
                                << "' does not say its default: " << e.description;
    }
    std::istringstream in(r.out);
    for (std::string line; std::getline(in, line);) {
      EXPECT_LE(line.size(), 100u) << command << ": " << line;
    }
  }
}

TEST(Help, OptionsTheDescriptionNamesAreListed) {
  // calibrate --daemon takes --socket (and says so).
  const CliRun r = Rigcal({"calibrate", "--help"});
  ASSERT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("  --socket"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace rigcal::cli
