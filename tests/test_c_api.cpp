// The C ABI: errors come back as codes with a message, never as exceptions or crashes; a solver
// made through it advances and hands out positions.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "swsph/swsph_c.h"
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
  ASSERT_EQ(swsph_copy_positions(s, 0, xyz.data(), size_t(c.n2d), &n), SWSPH_OK);
  float max_x1 = -1e9f;
  for (size_t i = 0; i < n; ++i) max_x1 = std::max(max_x1, xyz[3 * i]);
  EXPECT_GT(max_x1, 0.05f);  // after 0.1 s the front has passed the dam
  swsph_destroy(s);
}
