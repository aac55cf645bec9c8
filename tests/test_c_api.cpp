// The C ABI: errors come back as codes with a message, never as exceptions or crashes; a solver
// made through it advances and hands out positions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

#include "swsph/swsph_c.h"
#include "swsph/swsph.hpp"
#include "test_util.h"

TEST(CApi, BadInputGivesCodesAndMessages) {
  swsph_solver* s = reinterpret_cast<swsph_solver*>(1);
  EXPECT_EQ(swsph_create("/no/such.json", "cpu", &s), SWSPH_ERROR_SCENE);
  EXPECT_EQ(s, nullptr);
  EXPECT_NE(std::string(swsph_last_error()).find("/no/such.json"), std::string::npos);
  EXPECT_EQ(swsph_create(nullptr, "cpu", &s), SWSPH_ERROR_INVALID_ARGUMENT);
  const std::string scene = swsph_test::scene_path("dam_break_2d.json");
  EXPECT_EQ(swsph_create(scene.c_str(), "vulkan", &s), SWSPH_ERROR_BACKEND);
  EXPECT_NE(std::string(swsph_last_error()).find("vulkan"), std::string::npos);
  EXPECT_EQ(swsph_create(scene.c_str(), "cuda:zero", &s), SWSPH_ERROR_BACKEND);
  EXPECT_NE(std::string(swsph_last_error()).find("expected cuda:N"), std::string::npos)
      << swsph_last_error();
  EXPECT_EQ(swsph_step(nullptr, 1), SWSPH_ERROR_INVALID_ARGUMENT);
}

TEST(CApi, SolverStepsAndCopiesPositions) {
  swsph_solver* s = nullptr;
  const std::string scene = swsph_test::scene_path("dam_break_2d.json");
  ASSERT_EQ(swsph_create(scene.c_str(), "cpu", &s), SWSPH_OK) << swsph_last_error();
  EXPECT_STREQ(swsph_backend_name(s), "cpu");
  swsph_counts c{};
  ASSERT_EQ(swsph_get_counts(s, &c), SWSPH_OK);
  EXPECT_EQ(c.n2d, 2500);  // 100 x 25 lattice points of the scene's water
  std::vector<float> xyz(3 * size_t(c.n2d));
  size_t n = 0;
  EXPECT_EQ(swsph_copy_positions(s, 0, xyz.data(), 10, &n), SWSPH_ERROR_CAPACITY);
  ASSERT_EQ(swsph_copy_positions(s, 0, xyz.data(), size_t(c.n2d), &n), SWSPH_OK);
  ASSERT_EQ(n, size_t(c.n2d));
  float max_x0 = -1e9f;
  for (size_t i = 0; i < n; ++i) max_x0 = std::max(max_x0, xyz[3 * i]);
  EXPECT_LT(max_x0, 0.0f);  // all water starts behind the dam at x = 0
  ASSERT_EQ(swsph_step(s, 20), SWSPH_OK);
  // the thin front's particles split in two (splitting.h): the count grows by the splits
  const int64_t n2_before = c.n2d;
  ASSERT_EQ(swsph_get_counts(s, &c), SWSPH_OK);
  EXPECT_EQ(c.n2d, n2_before + c.splits);
  xyz.resize(3 * size_t(c.n2d));
  ASSERT_EQ(swsph_copy_positions(s, 0, xyz.data(), size_t(c.n2d), &n), SWSPH_OK);
  float max_x1 = -1e9f;
  for (size_t i = 0; i < n; ++i) max_x1 = std::max(max_x1, xyz[3 * i]);
  EXPECT_GT(max_x1, 0.05f);  // after 0.1 s the front has passed the dam
  swsph_destroy(s);
}

// The ABI's structs have fixed-width layouts (the same on every 64-bit platform), and the version
// string is MAJOR.MINOR.PATCH. (Whether a program and the library it loads agree is what
// swsph_abi_matches() checks; the installed-library consumer test runs it across the boundary.)
TEST(CApi, FixedWidthLayoutsAndVersion) {
  EXPECT_EQ(sizeof(swsph_counts), 14 * sizeof(int64_t) + 2 * sizeof(double));
  EXPECT_EQ(offsetof(swsph_counts, ghosts_dropped), 7 * sizeof(int64_t));
  EXPECT_EQ(offsetof(swsph_counts, mass_added_2d), 10 * sizeof(int64_t));
  EXPECT_EQ(offsetof(swsph_counts, landed), 10 * sizeof(int64_t) + 2 * sizeof(double));
  EXPECT_EQ(offsetof(swsph_counts, splits), 12 * sizeof(int64_t) + 2 * sizeof(double));
  EXPECT_EQ(sizeof(swsph_options), 2 * sizeof(void*) + 2 * sizeof(int32_t));
  const std::string v = swsph_version();
  EXPECT_EQ(std::count(v.begin(), v.end(), '.'), 2) << v;
}

