// The command-line program: frames as binary PLY with named properties, the summary, and a
// non-zero exit with a one-line reason on bad input.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace {
struct Result {
  int code;
  std::string out, err;
};

Result run(const std::string& args) {
  // ctest runs the tests of this file in parallel: one pair of files per test
  const std::string dir = testing::TempDir() + "/" +
                          testing::UnitTest::GetInstance()->current_test_info()->name();
  const std::string out = dir + "_out.txt", err = dir + "_err.txt";
  const std::string cmd = std::string(SWSPH_CLI) + " " + args + " >" + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream f(p);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  };
  return {WEXITSTATUS(status), slurp(out), slurp(err)};
}
}  // namespace

TEST(Cli, RunWritesPlyFramesAndASummary) {
  const std::string dir = testing::TempDir() + "/cli_frames";  // only this test writes it
  const Result r = run("run " + swsph_test::scene_path("dam_break_2d.json") +
                       " --backend cpu --steps 20 --export-every 10 --quiet --out " + dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("steps per second"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("density_2d"), std::string::npos) << "time per stage: " << r.out;
  for (const char* f : {"/frame_000000.ply", "/frame_000010.ply"}) {
    std::ifstream ply(dir + f, std::ios::binary);
    ASSERT_TRUE(ply) << f;
  }
  std::ifstream ply(dir + "/frame_000020.ply", std::ios::binary);
  ASSERT_TRUE(ply);
  std::string line, header;
  long n = -1;
  while (std::getline(ply, line) && line != "end_header") {
    header += line + "\n";
    if (line.rfind("element vertex ", 0) == 0) n = std::stol(line.substr(15));
  }
  EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
  for (const char* p : {"float x", "float y", "float z", "float vx", "float depth", "uchar kind", "int id"})
    EXPECT_NE(header.find(std::string("property ") + p), std::string::npos) << p;
  // the scene's 2500 lattice points, and the halves of those split where the water thinned
  // (splitting.h), as the summary counts them
  const size_t at = r.out.find("particles: "), sp = r.out.find("  split ");
  ASSERT_NE(at, std::string::npos) << r.out;
  const long n2_now = std::stol(r.out.substr(at + 11));
  const long splits = sp == std::string::npos ? 0 : std::stol(r.out.substr(sp + 8));
  EXPECT_EQ(n2_now, 2500 + splits) << r.out;
  ASSERT_EQ(n, n2_now);
  // records: 7 floats, 1 byte, 1 int
  std::vector<char> data(size_t(n) * 33);
  ply.read(data.data(), std::streamsize(data.size()));
  ASSERT_EQ(ply.gcount(), std::streamsize(data.size()));
  for (long i = 0; i < n; ++i) {
    float v[7];
    std::memcpy(v, data.data() + i * 33, sizeof v);
    const unsigned char kind = static_cast<unsigned char>(data[size_t(i * 33 + 28)]);
    EXPECT_EQ(kind, 0) << "2D surface particle";
    EXPECT_GE(v[0], -2.0f);
    EXPECT_LE(v[0], 2.0f);
    EXPECT_GT(v[6], 0.0f) << "depth";
    EXPECT_NEAR(v[1], v[6], 1e-5f) << "surface height on flat terrain at 0 equals the depth";
  }
}

TEST(Cli, BadSceneFailsWithOneLine) {
  const std::string path = testing::TempDir() + "/cli_broken.json";
  {
    std::ofstream f(path);
    f << "{\"domain\": {\"min\": [0, 0, 0], \"max\": [1, 1, 1]}, \"water_2d\": [{\"shape\": \"disc\", "
         "\"center\": [0.5, 0.5], \"radius\": 0.2, \"depth\": -1}]}";
  }
  const Result r = run("run " + path + " --steps 1");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("water_2d[0].depth"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "one line: " << r.err;
}

TEST(Cli, UsageErrorsAndHelp) {
  EXPECT_EQ(run("--help").code, 0);
  EXPECT_NE(run("--help").out.find("swsph run SCENE"), std::string::npos);
  EXPECT_NE(run("run " + swsph_test::scene_path("dam_break_2d.json") + " --steps x").code, 0);
  EXPECT_NE(run("run " + swsph_test::scene_path("dam_break_2d.json") + " --backend metal").code, 0);
  EXPECT_NE(run("frobnicate").code, 0);
  // a flag given a value, or a number with leading blanks, is refused by name
  const Result flag = run("run " + swsph_test::scene_path("dam_break_2d.json") + " --steps 1 --quiet=1");
  EXPECT_NE(flag.code, 0);
  EXPECT_NE(flag.err.find("--quiet takes no value"), std::string::npos) << flag.err;
  const Result blank = run("run " + swsph_test::scene_path("dam_break_2d.json") + " '--steps= 5'");
  EXPECT_NE(blank.code, 0);
  EXPECT_NE(blank.err.find("--steps: expected an integer"), std::string::npos) << blank.err;
  const Result no_dir = run("run " + swsph_test::scene_path("dam_break_2d.json") + " --steps 1 --out ''");
  EXPECT_NE(no_dir.code, 0);
  EXPECT_NE(no_dir.err.find("--out: needs a directory"), std::string::npos) << no_dir.err;
  // the output directory is made and checked before the solver is built, with the OS's reason
  const std::string file = testing::TempDir() + "/cli_not_a_dir";
  { std::ofstream(file) << "x"; }
  const Result blocked = run("run " + swsph_test::scene_path("dam_break_2d.json") +
                             " --steps 1 --out " + file + "/frames");
  EXPECT_EQ(blocked.code, 1);
  EXPECT_NE(blocked.err.find("cannot create directory '" + file + "/frames': Not a directory"),
            std::string::npos)
      << blocked.err;
  EXPECT_EQ(blocked.out.find("backend:"), std::string::npos) << "the solver was built first";
  const Result fmt = run("run " + swsph_test::scene_path("dam_break_2d.json") + " --steps 1 --out " +
                         testing::TempDir() + "/cli_fmt --format ply,obj");
  EXPECT_NE(fmt.code, 0);
  EXPECT_NE(fmt.err.find("unknown format 'obj' (expected ply, vtk"), std::string::npos) << fmt.err;
  const Result p = run("params");
  EXPECT_EQ(p.code, 0);
  EXPECT_NE(p.out.find("spacing_2d"), std::string::npos);
}

TEST(Cli, AutoSaysWhichBackendItChose) {
  const Result r = run("run " + swsph_test::scene_path("dam_break_2d.json") + " --steps 1 --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("backend: "), std::string::npos);
  EXPECT_NE(r.out.find("(auto"), std::string::npos) << r.out;
}

TEST(Cli, RenderWritesAPictureAndAMeshPerFrame) {
  const std::string dir = testing::TempDir() + "/cli_render";  // only this test writes it
  const Result r = run("run " + swsph_test::scene_path("dam_break_2d.json") +
                       " --backend cpu --steps 10 --export-every 10 --quiet --render " + dir +
                       " --mesh obj");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"/frame_000000.png", "/frame_000010.png"}) {
    std::ifstream png(dir + f, std::ios::binary);
    ASSERT_TRUE(png) << f;
    char sig[8] = {};
    png.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG") << f;
  }
  std::ifstream obj(dir + "/frame_000010.obj");
  ASSERT_TRUE(obj);
  long v = 0, faces = 0;
  std::string line;
  while (std::getline(obj, line)) {
    v += line.rfind("v ", 0) == 0;
    faces += line.rfind("f ", 0) == 0;
  }
  EXPECT_GT(v, 100) << "the water surface was meshed";
  EXPECT_GT(faces, 100);
  EXPECT_NE(run("run " + swsph_test::scene_path("dam_break_2d.json") +
                " --steps 1 --render " + dir + " --mesh stl").code, 0);
}

// Ctrl-C (SIGINT) or SIGTERM during a run: the step in progress and its frame finish, the summary
// is printed, the status is 128 + signal, and every frame under its final name is whole (files are
// written as NAME.part and renamed; none is left behind).
TEST(Cli, InterruptedRunLeavesOnlyWholeFiles) {
  const std::string dir = testing::TempDir() + "/cli_interrupted";
  std::system(("rm -rf " + dir).c_str());
  for (const char* sig : {"INT", "TERM"}) {
    const std::string out = dir + "_" + sig + ".txt", code = dir + "_" + sig + ".code";
    const std::string cmd = "( " + std::string(SWSPH_CLI) + " run " +
                            swsph_test::scene_path("dam_break_2d.json") + " --steps 1000000 --out " +
                            dir + " --export-every 1 --ghosts --quiet >" + out +
                            " 2>&1 & p=$!; sleep 2; kill -" + sig + " $p; wait $p; echo $? >" +
                            code + " )";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    std::ifstream cf(code);
    int status = -1;
    cf >> status;
    EXPECT_EQ(status, std::string(sig) == "INT" ? 130 : 143) << sig;
    std::ifstream of(out);
    std::stringstream text;
    text << of.rdbuf();
    EXPECT_NE(text.str().find(std::string("interrupted by SIG") + sig), std::string::npos) << text.str();
    EXPECT_NE(text.str().find("summary:"), std::string::npos) << text.str();
  }
  // every frame is a whole PLY: header, then exactly the vertex count's records (33 bytes each)
  const std::string list = dir + "_files.txt";
  std::system(("ls " + dir + " > " + list).c_str());
  std::ifstream lf(list);
  std::string name;
  int frames = 0, partial = 0;
  while (lf >> name) {
    if (name.size() > 5 && name.substr(name.size() - 5) == ".part") ++partial;
    if (name.rfind("frame_", 0) != 0 || name.size() < 4 || name.substr(name.size() - 4) != ".ply")
      continue;
    ++frames;
    std::ifstream f(dir + "/" + name, std::ios::binary);
    std::string line, all;
    long n = -1;
    while (std::getline(f, line)) {
      all += line + "\n";
      if (line.rfind("element vertex ", 0) == 0) n = std::stol(line.substr(15));
      if (line == "end_header") break;
    }
    f.seekg(0, std::ios::end);
    const long size = long(f.tellg());
    ASSERT_GE(n, 0) << name;
    EXPECT_EQ(size, long(all.size()) + 33 * n) << name << " is not whole";
  }
  EXPECT_GT(frames, 2);
  EXPECT_EQ(partial, 0);
}

TEST(Cli, VersionHelpAndSuggestions) {
  const Result v = run("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_EQ(v.out.rfind("swsph ", 0), 0u) << v.out;
  EXPECT_NE(v.out.find("backend cpu"), std::string::npos) << v.out;
  const Result h = run("run -h");  // a help flag, not a scene file named "-h"
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.out.find("usage: swsph run SCENE"), std::string::npos) << h.out;
  const Result f = run("run " + swsph_test::scene_path("dam_break_2d.json") + " --stpes 3");
  EXPECT_NE(f.code, 0);
  EXPECT_NE(f.err.find("unknown option --stpes (did you mean --steps?)"), std::string::npos) << f.err;
  const Result c = run("bnech");
  EXPECT_NE(c.code, 0);
  EXPECT_NE(c.err.find("did you mean 'bench'?"), std::string::npos) << c.err;
  const Result far = run("run " + swsph_test::scene_path("dam_break_2d.json") + " --zzzzzzzz 3");
  EXPECT_NE(far.code, 0);
  EXPECT_EQ(far.err.find("did you mean"), std::string::npos) << far.err;
}
