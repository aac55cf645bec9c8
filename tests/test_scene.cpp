// Scene files: good scenes load; every kind of bad scene is refused with a message that names
// the key and the problem. Also the parameter table and height maps.
#include <gtest/gtest.h>
#include <png.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "swsph/swsph.hpp"
#include "test_util.h"

using namespace swsph;

namespace {
const char* kGood = R"({
  "name": "good",
  "domain": {"min": [0, -1, 0], "max": [2, 2, 1]},
  "terrain": {"type": "flat", "height": 0},
  "obstacles": [{"type": "box", "min": [1.5, 0.4], "max": [1.7, 0.6], "top": 0.5}],
  "water_2d": [{"shape": "rectangle", "min": [0, 0], "max": [1, 1], "depth": 0.2}],
  "water_3d": [{"shape": "sphere", "center": [1.2, 0.8, 0.5], "radius": 0.1, "velocity": [0, -1, 0]}],
  "params": {"spacing_2d": 0.05, "mass_mode": "paper", "ghosts": false}
})";

// Replaces the first occurrence of `from` in the good scene.
std::string edit(const std::string& from, const std::string& to) {
  std::string s = kGood;
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  return s.replace(p, from.size(), to);
}

// Expects parse_scene to throw an Error whose message holds every one of `parts`.
void expect_refused(const std::string& text, std::initializer_list<std::string> parts) {
  try {
    parse_scene(text, "test.json");
    FAIL() << "scene was accepted";
  } catch (const Error& e) {
    const std::string m = e.what();
    for (const auto& p : parts) EXPECT_NE(m.find(p), std::string::npos) << "message: " << m;
    EXPECT_EQ(m.rfind("test.json", 0), 0u) << "message names the file: " << m;
  }
}
}  // namespace

TEST(Scene, GoodSceneLoads) {
  const Scene s = parse_scene(kGood, "test.json");
  EXPECT_EQ(s.name, "good");
  EXPECT_EQ(s.water_2d.size(), 1u);
  EXPECT_EQ(s.water_3d.size(), 1u);
  EXPECT_FLOAT_EQ(s.params.spacing_2d, 0.05f);
  EXPECT_EQ(s.params.mass_mode, MassMode::Paper);
  EXPECT_FALSE(s.params.ghosts);
}

