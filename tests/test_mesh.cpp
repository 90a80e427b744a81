#include <gtest/gtest.h>

#include "surftex/hierarchy/face_hierarchy.h"

using namespace surftex;

TEST(Smoke, GridBuilds) {
  const FaceHierarchy h = FaceHierarchy::planar_grid(2, 0, 0, 4, 4, 3);
  EXPECT_EQ(h.level(1).num_faces(), 4 * h.level(0).num_faces());
}