// Sources and emitters through the ABI: what they add is in the counts; a bad one is refused
// with a message and changes nothing.
TEST(CApi, SourcesAndEmitters) {
  const std::string scene = swsph_test::scene_path("paper_scene3.json");
  swsph_solver* s = nullptr;
  ASSERT_EQ(swsph_create(scene.c_str(), "cpu", &s), SWSPH_OK) << swsph_last_error();
  int32_t k = -1;
  EXPECT_EQ(swsph_add_source_2d(s, 1.0f, 1.0f, 0.3f, 0.02f, 1, &k), SWSPH_OK) << swsph_last_error();
  EXPECT_EQ(k, 0);
  const float p[3] = {1.0f, 1.0f, 1.0f}, d[3] = {0.0f, 1.0f, 0.0f}, zero[3] = {0.0f, 0.0f, 0.0f};
  EXPECT_EQ(swsph_add_emitter(s, p, d, 1.0f, 0.05f, 1, &k), SWSPH_OK) << swsph_last_error();
  EXPECT_EQ(k, 0);
  EXPECT_EQ(swsph_add_emitter(s, p, zero, 1.0f, 0.05f, 1, &k), SWSPH_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(swsph_last_error()).find("direction must not be zero"), std::string::npos);
  EXPECT_EQ(swsph_set_source_2d(s, 3, 1.0f, 1.0f, 0.3f, 0.02f, 1), SWSPH_ERROR_INVALID_ARGUMENT);
  ASSERT_EQ(swsph_step(s, 40), SWSPH_OK) << swsph_last_error();
  swsph_counts c{};
  ASSERT_EQ(swsph_get_counts(s, &c), SWSPH_OK);
  EXPECT_GT(c.emitted, 0);
  EXPECT_GT(c.mass_added_2d, 0.0);
  EXPECT_EQ(swsph_set_emitter(s, 0, p, d, 1.0f, 0.05f, 0), SWSPH_OK);
  ASSERT_EQ(swsph_step(s, 10), SWSPH_OK);
  swsph_counts after{};
  ASSERT_EQ(swsph_get_counts(s, &after), SWSPH_OK);
  EXPECT_EQ(after.emitted + after.refused_emissions, c.emitted + c.refused_emissions);
  // a floating box: the water holds it up
  const float half[3] = {0.3f, 0.1f, 0.3f}, at[3] = {3.0f, 0.55f, 3.0f}, still[3] = {0, 0, 0};
  EXPECT_EQ(swsph_add_body(s, 0, half, at, 0.0f, still, 0.0f, &k), SWSPH_OK) << swsph_last_error();
  EXPECT_EQ(swsph_add_body(s, 7, half, at, 0.0f, still, 0.0f, &k), SWSPH_ERROR_INVALID_ARGUMENT);
  ASSERT_EQ(swsph_step(s, 5), SWSPH_OK);
  float force[3] = {0, 0, 0}, volume = 0;
  EXPECT_EQ(swsph_body_force(s, 0, force, nullptr, &volume), SWSPH_OK) << swsph_last_error();
  EXPECT_GT(force[1], 0.0f);
  EXPECT_GT(volume, 0.0f);
  EXPECT_EQ(swsph_body_force(s, 4, force, nullptr, nullptr), SWSPH_ERROR_INVALID_ARGUMENT);
  float field[4 * 16];
  EXPECT_EQ(swsph_height_field_device(s, 4, 4, field), SWSPH_ERROR_BACKEND);  // a CPU solver
  EXPECT_NE(std::string(swsph_last_error()).find("needs the CUDA backend"), std::string::npos);
  swsph_destroy(s);
}

