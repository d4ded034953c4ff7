// SPDX-License-Identifier: Apache-2.0
// Every command's --help, walked as a new user reads it: every option and
// positional has a description, says its default (=VALUE, REQUIRED, or the
// word "default" in its text; flags need none), and the text fits a
// 100-column terminal.

#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>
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
  for (const Command& c : Commands()) {
    if (c.flag.empty()) {
      helps.push_back({std::string(c.name), "--help"});
    } else {
      helps.push_back({std::string(c.name), std::string(c.flag), "--help"});
    }
  }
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

// Issue 32: "rigcal help calibrate" printed the general help, and usage
// lines named the command without the program.
TEST(Help, HelpCommandAndUsageLinesNameTheProgram) {
  const CliRun asked = Rigcal({"help", "calibrate"});
  ASSERT_EQ(asked.status, 0) << asked.err;
  EXPECT_EQ(asked.out, Rigcal({"calibrate", "--help"}).out);
  EXPECT_NE(asked.out.find("\nUsage: rigcal calibrate [OPTIONS]"), std::string::npos) << asked.out;
  EXPECT_NE(Rigcal({"field", "layout", "--help"}).out.find("Usage: rigcal "), std::string::npos);
  // Unknown commands are refused as before.
  EXPECT_NE(Rigcal({"help", "calibrat"}).status, 0);
}

TEST(Help, OptionsTheDescriptionNamesAreListed) {
  // calibrate --daemon takes --socket (and says so).
  const CliRun r = Rigcal({"calibrate", "--help"});
  ASSERT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("  --socket"), std::string::npos) << r.out;
}

// The README's command-line section as a new user copies from it: every line
// "rigcal COMMAND ..." names a command, every command is there, and every
// option a line gives is one its command's --help lists.
TEST(Help, TheReadmeCommandLineSectionMatchesTheCommands) {
  std::ifstream readme(std::string(RIGCAL_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(readme) << RIGCAL_SOURCE_DIR;
  std::vector<std::string> lines;
  bool in_section = false, in_block = false;
  for (std::string line; std::getline(readme, line);) {
    if (line.rfind("## ", 0) == 0) in_section = line == "## The command line";
    if (!in_section) continue;
    if (line.rfind("```", 0) == 0) {
      if (in_block) break;  // the section's first block only
      in_block = true;
      continue;
    }
    if (in_block && line.rfind("rigcal ", 0) == 0) lines.push_back(line.substr(0, line.find('#')));
  }
  ASSERT_GE(lines.size(), 10u);
  std::set<std::string> known, seen;
  for (const Command& c : Commands()) known.insert(std::string(c.name));
  const std::regex option("(^|[ \\[(|])(--[a-z][a-z0-9-]*)");
  for (const std::string& line : lines) {
    std::istringstream words(line.substr(7));
    std::string command;
    words >> command;
    if (command == "--help" || command == "COMMAND") continue;
    ASSERT_TRUE(known.count(command)) << "README: '" << line << "': no command " << command;
    seen.insert(command);
    if (line.find("| trigger") != std::string::npos) seen.insert("trigger");
    std::string help = Rigcal({command, "--help"}).out;
    if (line.find("--daemon") != std::string::npos)
      help += Rigcal({command, "--daemon", "--help"}).out;
    for (std::sregex_iterator it(line.begin(), line.end(), option), end; it != end; ++it) {
      const std::string name = (*it)[2];
      if (name == "--help") continue;
      const std::regex listed("(^|\\n)  (-[a-z],)?(--[a-z0-9-]+,)*" + name + "[ ,\\n]");
      EXPECT_TRUE(std::regex_search(help, listed))
          << "README: '" << line << "': " << command << " --help lists no " << name;
    }
  }
  for (const std::string& c : known) EXPECT_TRUE(seen.count(c)) << "README: no line for " << c;
}

}  // namespace
}  // namespace rigcal::cli
