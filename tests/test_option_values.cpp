// The option values the CLI parses itself (host/cli/options/option_values.cpp): --size,
// --sizes and the comma lists. --time, --dims and --type are in test_volume_io.
#include <catch2/catch.hpp>
#include <string>
#include <utility>

#include "host/cli/options/flag_names.hpp"
#include "host/cli/options/option_values.hpp"
#include "tvray/base/error.hpp"

using namespace tvray;
using Catch::Contains;

TEST_CASE("--size takes WxH with digits only, 1..16384 a side", "[options]") {
  REQUIRE(parse_image_size("512x512", "--size") == std::pair<int, int>{512, 512});
  REQUIRE(parse_image_size("1x16384", "--size") == std::pair<int, int>{1, 16384});
  REQUIRE(parse_image_size("0032x024", "--size") == std::pair<int, int>{32, 24});
  REQUIRE(parse_image_size("000000000001x16384", "--size") == std::pair<int, int>{1, 16384});
  // sscanf("%d") took all of these: signs, spaces, values wrapping past INT_MAX.
  for (const std::string bad : {"4294967297x16", "16x4294967297", "+5x5", "5x-5", " 5x5", "5x 5", "5 x5", "5x5 ", "5x5x5",
                                "16385x1", "0x5", "5x0", "x5", "5x", "x", "", "5", "5X5", "1e3x1", "99999x1", "99999999999999999999x1"}) {
    INFO("'" << bad << "'");
    REQUIRE_THROWS_AS(parse_image_size(bad, "--size"), Error);
  }
  REQUIRE_THROWS_WITH(parse_image_size("0x5", "--size"), Contains("--size") && Contains("'0x5'") && Contains("1..16384"));
  REQUIRE_THROWS_WITH(parse_image_size("5x\n5", "--size"), Contains("'5x\\n5'"));
}

TEST_CASE("--sizes is a comma list of sizes, at least one", "[options]") {
  REQUIRE(parse_sizes("512x512,1024x768") == std::vector<std::pair<int, int>>{{512, 512}, {1024, 768}});
  REQUIRE(parse_sizes(",24x24,,") == std::vector<std::pair<int, int>>{{24, 24}});
  REQUIRE_THROWS_WITH(parse_sizes(""), Contains("--sizes") && Contains("no image size"));
  REQUIRE_THROWS_WITH(parse_sizes(",,"), Contains("no image size"));
  REQUIRE_THROWS_WITH(parse_sizes("24x24,4294967297x24"), Contains("--sizes") && Contains("'4294967297x24'"));
}

TEST_CASE("comma lists drop empty items", "[options]") {
  REQUIRE(split_list("a,b,,c") == std::vector<std::string>{"a", "b", "c"});
  REQUIRE(split_list("").empty());
  REQUIRE(split_list(",") .empty());
}

TEST_CASE("the CLI says the core's setting names as its flags", "[options]") {
  CHECK(with_flag_names("update policy adapt: only the kd-tree follows a series") ==
        "--update adapt: only the kd-tree follows a series");
  CHECK(with_flag_names("image size 8192x8192: the image's per-pixel buffers need ...") ==
        "--size 8192x8192: the image's per-pixel buffers need ...");
  CHECK(with_flag_names("pre-integration does not combine with adaptive sampling (a segment is one step)") ==
        "--preintegrated does not combine with --adaptive (a segment is one step)");
  // Only a leading name: a file's error, or the name inside a sentence, is left alone.
  CHECK(with_flag_names("a.raw: unknown dims: give --dims X,Y,Z") == "a.raw: unknown dims: give --dims X,Y,Z");
  CHECK(with_flag_names("the update policy adapt") == "the update policy adapt");
}
