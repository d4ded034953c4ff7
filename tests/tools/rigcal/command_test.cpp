#include "tools/rigcal/command.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace rigcal::cli {
namespace {

struct CliRun {
  int status;
  std::string out;
  std::string err;
};

CliRun Rigcal(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const int status = RunRigcal(args, {out, err});
  return {status, out.str(), err.str()};
}

TEST(Rigcal, VersionPrintsTheProjectVersion) {
  const CliRun r = Rigcal({"--version"});
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.out.rfind("rigcal ", 0), 0u);
  EXPECT_NE(r.out.find('.'), std::string::npos);
}

TEST(Rigcal, HelpListsEveryCommand) {
  const CliRun r = Rigcal({"--help"});
  EXPECT_EQ(r.status, 0);
  for (const Command& c : Commands()) EXPECT_NE(r.out.find(c.name), std::string::npos) << c.name;
}

TEST(Rigcal, EveryCommandHasHelp) {
  for (const Command& c : Commands()) {
    const CliRun r = Rigcal({std::string(c.name), "--help"});
    EXPECT_EQ(r.status, 0) << c.name;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << c.name << ": " << r.out;
    EXPECT_TRUE(r.err.empty()) << c.name;
  }
}

TEST(Rigcal, UnknownCommandIsAUsageError) {
  const CliRun r = Rigcal({"frobnicate"});
  EXPECT_EQ(r.status, kExitUsage);
  EXPECT_NE(r.err.find("frobnicate"), std::string::npos);
}

TEST(Rigcal, BadOptionIsOneLineOnStderr) {
  const CliRun r = Rigcal({"field", "--no-such-option", "x.csv"});
  EXPECT_EQ(r.status, kExitUsage);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(FieldCommand, SummarisesAGoodFileAndRejectsABadOne) {
  const auto dir = std::filesystem::temp_directory_path() / "rigcal_field_command_test";
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir / "good.csv") << "code,kind,internal,x_mm,y_mm,z_mm\n"
                                       "0101,coded,5,,,\n"
                                       "0102,common,,0,100,0\n";
    std::ofstream(dir / "bad.csv") << "code,kind,x_mm,y_mm,z_mm\n0102,common,0,abc,0\n";
  }
  CliRun r = Rigcal({"field", (dir / "good.csv").string()});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("2 markers, 1 coded, 1 common"), std::string::npos) << r.out;

  r = Rigcal({"field", (dir / "bad.csv").string()});
  EXPECT_EQ(r.status, kExitFailed);
  EXPECT_NE(r.err.find("bad.csv:2:"), std::string::npos) << r.err;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rigcal::cli
