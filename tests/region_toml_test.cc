// Region files: the printed default reads back identically; every bad input
// names file, line and key.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "adaptive/region.h"
#include "config/archive.h"

namespace adaptune::adaptive {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string ErrorOf(const std::string& text) {
  try {
    ParseRegion(text, "region.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(RegionToml, ThePrintedDefaultReadsBackToTheSameRegion) {
  const std::string printed = RegionToToml(DefaultAntennaRegion());
  const Region back = ParseRegion(printed, "printed.toml");
  EXPECT_EQ(RegionToToml(back), printed);
  EXPECT_EQ(back.plant.modal.modes.size(), 6u);
  EXPECT_DOUBLE_EQ(back.parameters.Get("sigma2"), 6.0);
  EXPECT_DOUBLE_EQ(back.plant.modal.modes[5].frequency, 18.8);
}

// toml++ 3.3's Unicode tables mark this case unreachable (upstream issues 190
// and 295; config/toml.h): after a line-ending backslash in a multi-line
// string the next non-blank character, U+00A7 here, is tested for being
// whitespace. It is not: the string is that character (TOML 1.0), and so is a
// character of the other range the tables missed (U+2D80).
TEST(RegionToml, ANonAsciiCharacterAfterALineEndingBackslashIsKept) {
  const Region a =
      ParseRegion("description = \"\"\"\\\n  \xc2\xa7 end\"\"\"\n", "a.toml");
  EXPECT_EQ(a.description, "\xc2\xa7 end");
  const Region b =
      ParseRegion("description = \"\"\"\\\n\xe2\xb6\x80\"\"\"\n", "b.toml");
  EXPECT_EQ(b.description, "\xe2\xb6\x80");
}

TEST(RegionToml, AbsentKeysKeepTheirDefaults) {
  const Region r =
      ParseRegion("name = \"mine\"\n[parameters]\nL = 60\n", "small.toml");
  EXPECT_EQ(r.name, "mine");
  EXPECT_DOUBLE_EQ(r.parameters.Get("L"),
                   60.0);  // an integer is accepted for a number
  EXPECT_DOUBLE_EQ(r.parameters.Get("Ltilde"), 50.0);
  EXPECT_EQ(r.plant.modal.modes.size(), 6u);
}

TEST(RegionToml, AnUnknownKeyIsAnErrorWithItsLineAndTheKnownKeys) {
  EXPECT_THAT(
      ErrorOf("name = \"x\"\n[parameters]\nsigma3 = 1.0\n"),
      AllOf(HasSubstr("region.toml:3:"),
            HasSubstr("unknown key 'parameters.sigma3'"), HasSubstr("Ltilde")));
  EXPECT_THAT(ErrorOf("colour = \"red\"\n"),
              AllOf(HasSubstr("region.toml:1:"), HasSubstr("'colour'")));
}

TEST(RegionToml, AnUnknownKeyInsideAModeNamesTheMode) {
  EXPECT_THAT(
      ErrorOf("[[structure.modes]]\nfrequency = 1.0\nmass = 2.0\n"),
      AllOf(HasSubstr("region.toml:3:"), HasSubstr("structure.modes[1].mass")));
}

TEST(RegionToml, AWrongTypeSaysWhatWasExpectedAndFound) {
  EXPECT_THAT(ErrorOf("[parameters]\nL = \"fifty\"\n"),
              AllOf(HasSubstr("region.toml:2:"),
                    HasSubstr("'parameters.L' must be a number"),
                    HasSubstr("found string")));
  EXPECT_THAT(ErrorOf("[controller]\nT = [1, \"a\", 3, 4]\n"),
              HasSubstr("array of numbers"));
  EXPECT_THAT(ErrorOf("parameters = 3\n"),
              HasSubstr("'parameters' must be a table"));
}

TEST(RegionToml, AValueOutOfRangeNamesItsKeyAndLine) {
  EXPECT_THAT(
      ErrorOf("[[structure.modes]]\nfrequency = -1.0\n"),
      AllOf(HasSubstr("region.toml:2:"),
            HasSubstr("structure.modes[1].frequency"), HasSubstr("positive")));
  EXPECT_THAT(ErrorOf("[controller]\nsample_period = 0.0\n"),
              AllOf(HasSubstr("region.toml:2:"),
                    HasSubstr("controller.sample_period")));
  EXPECT_THAT(ErrorOf("[controller]\nT = [1.0, 2.0]\n"),
              HasSubstr("needs 4 entries"));
  EXPECT_THAT(ErrorOf("[simulation]\nmethod = \"euler\"\n"),
              HasSubstr("simulation.method"));
  EXPECT_THAT(ErrorOf("[performance]\nsettling_fraction = 1.5\n"),
              HasSubstr("settling_fraction"));
}

TEST(RegionToml, MalformedTomlGivesTheLine) {
  EXPECT_THAT(ErrorOf("name = \"x\"\n[parameters\nL = 1\n"),
              HasSubstr("region.toml:2:"));
}

TEST(RegionToml, MissingFilesAndDirectoriesAreNamed) {
  EXPECT_THROW(
      {
        try {
          LoadRegionFile("/nonexistent/region.toml");
        } catch (const config::ConfigError& e) {
          EXPECT_THAT(e.what(), HasSubstr("/nonexistent/region.toml"));
          throw;
        }
      },
      config::ConfigError);
  const auto dir = std::filesystem::temp_directory_path();
  EXPECT_THROW(LoadRegionFile(dir.string()), config::ConfigError);
}

TEST(RegionToml, ValidateRejectsARegionBuiltWithABadValue) {
  Region r = DefaultAntennaRegion();
  r.reference.zeta = {-1.0};
  try {
    ValidateRegion(r);
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("reference.zeta"));
  }
}

}  // namespace
}  // namespace adaptune::adaptive
