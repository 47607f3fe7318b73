// Tests of io::ReadOperatingRange: the calibrated operating range in a model file's provenance,
// read where the model is loaded (issue 17: a malformed range segfaulted after a whole run).
// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>
#include <string>

#include "core/errors.h"
#include "io/calibration_report.h"

namespace {
using idisim::io::Json;
using idisim::io::ReadOperatingRange;

std::string MessageOf(const Json& provenance) {
  try {
    ReadOperatingRange(provenance, "m.json");
  } catch (const idisim::ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("operating range of a calibrated model is read back as calibrate writes it", "[io]") {
  const Json p = Json::parse(R"({"operating_range": {"speed_rpm": [1400, 1600],
                                                     "fuel_mg": [0, 30]}})");
  const auto r = ReadOperatingRange(p, "m.json");
  REQUIRE(r.has_value());
  CHECK(r->speed_lo_rpm == 1400);
  CHECK(r->speed_hi_rpm == 1600);
  CHECK(r->fuel_lo_mg == 0);
  CHECK(r->fuel_hi_mg == 30);
  CHECK_FALSE(ReadOperatingRange(Json(), "m.json").has_value());
  CHECK_FALSE(ReadOperatingRange(Json::parse(R"({"solver": []})"), "m.json").has_value());
}

TEST_CASE("a malformed operating range is an error naming the file and the pointer", "[io]") {
  const struct {
    const char* provenance;
    const char* fragment;
  } cases[] = {
      {R"({"operating_range": {}})", "m.json: /provenance/operating_range/speed_rpm: missing"},
      {R"({"operating_range": []})", "/provenance/operating_range: expected an object"},
      {R"({"operating_range": {"speed_rpm": ["a", 2], "fuel_mg": [0, 1]}})",
       "/operating_range/speed_rpm: expected an array of two numbers"},
      {R"({"operating_range": {"speed_rpm": [1500], "fuel_mg": [0, 1]}})",
       "/operating_range/speed_rpm: expected an array of two numbers"},
      {R"({"operating_range": {"speed_rpm": [1, 2], "fuel_mg": [3, 1]}})",
       "/operating_range/fuel_mg: expected 0 <= lo <= hi"},
      {R"({"operating_range": {"speed_rpm": [1, 2]}})", "/operating_range/fuel_mg: missing"},
  };
  for (const auto& c : cases) {
    INFO(c.provenance);
    const std::string m = MessageOf(Json::parse(c.provenance));
    CHECK(m.find(c.fragment) != std::string::npos);
  }
}