TEST(CApi, CreateFromJsonTextEqualsTheFile) {
  const std::string path = swsph_test::scene_path("dam_break_2d.json");
  std::string text;
  {
    FILE* f = std::fopen(path.c_str(), "rb");
    ASSERT_NE(f, nullptr);
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
    std::fclose(f);
  }
  swsph_solver *a = nullptr, *b = nullptr;
  ASSERT_EQ(swsph_create(path.c_str(), "cpu", &a), SWSPH_OK) << swsph_last_error();
  ASSERT_EQ(swsph_create_from_json(text.c_str(), "cpu", &b), SWSPH_OK) << swsph_last_error();
  ASSERT_EQ(swsph_step(a, 10), SWSPH_OK);
  ASSERT_EQ(swsph_step(b, 10), SWSPH_OK);
  swsph_counts ca{}, cb{};
  ASSERT_EQ(swsph_get_counts(a, &ca), SWSPH_OK);
  ASSERT_EQ(swsph_get_counts(b, &cb), SWSPH_OK);
  ASSERT_EQ(ca.n2d, cb.n2d);
  std::vector<float> xa(3 * size_t(ca.n2d)), xb(xa.size());
  size_t na = 0, nb = 0;
  ASSERT_EQ(swsph_copy_positions(a, 0, xa.data(), size_t(ca.n2d), &na), SWSPH_OK);
  ASSERT_EQ(swsph_copy_positions(b, 0, xb.data(), size_t(cb.n2d), &nb), SWSPH_OK);
  EXPECT_EQ(xa, xb);  // the same scene, the same steps: the same water, bit for bit
  swsph_destroy(a);
  swsph_destroy(b);
  // a broken text is refused as a scene error naming the problem
  swsph_solver* c = nullptr;
  EXPECT_EQ(swsph_create_from_json("{\"domain\": 3", "cpu", &c), SWSPH_ERROR_SCENE);
  EXPECT_EQ(c, nullptr);
  EXPECT_NE(std::string(swsph_last_error()).find("scene JSON"), std::string::npos);
}

TEST(CApi, RunTimeParametersAndSavedStates) {
  const std::string scene = swsph_test::scene_path("paper_scene1.json");
  swsph_solver *a = nullptr, *b = nullptr;
  ASSERT_EQ(swsph_create(scene.c_str(), "cpu", &a), SWSPH_OK) << swsph_last_error();
  ASSERT_EQ(swsph_step(a, 5), SWSPH_OK);
  EXPECT_EQ(swsph_set_param(a, "spacing_2d", 0.1), SWSPH_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(swsph_last_error()).find("cannot change while the solver runs"),
            std::string::npos)
      << swsph_last_error();
  EXPECT_EQ(swsph_set_param(a, "gravity", 4.0), SWSPH_OK) << swsph_last_error();
  EXPECT_EQ(swsph_set_param_text(a, "wall_contact", "slip"), SWSPH_OK) << swsph_last_error();
  EXPECT_EQ(swsph_set_param_text(a, "wall_contact", "glue"), SWSPH_ERROR_INVALID_ARGUMENT);
  double g = 0, wc = 0;
  ASSERT_EQ(swsph_get_param(a, "gravity", &g), SWSPH_OK);
  ASSERT_EQ(swsph_get_param(a, "wall_contact", &wc), SWSPH_OK);
  EXPECT_EQ(g, 4.0);
  EXPECT_EQ(wc, 1.0);  // the index of "slip"
  const std::string path = testing::TempDir() + "/c_api.state";
  ASSERT_EQ(swsph_save(a, path.c_str()), SWSPH_OK) << swsph_last_error();
  ASSERT_EQ(swsph_step(a, 5), SWSPH_OK);
  ASSERT_EQ(swsph_create(scene.c_str(), "cpu", &b), SWSPH_OK);
  ASSERT_EQ(swsph_restore(b, path.c_str()), SWSPH_OK) << swsph_last_error();
  ASSERT_EQ(swsph_get_param(b, "gravity", &g), SWSPH_OK);
  EXPECT_EQ(g, 4.0);  // the saved state carried it
  ASSERT_EQ(swsph_step(b, 5), SWSPH_OK);
  swsph_counts ca{}, cb{};
  ASSERT_EQ(swsph_get_counts(a, &ca), SWSPH_OK);
  ASSERT_EQ(swsph_get_counts(b, &cb), SWSPH_OK);
  EXPECT_EQ(ca.n3d, cb.n3d);
  std::vector<float> xa(3 * size_t(ca.n3d) + 3), xb(xa.size());
  size_t na = 0, nb = 0;
  ASSERT_EQ(swsph_copy_positions(a, 1, xa.data(), xa.size() / 3, &na), SWSPH_OK);
  ASSERT_EQ(swsph_copy_positions(b, 1, xb.data(), xb.size() / 3, &nb), SWSPH_OK);
  EXPECT_EQ(xa, xb);
  EXPECT_EQ(swsph_restore(b, "/no/such.state"), SWSPH_ERROR_SCENE);
  swsph_destroy(a);
  swsph_destroy(b);
  std::remove(path.c_str());
}

