// What the device tests share: a fixture holding a fresh Vulkan device per test with the validation layer
// on (a test fails on any validation message), and small geometric helpers.
#pragma once

#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <string>

#include "vk_context.h"

namespace kiln::test {

class DeviceTest : public testing::Test {
 protected:
  void SetUp() override { context_ = VulkanContext::create({"", true}); }
  void TearDown() override {
    for (const std::string& m : context_->take_validation_messages()) ADD_FAILURE() << "validation: " << m;
  }
  std::unique_ptr<VulkanContext> context_;
};

// The angle between two vectors of any length, in degrees (atan2 form: accurate for tiny angles).
inline double angle_deg(const glm::dvec3& a, const glm::dvec3& b) {
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b)) * 180.0 / std::numbers::pi;
}

// A uniformly distributed unit vector.
inline void random_unit(std::mt19937& rng, float v[3]) {
  std::normal_distribution<double> g;
  double x, y, z, l;
  do {
    x = g(rng), y = g(rng), z = g(rng);
    l = std::sqrt(x * x + y * y + z * z);
  } while (l < 1e-3);
  v[0] = float(x / l), v[1] = float(y / l), v[2] = float(z / l);
}

}  // namespace kiln::test