TEST(Scene, SyntaxErrorNamesLineAndColumn) {
  expect_refused("{\n  \"name\": \"x\",\n  \"domain\": {\"min\": [0, 0, 0] \"max\": [1, 1, 1]}\n}",
                 {"test.json:3:", "JSON syntax error"});
}
TEST(Scene, UnknownKey) {
  expect_refused(edit("\"name\": \"good\"", "\"nmae\": \"good\""), {"nmae", "unknown key"});
  expect_refused(edit("\"depth\": 0.2", "\"depht\": 0.2"), {"water_2d[0].depht", "unknown key"});
  expect_refused(edit("\"ghosts\": false", "\"ghost\": false"), {"params.ghost", "unknown parameter"});
}
TEST(Scene, WrongType) {
  expect_refused(edit("\"depth\": 0.2", "\"depth\": \"deep\""), {"water_2d[0].depth", "expected a number"});
  expect_refused(edit("\"spacing_2d\": 0.05", "\"spacing_2d\": [0.05]"), {"params.spacing_2d", "expected"});
  expect_refused(edit("\"min\": [0, -1, 0]", "\"min\": [0, -1]"), {"domain.min", "array of 3"});
  expect_refused(edit("\"mass_mode\": \"paper\"", "\"mass_mode\": 1"), {"params.mass_mode", "one of"});
}
TEST(Scene, ValueOutOfRange) {
  expect_refused(edit("\"spacing_2d\": 0.05", "\"spacing_2d\": -1"), {"params.spacing_2d", "out of range"});
  expect_refused(edit("\"ghosts\": false", "\"pbf_iterations\": 0"), {"params.pbf_iterations", "out of range"});
  expect_refused(edit("\"ghosts\": false", "\"spawn_thresholds\": \"paper\", \"gamma_top\": 0.5, \"gamma_steep\": 0.1"),
                 {"gamma_top must not exceed gamma_steep"});
  expect_refused(edit("\"ghosts\": false", "\"gamma_top_ratio\": 0.5, \"gamma_steep_ratio\": 0.1"),
                 {"gamma_top_ratio must not exceed gamma_steep_ratio"});
  expect_refused(edit("\"radius\": 0.1", "\"radius\": 0"), {"water_3d[0].radius", "positive"});
  expect_refused(edit("\"mass_mode\": \"paper\"", "\"mass_mode\": \"lossy\""), {"params.mass_mode", "\"lossy\""});
}
// A threshold of the spawn form the scene does not use would be ignored: it is refused by name,
// with the form that uses it.
TEST(Scene, SpawnThresholdsOfTheOtherFormAreRefused) {
  expect_refused(edit("\"ghosts\": false", "\"gamma_3d\": 2.0"),
                 {"params.gamma_3d", "paper's spawn rule", "\"spawn_thresholds\": \"paper\""});
  const std::string paper = std::string(kGood).replace(std::string(kGood).find("\"params\""), 0,
                                                       "\"preset\": \"paper\", ");
  auto paper_with = [&](const std::string& kv) {
    std::string t = paper;
    return t.replace(t.find("\"ghosts\": false"), 15, kv);
  };
  expect_refused(paper_with("\"gamma_steep_ratio\": 0.6"),
                 {"params.gamma_steep_ratio", "scaled spawn rule", "use gamma_3d, gamma_top, gamma_steep"});
  const Scene p = parse_scene(paper_with("\"gamma_3d\": 2.0"), "test.json");
  EXPECT_EQ(p.params.spawn_thresholds, SpawnThresholds::Paper);
  EXPECT_FLOAT_EQ(p.params.gamma_3d, 2.0f);
  const Scene d = parse_scene(edit("\"ghosts\": false", "\"gamma_3d_ratio\": 1.5"), "test.json");
  EXPECT_EQ(d.params.spawn_thresholds, SpawnThresholds::Scaled);
  EXPECT_FLOAT_EQ(d.params.gamma_3d_ratio, 1.5f);
  // the default preset's form is scaled, the paper's preset's is the paper's
  EXPECT_EQ(preset_params("default").spawn_thresholds, SpawnThresholds::Scaled);
  EXPECT_EQ(preset_params("paper").spawn_thresholds, SpawnThresholds::Paper);
}
TEST(Scene, NaNAndInfinity) {
  expect_refused(edit("\"depth\": 0.2", "\"depth\": NaN"), {"JSON syntax error"});
  expect_refused(edit("\"depth\": 0.2", "\"depth\": 1e999"), {"number overflow", "1e999"});
}
TEST(Scene, MagnitudesOutsideTheSupportedRange) {
  // finite doubles that are no float, or no length a scene can mean, are refused by name
  expect_refused(edit("\"depth\": 0.2", "\"depth\": 1e39"), {"water_2d[0].depth", "larger in magnitude"});
  expect_refused(edit("\"max\": [2, 2, 1]", "\"max\": [1.8e19, 2, 1]"), {"domain.max[0]", "larger in magnitude"});
  expect_refused(edit("\"velocity\": [0, -1, 0]", "\"velocity\": [0, -1e30, 0]"),
                 {"water_3d[0].velocity[1]", "larger in magnitude"});
  expect_refused(edit("\"depth\": 0.2", "\"depth\": 1e-45"), {"water_2d[0].depth", "at least 1e-06"});
  EXPECT_NO_THROW(parse_scene(edit("\"radius\": 0.1", "\"radius\": 1e-6"), "test.json"));  // the bound itself
  // an unsigned integer above the range of long long must not wrap into the range
  expect_refused(edit("\"name\": \"good\"", "\"steps\": 18446744073709551615"),
                 {"steps", "18446744073709551615", "out of range"});
}
TEST(Scene, DocumentedParameterBoundsAreAccepted) {
  // real parameters are stored as floats: float(0.1) > 0.1 must still pass the check against 0.1
  for (const char* v : {"\"dt\": 0.1", "\"dt\": 1e-5", "\"spacing_3d\": 1e-4", "\"spacing_3d\": 100"}) {
    const Scene s = parse_scene(edit("\"ghosts\": false", std::string("\"ghosts\": false, ") + v), "test.json");
    EXPECT_NO_THROW(validate(s.params)) << v;
  }
  expect_refused(edit("\"ghosts\": false", "\"dt\": 0.1001"), {"params.dt", "out of range"});
}
TEST(Scene, CameraNeedsAViewDirection) {
  const std::string cam = "\"camera\": {\"position\": [1, 1, 1], \"target\": [1, 1, 1]},\n  \"params\"";
  expect_refused(edit("\"params\"", cam), {"camera.target", "must differ"});
  expect_refused(edit("\"params\"", "\"camera\": {\"position\": [1, 1, 4], \"target\": [1, 0, 0], "
                                       "\"width\": 16384},\n  \"params\""),
                 {"camera.width", "out of range"});
}
TEST(Scene, DirectoriesAndPipesAreNoFiles) {
  try {
    load_scene(swsph_test::source_dir() + "/scenes");
    FAIL() << "a directory was read as a scene";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
  // a FIFO as the height map would block the reader forever
  const std::string fifo = ::testing::TempDir() + "swsph_map_fifo.csv";
  std::remove(fifo.c_str());
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  expect_refused(edit("\"type\": \"flat\", \"height\": 0",
                      "\"type\": \"heightmap\", \"file\": \"" + fifo + "\", \"min\": [0, 0], \"max\": [2, 1]"),
                 {"terrain.file", "not a regular file"});
  std::remove(fifo.c_str());
}
TEST(Scene, HeightMapExtentAndValues) {
  const std::string csv = ::testing::TempDir() + "swsph_map_huge.csv";
  { std::ofstream f(csv); f << "0,0,0\n0,-1e30,0\n0,0,0\n"; }
  const std::string map = "\"type\": \"heightmap\", \"file\": \"" + csv + "\", ";
  // a map of no extent would divide by zero when sampled
  expect_refused(edit("\"type\": \"flat\", \"height\": 0", map + "\"min\": [0, 0], \"max\": [1e-45, 1]"),
                 {"terrain.max", "1 mm"});
  expect_refused(edit("\"type\": \"flat\", \"height\": 0", map + "\"min\": [0, 0], \"max\": [2, 1]"),
                 {"terrain.file", "larger in magnitude"});
  std::remove(csv.c_str());
}
TEST(Scene, NoWater) {
  expect_refused(R"({"domain": {"min": [0, -1, 0], "max": [2, 2, 1]}, "water_2d": []})", {"no water"});
  // a surface level below the terrain everywhere fills nothing
  expect_refused(edit("\"depth\": 0.2", "\"surface\": -0.5"), {"water_2d[0].surface", "below the terrain"});
}
TEST(Scene, WaterOutsideTheDomain) {
  expect_refused(edit("\"max\": [1, 1], \"depth\"", "\"max\": [3, 1], \"depth\""), {"water_2d[0]", "outside the domain"});
  expect_refused(edit("\"center\": [1.2, 0.8, 0.5]", "\"center\": [1.2, 1.95, 0.5]"), {"water_3d[0]", "outside the domain"});
}
TEST(Scene, WaterInsideAnObstacle) {
  expect_refused(edit("\"min\": [0, 0], \"max\": [1, 1], \"depth\"", "\"min\": [1.55, 0.45], \"max\": [1.65, 0.55], \"depth\""),
                 {"water_2d[0]", "inside an obstacle"});
  expect_refused(edit("\"center\": [1.2, 0.8, 0.5]", "\"center\": [1.6, 0.3, 0.5]"), {"water_3d[0]", "obstacles[0]"});
}
TEST(Scene, MissingHeightMapFile) {
  expect_refused(edit("\"type\": \"flat\", \"height\": 0",
                      "\"type\": \"heightmap\", \"file\": \"no_such_map.png\", \"min\": [0, 0], \"max\": [2, 1]"),
                 {"terrain.file", "no_such_map.png"});
}
TEST(Scene, MissingKeyAndBadShape) {
  expect_refused(edit("\"domain\": {\"min\": [0, -1, 0], \"max\": [2, 2, 1]},", ""), {"domain", "missing"});
  expect_refused(edit("\"shape\": \"rectangle\"", "\"shape\": \"triangle\""), {"water_2d[0].shape", "triangle"});
}
TEST(Scene, MissingFile) {
  EXPECT_THROW(load_scene("/no/such/scene.json"), Error);
}

TEST(Scene, CsvHeightMapIsBilinear) {
  const std::string dir = testing::TempDir();
  {
    std::ofstream f(dir + "/map.csv");
    f << "0, 1, 2\n0, 1, 2\n";  // H = x over [0, 2]
  }
  const std::string text = edit("\"type\": \"flat\", \"height\": 0",
                                "\"type\": \"heightmap\", \"file\": \"map.csv\", \"min\": [0, 0], \"max\": [2, 1], \"height_scale\": 0.1");
  const Scene s = parse_scene(text, dir + "/scene.json");
  EXPECT_NEAR(terrain_height(s.terrain, 0.5f, 0.3f), 0.05f, 1e-6);
  EXPECT_NEAR(terrain_height(s.terrain, 1.5f, 0.9f), 0.15f, 1e-6);
  {
    std::ofstream f(dir + "/bad.csv");
    f << "0, 1, 2\n0, x, 2\n";
  }
  std::string bad = text;
  bad.replace(bad.find("map.csv"), 7, "bad.csv");
  try {
    parse_scene(bad, dir + "/scene.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("row 2, column 2"), std::string::npos) << e.what();
  }
}

TEST(Scene, SixteenBitPngHeightMap) {
  const std::string path = testing::TempDir() + "/map16.png";
  {
    FILE* fp = std::fopen(path.c_str(), "wb");
    ASSERT_TRUE(fp);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    png_init_io(png, fp);
    png_set_IHDR(png, info, 2, 2, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    unsigned char row0[4] = {0, 0, 0xff, 0xff};  // 0, 65535
    unsigned char row1[4] = {0, 0, 0xff, 0xff};
    png_write_row(png, row0);
    png_write_row(png, row1);
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    std::fclose(fp);
  }
  const std::string text = edit("\"type\": \"flat\", \"height\": 0",
                                "\"type\": \"heightmap\", \"file\": \"" + path +
                                    "\", \"min\": [0, 0], \"max\": [2, 1], \"height_scale\": 0.5, \"height\": -0.1");
  const Scene s = parse_scene(text, "test.json");
  EXPECT_NEAR(terrain_height(s.terrain, 0.0f, 0.5f), -0.1f, 1e-6);
  EXPECT_NEAR(terrain_height(s.terrain, 1.0f, 0.5f), 0.15f, 1e-6);
  EXPECT_NEAR(terrain_height(s.terrain, 2.0f, 0.5f), 0.4f, 1e-6);
}

TEST(Params, TableDrivesHelpAndValidation) {
  Params p;
  for (const ParamInfo& i : params_table()) {
    EXPECT_FALSE(i.description.empty()) << i.name;
    if (i.type == ParamInfo::Type::Real || i.type == ParamInfo::Type::Int) {
      EXPECT_GE(i.def, i.min) << i.name;
      EXPECT_LE(i.def, i.max) << i.name;
      EXPECT_DOUBLE_EQ(get_param(p, i.name), i.def) << i.name;
      EXPECT_THROW(set_param(p, i.name, i.max + 1.0 + std::abs(i.max)), Error) << i.name;
    }
    EXPECT_NE(params_help().find(i.name), std::string::npos) << i.name;
  }
  EXPECT_NO_THROW(validate(p));
  set_param(p, "dt", 0.002);
  EXPECT_FLOAT_EQ(p.dt, 0.002f);
  EXPECT_THROW(set_param(p, "pbf_iterations", 2.5), Error);
  EXPECT_THROW(set_param(p, "no_such_param", 1.0), Error);
}

TEST(Scene, BundledScenesLoad) {
  for (const char* name : {"dam_break_2d.json"}) {
    EXPECT_NO_THROW(load_scene(swsph_test::scene_path(name))) << name;
  }
}

TEST(Solver, CudaBackendRefusedWithAReasonWhereUnavailable) {
  const Scene s = parse_scene(kGood, "test.json");
  const std::string why = cuda_unavailable_reason();
  if (!why.empty()) {
    try {
      Solver solver(s, "cuda");
      FAIL() << "cuda accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("cuda"), std::string::npos);
    }
    Solver automatic(s, "auto");
    EXPECT_EQ(automatic.backend_name(), "cpu");
  }
  EXPECT_THROW(Solver(s, "opencl"), Error);
}

// Expects the solver's setup to throw an Error whose message holds every one of `parts`.
void expect_setup_refused(const Scene& s, std::initializer_list<std::string> parts) {
  try {
    Solver solver(s, "cpu");
    FAIL() << "scene was set up";
  } catch (const Error& e) {
    const std::string m = e.what();
    for (const auto& p : parts) EXPECT_NE(m.find(p), std::string::npos) << "message: " << m;
  }
}

TEST(Solver, UnstableTimeStepIsRefusedWithTheStableOne) {
  // waves in water 20 m deep run at sqrt(g d) = 14 m/s: 1.4 spacings of 0.05 m per 5 ms step
  Scene deep = parse_scene(kGood, "test.json");
  deep.water_2d[0].depth = 20.0f;
  expect_setup_refused(deep, {"water_2d", "unstable", "20 m deep", "lower dt to 0.00357 s"});
  // the step it names is accepted
  deep.params.dt = 0.0035f;
  EXPECT_NO_THROW(Solver(deep, "cpu"));
  // flow speed counts as well: 0.2 m deep (1.4 m/s waves) flowing at 10 m/s
  Scene fast = parse_scene(kGood, "test.json");
  fast.water_2d[0].vx = 6.0f;
  fast.water_2d[0].vz = 8.0f;
  expect_setup_refused(fast, {"water_2d", "unstable", "moving at 10 m/s"});
}

TEST(Solver, SizesAreRefusedBeforeAnythingIsFilled) {
  // 43 million lattice points of 3D water against room for 10,000: refused from the lattice size
  Scene s = parse_scene(kGood, "test.json");
  s.water_3d[0].shape = Water3D::Shape::Block;
  s.water_3d[0].min = {0.1f, 0.5f, 0.1f};
  s.water_3d[0].max = {1.3f, 1.7f, 0.9f};
  s.params.spacing_3d = 0.003f;
  s.params.max_particles_3d = 10000;
  expect_setup_refused(s, {"water_3d", "max_particles_3d = 10000"});
  // a 2D lattice of 2e8 points
  Scene t = parse_scene(kGood, "test.json");
  t.params.spacing_2d = 1e-4f;
  expect_setup_refused(t, {"2D lattice", "spacing_2d"});
  // a capacity no machine holds: 2^28 3D particles, about 20 GB, are refused before allocation
  // where the machine has less than 40 GB
  Scene u = parse_scene(kGood, "test.json");
  u.params.max_particles_3d = 1 << 28;
  const double ram = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGESIZE));
  if (ram < 40e9) expect_setup_refused(u, {"max_particles_3d", "GB"});
}

// A narrow tank of 3D water only, 0.15 m across against 2D spacings of 0.1 m (two spacings are
// 0.2 m): it has no 2D layer, so it is accepted, builds and runs; its block of water collapses
// and spreads along the tank, every particle kept inside the walls and none lost. With 2D water,
// or a 2D source that would feed 2D water, the same tank is refused, naming the problem.
TEST(Scene, NarrowTankOfThreeDimensionalWaterOnly) {
  const std::string narrow = R"({
    "domain": {"min": [0, 0, 0], "max": [1.0, 1.0, 0.15]},
    "water_3d": [{"shape": "block", "min": [0, 0, 0], "max": [0.4, 0.4, 0.15]}],
    "params": {"spacing_2d": 0.1, "spacing_3d": 0.05}
  })";
  const Scene s = parse_scene(narrow, "narrow.json");
  Solver sv(s, "cpu");
  const long n = sv.counters().n3d;
  ASSERT_EQ(n, 8 * 8 * 3);
  EXPECT_EQ(sv.counters().n2d, 0);
  sv.run(300);
  const Snapshot snap = sv.snapshot();
  ASSERT_EQ(long(snap.x3.size()), n);
  EXPECT_EQ(sv.counters().spawned + sv.counters().deleted, 0);
  double ymax = 0, zmin = 1, zmax = 0, xmax = 0;
  for (size_t i = 0; i < snap.x3.size(); ++i) {
    ASSERT_TRUE(std::isfinite(snap.x3[i]) && std::isfinite(snap.y3[i]) && std::isfinite(snap.z3[i]));
    ymax = std::max(ymax, double(snap.y3[i]));
    xmax = std::max(xmax, double(snap.x3[i]));
    zmin = std::min(zmin, double(snap.z3[i]));
    zmax = std::max(zmax, double(snap.z3[i]));
  }
  EXPECT_GE(zmin, 0.0);
  EXPECT_LE(zmax, 0.15);
  EXPECT_GT(xmax, 0.6) << "the block did not spread along the tank";
  EXPECT_LT(ymax, 0.4) << "the column did not collapse";

  const std::string tail = "\"params\": {";
  auto with = [&](const std::string& what) {
    std::string t = narrow;
    return t.insert(t.find(tail), what + ", ");
  };
  expect_refused(with(R"("water_2d": [{"shape": "rectangle", "min": [0.5, 0], "max": [1, 0.15], "depth": 0.05}])"),
                 {"domain", "narrower than two 2D particle spacings", "spacing_2d = 0.1", "2D water"});
  expect_refused(with(R"("sources_2d": [{"center": [0.7, 0.07], "radius": 0.05, "rate": 0.01}])"),
                 {"domain", "narrower than two 2D particle spacings", "2D sources"});
  // the same tank built in code is refused by the solver alike
  Scene wet = s;
  wet.water_2d.push_back(swsph_test::water_rectangle(0.5f, 0, 1, 0.15f, 0.05f));
  swsph_test::expect_error([&] { Solver bad(wet, "cpu"); }, "narrower than two 2D particle spacings");
}