// Single arrays equal the snapshot's values; short buffers and wrong types are refused.
TEST(CApi, SingleArrayCopiesEqualTheSnapshot) {
  const std::string scene = swsph_test::scene_path("paper_scene1.json");
  swsph_options o = swsph_default_options();
  EXPECT_STREQ(o.backend, "auto");
  EXPECT_EQ(o.cuda_graph, 1);
  EXPECT_EQ(o.cuda_device, -1);
  o.backend = "cpu";
  swsph_solver* s = nullptr;
  EXPECT_EQ(swsph_create_with_options(scene.c_str(), "{}", &o, &s), SWSPH_ERROR_INVALID_ARGUMENT);
  swsph_options bad = o;
  bad.cuda_device = -7;
  EXPECT_EQ(swsph_create_with_options(scene.c_str(), nullptr, &bad, &s), SWSPH_ERROR_BACKEND);
  EXPECT_NE(std::string(swsph_last_error()).find("cuda_device -7"), std::string::npos)
      << swsph_last_error();
  ASSERT_EQ(swsph_create_with_options(scene.c_str(), nullptr, &o, &s), SWSPH_OK) << swsph_last_error();
  ASSERT_EQ(swsph_step(s, 15), SWSPH_OK);
  swsph_counts c{};
  ASSERT_EQ(swsph_get_counts(s, &c), SWSPH_OK);
  ASSERT_GT(c.n3d, 0);
  swsph::Solver ref(swsph::load_scene(scene), "cpu");
  ref.run(15);
  const swsph::Snapshot snap = ref.snapshot();
  std::vector<float> f(3 * size_t(c.n2d));
  std::vector<int32_t> ids(size_t(c.n2d));
  size_t n = 0;
  ASSERT_EQ(swsph_copy_array(s, SWSPH_ARRAY_POSITION_2D, f.data(), size_t(c.n2d), &n), SWSPH_OK);
  ASSERT_EQ(n, size_t(c.n2d));
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(f[3 * i], snap.x2[i]);
    ASSERT_EQ(f[3 * i + 1], snap.y2[i]);
    ASSERT_EQ(f[3 * i + 2], snap.z2[i]);
  }
  ASSERT_EQ(swsph_copy_array(s, SWSPH_ARRAY_DEPTH_2D, f.data(), size_t(c.n2d), &n), SWSPH_OK);
  for (size_t i = 0; i < n; ++i) ASSERT_EQ(f[i], snap.depth2[i]);
  ASSERT_EQ(swsph_copy_array(s, SWSPH_ARRAY_ID_3D, ids.data(), ids.size(), &n), SWSPH_OK);
  ASSERT_EQ(n, size_t(c.n3d));
  for (size_t i = 0; i < n; ++i) ASSERT_EQ(ids[i], snap.id3[i]);
  ASSERT_EQ(swsph_copy_array(s, SWSPH_ARRAY_VELOCITY_3D, f.data(), f.size() / 3, &n), SWSPH_OK);
  for (size_t i = 0; i < n; ++i) ASSERT_EQ(f[3 * i + 1], snap.vy3[i]);
  EXPECT_EQ(swsph_copy_array(s, SWSPH_ARRAY_MASS_2D, f.data(), 3, &n), SWSPH_ERROR_CAPACITY);
  EXPECT_EQ(n, 0u);
  EXPECT_NE(std::string(swsph_last_error()).find("Mass2D has"), std::string::npos) << swsph_last_error();
  EXPECT_EQ(swsph_copy_array(s, 99, f.data(), 10, &n), SWSPH_ERROR_INVALID_ARGUMENT);
  const float pts[] = {5.0f, 5.0f, 1e9f, 0.0f};  // over the pool; outside the domain
  float w[8] = {};
  ASSERT_EQ(swsph_sample_water(s, pts, 2, w), SWSPH_OK) << swsph_last_error();
  EXPECT_GT(w[1], 0.1f);  // depth under the pool's centre
  EXPECT_EQ(w[5], 0.0f);  // dry outside
  const float nan_pt[] = {std::nanf(""), 0.0f};
  EXPECT_EQ(swsph_sample_water(s, nan_pt, 1, w), SWSPH_ERROR_INVALID_ARGUMENT);
  swsph_device_arrays d{};
  EXPECT_EQ(swsph_get_device_arrays(s, &d), SWSPH_ERROR_BACKEND);  // the CPU backend has none
  // the C++ side refuses a float buffer for ids
  std::vector<float> wrong(size_t(c.n3d) + 1);
  swsph_test::expect_error([&] { ref.copy_array(swsph::ParticleArray::Id3D, wrong.data(), wrong.size()); },
                           "holds int32 ids, not floats");
  swsph_destroy(s);
}
